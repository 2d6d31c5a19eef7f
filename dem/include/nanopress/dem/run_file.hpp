#pragma once
// DEM run files (HDF5; docs/architecture.md): root attributes = every setting + version,
// /curve/<column> datasets with units, /initial_structure attributes, /state with positions and
// contact histories. A checkpoint is the same file written mid-run (with /driver), so a resume
// continues exactly where it stopped.
#include <string>

#include <nlohmann/json.hpp>

#include "nanopress/dem/compaction.hpp"

namespace nanopress::dem {

/// Every setting of a run, as nested JSON (also stored in the files as one string attribute).
nlohmann::json settings_to_json(const CompactionSettings& s);

/// Writes the run atomically (temporary file, then rename).
void write_run_file(const std::string& path, const CompactionRun& run, const std::string& version);
/// Restores `run` from a file written by write_run_file; throws if its settings differ from the run's.
void read_run_file(const std::string& path, CompactionRun& run);

}  // namespace nanopress::dem
