#pragma once
// The point driver's curves of a material as the averaged DEM curves a calibration fit reads
// (phase, p_z, density), for the fits' tests that recover a material's own parameters.
#include <initializer_list>
#include <utility>
#include <vector>

#include "nanopress/constitutive/calibration.hpp"
#include "nanopress/constitutive/point_driver.hpp"

namespace nanopress::constitutive::testing {

/// `base` gives everything but the process (rho0, p_max, strain step, unloading).
inline std::vector<calibration::ProcessCurve> point_curves(const NanopowderMaterial& mat,
                                                           std::initializer_list<std::pair<double, double>> processes,
                                                           const PointSettings& base) {
  std::vector<calibration::ProcessCurve> curves;
  for (auto [kx, ky] : processes) {
    PointSettings st = base;
    st.process.kappa_x = kx, st.process.kappa_y = ky;
    calibration::ProcessCurve c;
    c.kx = kx, c.ky = ky;
    c.name = st.process.name();
    for (const char* n : {"phase", "p_z", "density"}) c.avg.add(n);
    for (const PointRow& r : run_point(mat, st)) {
      c.avg.columns["phase"].push_back(r.phase);
      c.avg.columns["p_z"].push_back(r.p_z);
      c.avg.columns["density"].push_back(r.density);
    }
    curves.push_back(c);
  }
  return curves;
}

}  // namespace nanopress::constitutive::testing
