#pragma once
// DEM results as the calibration reads them: a campaign directory (runs/<tag>_seed<k>.csv.gz
// per realization), and the averaging of realizations on the same grids as `nanopress dem
// campaign` (docs/dem.md), redone here so that the bootstrap can resample realizations.
// No DEM code is used: constitutive/ must not link the DEM library.
#include <map>
#include <string>
#include <vector>

namespace nanopress::constitutive::calibration {

/// A table of named numeric columns (phase: 0 = load, 1 = unload).
struct Table {
  std::vector<std::string> names;
  std::map<std::string, std::vector<double>> columns;
  std::size_t rows() const { return columns.empty() ? 0 : columns.begin()->second.size(); }
  bool has(const std::string& name) const { return columns.count(name) != 0; }
  /// Throws std::invalid_argument naming `what` and the missing column.
  const std::vector<double>& at(const std::string& name, const std::string& what = "table") const;
  std::vector<double>& add(const std::string& name);
};

/// Reads a CSV file, plain or gzip-compressed (zlib reads both). Every cell must be a number,
/// except the phase column (load/unload) and `nan`. Errors name the file, line and column.
Table read_csv(const std::string& path);

/// A process "kx:ky" with its realizations.
struct ProcessRuns {
  std::string tag;       ///< file tag, e.g. kx0_ky-0.3
  double kx = 0, ky = 0; ///< strain-rate ratios
  std::vector<int> seeds;
  std::vector<Table> runs;  ///< same order as seeds (sorted by seed)
  std::string name() const; ///< "0:-0.3"
};

/// Parses "kx0.5_ky1" (file tag) or "0.5:1" (command line); throws on anything else.
bool parse_process_tag(const std::string& tag, double& kx, double& ky);
std::string process_name(double kx, double ky);

struct CampaignData {
  std::string directory;
  std::string version_line;  ///< the README's "Written by `nanopress dem campaign` (nanopress X) ..." line
  std::vector<ProcessRuns> processes;  ///< sorted by tag: the result never depends on listing order
  const ProcessRuns* find(double kx, double ky) const;
};

/// Takes the named processes out of `data` and returns them, for a calibration on the rest that
/// is then checked on these (a cross-validation: how far the model is on a process it was not
/// fitted to). Each name is "kx:ky", "kx;ky" or a file tag. Throws std::invalid_argument, naming
/// `option`, where a name is no process of the campaign, is named twice, or is "1:1": the p_a
/// table and the ρ_plast split come from the isotropic curve, so there is no model without it.
std::vector<ProcessRuns> hold_out_processes(CampaignData& data, const std::vector<std::string>& names,
                                            const std::string& option);

/// Reads every runs/<tag>_seed<k>.csv(.gz) under `directory`. Adds, per run, the column
/// `deps_vol_step` = -(d eps_xx + d eps_yy + d eps_zz) of each strain step (0 on the first row),
/// which Eq. (9) needs and the averaged CSVs do not carry.
CampaignData read_campaign(const std::string& directory);
/// Same from explicit run files (tests, order invariance).
CampaignData campaign_from_files(const std::vector<std::string>& files, const std::string& directory = "");

struct AverageSettings {
  double density_spacing = 0.0025;  ///< loading grid, as `dem campaign`
  double pressure_spacing = 0.05;   ///< unloading grid on p_z [GPa]
  double p_max_GPa = 5.0;
};

/// Mean over realizations on the campaign's grids: loading rows on a density grid up to the
/// smallest density any run has at p_z = p_max, one row at p_z = p_max, unloading rows on a p_z
/// grid. Each averaged column c gets c_sem. Throws naming `what` when a run lacks a column,
/// never reaches p_max, or has no unloading branch.
Table average_runs(const std::vector<const Table*>& runs, const AverageSettings& s, const std::string& what);

/// Columns the calibration needs in every run.
const std::vector<std::string>& required_columns();

}  // namespace nanopress::constitutive::calibration
