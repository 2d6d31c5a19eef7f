#pragma once
// Averages the curves of independent realizations of one process on common grids, with the
// standard error of the mean (SEM) of every quantity:
//  - loading: on a density grid (density is the strain variable every run shares exactly),
//    up to the smallest density that every run reached at p_z = p_max, then one row at p_z = p_max;
//  - unloading: on a p_z grid from p_max down to 0 (every run starts and ends there).
#include <string>
#include <vector>

#include "nanopress/dem/curve_table.hpp"

namespace nanopress::dem {

struct AverageSettings {
  double density_spacing = 0.0025;   ///< loading grid [solid fraction]
  double pressure_spacing = 0.05;    ///< unloading grid on p_z [GPa]
  double p_max = 5.0;                ///< [GPa]
};

/// Columns averaged (when present in every run): everything but step, phase, residuals and times.
std::vector<std::string> averaged_columns(const CurveTable& run);

/// Result columns: phase (0 load, 1 unload), then each averaged column followed by `<name>_sem`,
/// then `realizations`. Throws std::invalid_argument when the runs do not share a loading range.
CurveTable average_curves(const std::vector<CurveTable>& runs, const AverageSettings& settings);

/// CSV text of an averaged table (phase written as load/unload, NaN for an undefined SEM).
std::string averaged_csv(const CurveTable& table);

}  // namespace nanopress::dem
