#pragma once
// Comparison of a material-point curve with a DEM curve CSV (any file with the shared column
// names: a single run or an averaged campaign curve with <name>_sem columns).
#include <map>
#include <string>
#include <vector>

#include "nanopress/constitutive/point_driver.hpp"

namespace nanopress::constitutive {

struct CurveTable {
  std::vector<std::string> columns;
  std::map<std::string, std::vector<double>> values;  ///< phase as 0 (load) / 1 (unload)
  bool has(const std::string& c) const { return values.count(c) > 0; }
  std::size_t rows() const { return values.empty() ? 0 : values.begin()->second.size(); }
};

/// Reads a curve CSV; requires phase, eps_xx, eps_yy, eps_zz, density, p_x, p_y, p_z, p, tau.
CurveTable read_curve_csv(const std::string& path);

/// The DEM settings the point driver should reproduce: process from the cumulative strains,
/// p_max = largest p_z, density0 = first density.
PointSettings settings_from_curve(const CurveTable& dem);

struct QuantityError {
  std::string name;   ///< p_z, p_x, p_y, p, tau (against density)
  int phase = 0;
  std::size_t points = 0;
  double rms = 0, max_abs = 0;     ///< model - DEM [GPa]
  double within_2sem = -1;         ///< fraction of points with |error| <= 2 SEM (-1: no SEM column)
  /// The share within 2 SEM that a curve equal to the DEM's exact mean (infinitely many
  /// realizations) would reach in expectation: the mean over the same rows of P(|t| <= 2), t
  /// Student's with n - 1 degrees of freedom for a row averaged over n realizations (the SEM is
  /// estimated from those n). 0.898 for 6 realizations, 0.955 in the limit. -1 without a
  /// `realizations` column (or with fewer than 2).
  double within_2sem_exact_mean = -1;
};

/// P(|T| <= x) for Student's t with `dof` >= 1 degrees of freedom (Abramowitz & Stegun 26.7.3-4,
/// the finite series for integer dof).
double student_t_within(double x, int dof);

/// The loading p_z against density within one density band [lo, hi): where along the curve the
/// misses lie (docs/material.md, "Against the DEM").
struct DensityBand {
  double lo = 0, hi = 0;
  std::size_t points = 0;        ///< DEM loading rows in the band that the model's loading covers
  std::size_t within_2sem = 0;   ///< of those, |model - DEM| <= 2 SEM (0 without a p_z_sem column)
  double mean_relative = 0;      ///< mean of (model - DEM) / DEM over the rows with p_z >= 1e-3 GPa
                                 ///< (NaN where none)
};

struct CurveComparison {
  std::vector<QuantityError> errors;
  /// loading p_z by density band of width band_width (from a multiple of it; the rows of the
  /// "load p_z" line of `errors`, so the bands' within_2sem add up to its share); empty bands
  /// left out
  static constexpr double band_width = 0.05;
  std::vector<DensityBand> load_pz_bands;
  /// loading: rho_model(p_z) - rho_DEM(p_z) at these p_z [GPa] (NaN where not covered)
  std::vector<std::pair<double, double>> density_error_at_pz;
  double density_rms_load = 0, density_max_load = 0;
  double unloaded_density_dem = 0, unloaded_density_model = 0;
};

/// Linear interpolation of y(x) on points sorted by x; NaN outside them.
double interp(const std::vector<std::pair<double, double>>& xy, double x);
/// (p_z, density) of point-driver rows, sorted by p_z for interp (one branch: the calibration's
/// point fits run loading and unloading separately).
std::vector<std::pair<double, double>> density_of_pz(const std::vector<PointRow>& rows);

CurveComparison compare_curves(const CurveTable& dem, const std::vector<PointRow>& model);

/// Long table for plots: density, quantity, phase, dem, model.
void write_comparison_csv(const std::string& path, const CurveTable& dem, const std::vector<PointRow>& model);

}  // namespace nanopress::constitutive
