#include "nanopress/constitutive/calibration_validation.hpp"

#include <cmath>
#include <stdexcept>

#include "nanopress/constitutive/point_driver.hpp"

namespace nanopress::constitutive::calibration {

std::vector<ValidationRow> validate_against_dem(const ModelParameters& model, const std::vector<ProcessCurve>& curves,
                                                double p_max, double strain_step, FlowDirection flow) {
  const NanopowderMaterial mat(model, UpdateOptions{flow});
  std::vector<ValidationRow> out;
  for (const ProcessCurve& c : curves) {
    ValidationRow v;
    v.process = c.name;
    const auto& ph = c.avg.at("phase");
    const auto& rho = c.avg.at("density");
    const auto& tau = c.avg.at("tau");
    std::size_t le = 0;
    while (le < ph.size() && ph[le] == 0.0) ++le;
    v.rho_pmax_dem = rho[le - 1];
    v.tau_pmax_dem = tau[le - 1];
    v.rho_unloaded_dem = rho.back();
    try {
      PointSettings s;
      s.process.kappa_x = c.kx;
      s.process.kappa_y = c.ky;
      s.density0 = rho.front();
      s.p_max = p_max;
      s.strain_step = strain_step;
      const std::vector<PointRow> rows = run_point(mat, s);
      for (const PointRow& r : rows)
        if (r.phase == 0) v.rho_pmax_model = r.density, v.tau_pmax_model = r.tau;
      v.rho_unloaded_model = rows.back().density;
    } catch (const std::exception& e) {
      v.error = e.what();
    }
    out.push_back(v);
  }
  return out;
}

}  // namespace nanopress::constitutive::calibration
