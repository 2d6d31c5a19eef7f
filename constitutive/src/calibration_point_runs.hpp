#pragma once
// What the fits on point runs (shear hardening, reverse loading, the joint refinement) share: the
// point-driver run of one averaged process, and the robust loss of the reverse fit and the
// refinement.
#include <cmath>

#include "nanopress/constitutive/calibration.hpp"
#include "nanopress/constitutive/point_driver.hpp"

namespace nanopress::constitutive::calibration {

/// Its strain path from the curve's first density, stress free, to `p_max`.
inline PointSettings point_run_of(const ProcessCurve& c, double p_max, double strain_step, bool unload) {
  PointSettings s;
  s.process.kappa_x = c.kx;
  s.process.kappa_y = c.ky;
  s.p_max = p_max;
  s.density0 = c.avg.at("density").front();
  s.strain_step = strain_step;
  s.unload = unload;
  return s;
}

/// The SEM floor of a row [GPa or density]: rows whose realizations happen to agree must not weigh
/// without bound.
constexpr double kSemFloor = 1e-4;

/// Cauchy loss ln(1 + (d / scale)^2), scale = 2 SEM: a row within its error bars costs little, one
/// far out only logarithmically, so one process the model cannot follow does not drag the others.
inline double cauchy_loss(double d, double scale) {
  const double z = d / scale;
  return std::log1p(z * z);
}

}  // namespace nanopress::constitutive::calibration
