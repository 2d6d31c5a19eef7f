#pragma once
// A DEM campaign: processes x realizations of `nanopress dem run`, described by a parameter
// file, with the bookkeeping that lets it be interrupted, resumed and shared between ranks
// and machines: a run is done when its curve exists under <output>/runs/; a rank works on a
// run while it holds <work>/<tag>.lock (created exclusively; a lock whose process on this host
// has died is taken over).
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "nanopress/dem/parameter_file.hpp"

namespace nanopress::dem {

struct CampaignSpec {
  std::string source;                    ///< the parameter file it was read from
  std::vector<std::string> processes;    ///< "kx:ky"
  int realizations = 6;
  std::uint64_t first_seed = 1;
  std::string output_directory = "data/dem";
  std::string work_directory = "campaign_work";
  int threads_per_run = 1;
  double density_spacing = 0.0025;       ///< averaging grid on loading
  double pressure_spacing = 0.05;        ///< averaging grid on unloading [GPa]
  /// `subsection dem run`: long option names of `nanopress dem run` and their values, with the
  /// line each came from (checked by the command line layer).
  std::vector<ParameterEntry> run_options;
};

/// Reads a campaign file; throws std::invalid_argument naming the file, line, key and allowed range.
CampaignSpec read_campaign_file(const std::string& path);
/// The same from a parameter file already read (e.g. parse_parameter_text); f.path names it.
CampaignSpec campaign_from_parameters(const ParameterFile& f);

struct CampaignTask {
  std::string process;  ///< "kx:ky"
  std::uint64_t seed = 1;
  std::string tag;      ///< file name stem, e.g. kx0_ky0.5_seed3
};

/// Every run of the campaign, the most expensive processes first (uniaxial-like paths take
/// three times the steps of "1:1"), so the last runs to finish are short ones.
std::vector<CampaignTask> campaign_tasks(const CampaignSpec& spec);

struct CampaignPaths {
  std::string curve;       ///< <output>/runs/<tag>.csv.gz: exists = done
  std::string run_file;    ///< <work>/<tag>.h5 (full run file, not committed)
  std::string work_csv;    ///< <work>/<tag>.csv
  std::string lock;        ///< <work>/<tag>.lock
  std::string failed;      ///< <work>/<tag>.failed: the reason of a failed run; skipped until --retry-failed
};
CampaignPaths campaign_paths(const CampaignSpec& spec, const CampaignTask& task);

/// Creates `path` exclusively with this host and pid inside; a lock left by a dead process of
/// this host is removed and taken. False when another live process holds it.
bool try_lock(const std::string& path);
void unlock(const std::string& path);

bool path_exists(const std::string& path);
/// mkdir -p
void make_directories(const std::string& path);

}  // namespace nanopress::dem
