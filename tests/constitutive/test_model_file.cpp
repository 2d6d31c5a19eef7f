// Model file reader: the shipped file reads, and every kind of bad input is refused with a
// message that names the key and what is allowed.
#include <catch2/catch.hpp>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "nanopress/constitutive/yield_surface.hpp"
#include "test_helpers_material.hpp"

using namespace nanopress::constitutive;

namespace {
nlohmann::json paper_json() {
  std::ifstream in(std::string(NANOPRESS_SOURCE_DIR) + "/data/models/paper.json");
  return nlohmann::json::parse(in);
}
std::string error_of(const nlohmann::json& j) {
  try {
    parse_model_json(j.dump(), "model.json");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST_CASE("the shipped paper model carries the paper's coefficients", "[model]") {
  const ModelParameters m = read_model_file(std::string(NANOPRESS_SOURCE_DIR) + "/data/models/paper.json");
  CHECK(m.elastic.k1_GPa == 10.987);
  CHECK(m.elastic.k2_GPa == 0.638);
  CHECK(m.elastic.k3 == 5.744);
  CHECK(m.yield.tau1.at(0.6) == Approx(2.40 - 3.62 * 0.6));
  CHECK(m.yield.tau2.at(0.6) == Approx(0.51 - 0.42 * 0.6));
  CHECK(m.flow.omega1 == 0.9);
  CHECK(m.flow.omega2 == 1.0);
  // the p_a table is ours, not the paper's, and the file says so
  CHECK(m.source.find("NOT from the paper") != std::string::npos);
}

TEST_CASE("p_a is interpolated through the table points, monotone, and extrapolated increasing", "[model]") {
  const ModelParameters& m = testing::paper_model();
  const ApexTable t(m.yield);
  for (std::size_t k = 0; k < m.yield.rho_plast.size(); ++k)
    CHECK(t.p_a_GPa(m.yield.rho_plast[k]) == Approx(m.yield.p_a_GPa[k]).epsilon(1e-12));
  double prev = 0;
  for (double r = 0.2; r < 0.62; r += 1e-4) {
    const double pa = t.p_a_GPa(r);
    REQUIRE(pa > prev);
    prev = pa;
  }
  CHECK(t.rho_plast_at(t.p_a_GPa(0.5)) == Approx(0.5).epsilon(1e-12));
}

TEST_CASE("below the p_a table p_a falls smoothly to its floor, never to zero", "[model]") {
  // a hand table whose first interval has the ln p_a slope 140 of data/dem's start: straight
  // extrapolation would give p_a(0.06) = 1e-16 GPa; the floor is 1e-3 x the first p_a
  YieldParameters y;
  y.rho_plast = {0.25, 0.26, 0.30, 0.40};
  y.p_a_GPa = {2.5e-5, 2.5e-5 * std::exp(1.4), 2.0e-3, 5.0e-2};
  const ApexTable t(y);
  double ln0, d0, lnm, dm, lnp, dp;
  const double h = 1e-7;
  t.evaluate(0.25, ln0, d0);
  t.evaluate(0.25 - h, lnm, dm);
  t.evaluate(0.25 + h, lnp, dp);
  CHECK(ln0 == Approx(std::log(2.5e-5)).epsilon(1e-14));
  CHECK((ln0 - lnm) / h == Approx(d0).epsilon(1e-5));  // value and slope continuous at the first node
  CHECK(dm == Approx(dp).epsilon(1e-5));
  CHECK(d0 > 100.0);
  const double floor = ApexTable::kBelowTableFloor * 2.5e-5;
  CHECK(t.p_a_GPa(0.06) == Approx(floor).epsilon(1e-9));
  CHECK(t.p_a_GPa(0.20) > floor);
  CHECK(t.p_a_GPa(0.20) < 2.5e-5 * std::exp(-0.05 * d0) + floor);
  // still increasing, so a compaction below the table hardens
  double prev = 0;
  for (double r = 0.05; r < 0.26; r += 1e-3) {
    double lnv, dv;
    t.evaluate(r, lnv, dv);
    REQUIRE(dv > 0.0);
    REQUIRE(std::exp(lnv) > prev);
    prev = std::exp(lnv);
  }
}

TEST_CASE("bad model files are refused with the key and the allowed range", "[model]") {
  nlohmann::json j = paper_json();
  SECTION("unknown key") {
    j["yield"]["p_a_tabel"] = j["yield"]["p_a_table"];
    CHECK_THAT(error_of(j), Catch::Contains("model.json: yield.p_a_tabel is not a known key"));
  }
  SECTION("table not increasing") {
    std::swap(j["yield"]["p_a_table"]["rho_plast"][2], j["yield"]["p_a_table"]["rho_plast"][3]);
    CHECK_THAT(error_of(j), Catch::Contains("model.json: yield.p_a_table must be increasing in rho_plast"));
  }
  SECTION("p_a not positive") {
    j["yield"]["p_a_table"]["p_a_GPa"][0] = 0.0;
    CHECK_THAT(error_of(j), Catch::Contains("p_a_GPa values must be > 0"));
  }
  SECTION("range where tau1 < 0") {
    j["yield"]["rho_plast_range"] = {0.3, 0.7};
    CHECK_THAT(error_of(j), Catch::Contains("yield.tau1 must be > 0 over yield.rho_plast_range"));
  }
  SECTION("value out of range") {
    j["tension"]["cutoff_fraction_of_tip"] = 1.5;
    CHECK_THAT(error_of(j), Catch::Contains("tension.cutoff_fraction_of_tip = 1.5 is out of range [0,"));
  }
  SECTION("missing key") {
    j["elastic"].erase("k3");
    CHECK_THAT(error_of(j), Catch::Contains("elastic.k3 is missing"));
  }
  SECTION("unknown law") {
    j["elastic"]["law"] = "hooke";
    CHECK_THAT(error_of(j), Catch::Contains("elastic.law = \"hooke\" is unknown (allowed: K_rho_eq15, nu_rho)"));
  }
  SECTION("not JSON") { CHECK_THROWS_WITH(parse_model_json("{", "m.json"), Catch::Contains("m.json: not valid JSON")); }
  SECTION("unreadable file") {
    CHECK_THROWS_WITH(read_model_file("/nonexistent/m.json"), Catch::Contains("cannot be read"));
  }
}
