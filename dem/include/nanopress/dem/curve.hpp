#pragma once
// One row per strain step of a compaction run; column names are the project's contract
// (docs/architecture.md). Units: stresses GPa (compression positive), strains logarithmic and
// cumulative (compression negative), density = solid fraction.
#include <string>
#include <vector>

namespace nanopress::dem {

struct CurveRow {
  long step = 0;
  int phase = 0;  ///< 0 load, 1 unload
  double eps_xx = 0, eps_yy = 0, eps_zz = 0, density = 0;
  double p_x = 0, p_y = 0, p_z = 0, p = 0, tau = 0;
  double dp_x_ela = 0, dp_y_ela = 0, dp_z_ela = 0;  ///< elastic probe minus previous equilibrium [GPa]
  double coordination = 0, bonded_fraction = 0;
  long iterations = 0;
  double residual = 0, torque_residual = 0;
  double seconds = 0;  ///< wall time of the step [s]
};

struct CurveColumn {
  const char* name;
  const char* unit;
  const char* description;
};

/// The columns in file order (CSV header, HDF5 /curve datasets).
const std::vector<CurveColumn>& curve_columns();
/// Value of column k of a row (phase as 0/1, integers as doubles).
double curve_value(const CurveRow& r, std::size_t k);
void set_curve_value(CurveRow& r, std::size_t k, double v);
inline const char* phase_name(int phase) { return phase == 0 ? "load" : "unload"; }

/// Writes the curve as CSV (phase as load/unload) atomically: temporary file, then rename.
void write_curve_csv(const std::string& path, const std::vector<CurveRow>& rows);

}  // namespace nanopress::dem
