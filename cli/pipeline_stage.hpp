#pragma once
// Building blocks of `nanopress pipeline`: content hashes, child commands with their output
// logged beside the results, and stages that skip themselves when their inputs are unchanged.
#include "nanopress/common/atomic_write.hpp"
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace nanopress::cli {

/// FNV-1a 64: a stable content hash (std::hash is not stable across builds). Collisions only
/// matter if someone crafts them; a stale stage is the worst outcome.
class ContentHash {
 public:
  ContentHash& add(const std::string& text);
  /// Adds the bytes of a file (and its name, so renaming a file counts as a change).
  ContentHash& add_file(const std::string& path);
  /// Adds every regular file below a directory, in sorted order.
  ContentHash& add_tree(const std::string& directory);
  std::string hex() const;

 private:
  void mix(const char* data, std::size_t size);
  std::uint64_t state_ = 1469598103934665603ull;
};

enum class Verbosity { quiet, normal, verbose };

/// Runs a command (argv[0] an absolute path), appends its stdout and stderr to `log_path` and
/// echoes them unless quiet. Throws with the command, the exit status and the log on failure.
void run_logged(const std::vector<std::string>& argv, const std::string& log_path, Verbosity verbosity);

/// One stage: a directory, a hash of everything its results depend on, and the work. The
/// directory holds `stage.hash` only after the work succeeded, so a killed or failed stage is
/// never taken for a finished one; a stage whose hash differs is wiped and rerun.
struct Stage {
  std::string name;
  std::string directory;
  std::string hash;
  std::vector<std::string> outputs;  ///< files that must exist for the stage to count as done
  std::function<void(const std::string& log_path)> work;
};

struct StageResult {
  std::string name;
  std::string hash;
  bool ran = false;
  double seconds = 0;
};

/// True when the stage's recorded hash equals `stage.hash` and its outputs exist.
bool stage_up_to_date(const Stage& stage);
/// Runs (or skips) a stage; `force` reruns it regardless.
StageResult run_stage(const Stage& stage, bool force);

/// The executable itself, for running its own subcommands as children.
std::string self_executable();
/// Resolves a project resource (scripts/, examples/, data/, meshes/): as given if it exists,
/// else below the source tree this binary was built from.
std::string resource_path(const std::string& relative);
/// Writes a file through a temporary name and a rename, so readers never see half of it.
using nanopress::common::write_file_atomically;

}  // namespace nanopress::cli
