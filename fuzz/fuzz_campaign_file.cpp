// libFuzzer target: the campaign file (dem::read_campaign_file = parse + campaign_from_parameters)
// on arbitrary bytes, then the run list and file names derived from it.
// Error channel: std::invalid_argument naming the file.
#include <cstddef>
#include <cstdint>
#include <set>
#include <stdexcept>
#include <string>

#include "fuzz_check.hpp"
#include "nanopress/dem/campaign.hpp"
#include "nanopress/dem/process.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace nanopress::dem;
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::string name = "fuzz_campaign.prm";
  CampaignSpec spec;
  try {
    spec = campaign_from_parameters(parse_parameter_text(text, name));
  } catch (const std::invalid_argument& e) {
    FUZZ_CHECK(fuzz_starts_with(e.what(), name + ":"), "message does not name the file: '%s'", e.what());
    return 0;
  }
  FUZZ_CHECK(!spec.processes.empty(), "no process");
  FUZZ_CHECK(spec.realizations >= 1 && spec.realizations <= 1000, "realizations %d", spec.realizations);
  FUZZ_CHECK(spec.density_spacing > 0 && spec.pressure_spacing > 0, "spacing");
  FUZZ_CHECK(!spec.output_directory.empty() && !spec.work_directory.empty(), "empty directory");
  if (spec.processes.size() * std::size_t(spec.realizations) > 20000) return 0;  // valid, only slow to list
  const std::vector<CampaignTask> tasks = campaign_tasks(spec);
  FUZZ_CHECK(tasks.size() == spec.processes.size() * std::size_t(spec.realizations), "%zu tasks", tasks.size());
  // every run must have its own files: two runs sharing a curve or a lock would make one of
  // them count as done (or locked) because of the other
  std::set<std::string> tags, curves;
  for (const CampaignTask& t : tasks) {
    FUZZ_CHECK(tags.insert(t.tag).second, "two runs share the tag '%s' (process '%s')", t.tag.c_str(),
               t.process.c_str());
    FUZZ_CHECK(t.tag.find('/') == std::string::npos, "tag '%s' is not a file name", t.tag.c_str());
    const CampaignPaths p = campaign_paths(spec, t);
    FUZZ_CHECK(curves.insert(p.curve).second, "two runs share the curve '%s'", p.curve.c_str());
    Process::parse(t.process);  // must not throw: it was validated
  }
  return 0;
}
