#pragma once
// The point-driver run of one averaged process that the fits on point runs (shear hardening,
// reverse loading, the joint refinement) compare with it: its strain path from the curve's first
// density, stress free, to `p_max`.
#include "nanopress/constitutive/calibration.hpp"
#include "nanopress/constitutive/point_driver.hpp"

namespace nanopress::constitutive::calibration {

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

}  // namespace nanopress::constitutive::calibration
