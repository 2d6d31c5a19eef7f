// Regression tests for what fuzz/ found in the DEM input readers (docs/reliability.md,
// "Fuzzing"). The crashing inputs are kept in fuzz/regressions/<target>/ and replayed by
// scripts/fuzz.sh; here the same inputs run through the plain build.
#include <catch2/catch.hpp>

#include <fstream>
#include <sstream>

#include "nanopress/dem/campaign.hpp"

#include "fuzz_regression_input.hpp"

using namespace nanopress::dem;

namespace {
CampaignSpec campaign(const std::string& text) { return campaign_from_parameters(parse_parameter_text(text, "c.prm")); }
}  // namespace

TEST_CASE("fuzz: a process listed twice is refused (its runs would share curves and locks)", "[campaign][fuzz]") {
  // fuzz_campaign_file crash-ca2cd88e...: examples/campaign_quick.prm with "1:1" mutated into
  // a second "0:1"; both entries mapped to the runs kx0_ky1_seed<k>
  CHECK_THROWS_WITH(campaign(regression_input("fuzz_campaign_file/crash-ca2cd88eaea292387f27ec80c5a1f0f1489152f8")),
                    "c.prm:8: 'processes': '0:1' is listed twice");
}

TEST_CASE("fuzz: processes equal to 6 significant digits are refused (they name the same runs)", "[campaign][fuzz]") {
  CHECK_THROWS_WITH(campaign("set processes = 0.1234567:1 0:0 0.1234568:1\n"),
                    Catch::StartsWith("c.prm:1: 'processes': '0.1234567:1' and '0.1234568:1' name the same runs "
                                      "('kx0.123457_ky1_seed<k>'"));
  CHECK_THROWS_WITH(campaign("set processes = 1:1 1.0:1.00\n"), Catch::Contains("'1:1' and '1.0:1.00' name the same runs"));
  CHECK_THROWS_WITH(campaign("set processes = 0:0.5 0.0:0.50\n"), Catch::Contains("name the same runs"));
  // distinct within 6 digits is fine, and the run list has one set of files per process
  const CampaignSpec s = campaign("set processes = 0.123456:1 0.123457:1\nset realizations = 2\n");
  CHECK(campaign_tasks(s).size() == 4);
}
