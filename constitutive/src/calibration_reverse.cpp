// Reverse loading (ModelParameters::reverse) fitted to the relaxed unloading branches of the
// sheared processes: least squares in rho at the DEM's unloading p_z (docs/calibration.md,
// "Reverse loading"). The loading of each process does not depend on the ratio (the fabric only
// acts where the deviator turns against it), so each process is loaded once per memory strain
// and only its unloading is repeated for each ratio.
#include <algorithm>
#include <cmath>
#include <limits>

#include "nanopress/constitutive/calibration.hpp"
#include "nanopress/constitutive/curve_compare.hpp"
#include "nanopress/constitutive/point_driver.hpp"

namespace nanopress::constitutive::calibration {

namespace {

struct Target {
  const ProcessCurve* curve = nullptr;
  PointSettings settings;
  std::vector<double> p_z, rho;  ///< DEM unloading rows
};

struct Loaded {
  MaterialState state;
  Eigen::Vector3d eps = Eigen::Vector3d::Zero();
};

}  // namespace

ReverseFit fit_reverse(const std::vector<ProcessCurve>& curves, const ModelParameters& model, double strain_step,
                       double end_weight) {
  if (!(end_weight >= 0.0 && end_weight <= 1.0)) throw std::invalid_argument("reverse end weight must lie in [0, 1]");
  ReverseFit fit;
  fit.strain_step = strain_step;
  fit.end_weight = end_weight;
  std::vector<Target> targets;
  for (const ProcessCurve& c : curves) {
    if (c.uniform()) continue;
    const Table& t = c.avg;
    const auto &ph = t.at("phase"), &pz = t.at("p_z"), &rho = t.at("density");
    Target tg;
    tg.curve = &c;
    double pmax = 0;
    for (std::size_t i = 0; i < ph.size(); ++i) {
      if (ph[i] == 0.0) pmax = std::max(pmax, pz[i]);
      else tg.p_z.push_back(pz[i]), tg.rho.push_back(rho[i]);
    }
    if (tg.p_z.size() < 4 || !(pmax > 0.0) || rho.empty()) continue;
    tg.settings.process.kappa_x = c.kx;
    tg.settings.process.kappa_y = c.ky;
    tg.settings.p_max = pmax;
    tg.settings.density0 = rho.front();
    tg.settings.strain_step = strain_step;
    tg.settings.unload = false;
    targets.push_back(std::move(tg));
  }
  if (targets.empty()) return fit;

  auto misfit = [&](const ModelParameters& m, const std::vector<Loaded>& loaded, std::vector<double>* unloaded) {
    const NanopowderMaterial mat(m);
    // part of the weight on the branch (its rows are equally spaced in p_z, so they sample the
    // low-pressure end, where most of the springback happens, sparsely), end_weight on the
    // unloaded density, the number a pressing user reads
    double ss = 0, ss_end = 0;
    long n = 0;
    for (std::size_t k = 0; k < targets.size(); ++k) {
      const std::vector<PointRow> rows = run_point_unloading(mat, targets[k].settings, loaded[k].state, loaded[k].eps);
      const std::vector<std::pair<double, double>> xy = density_of_pz(rows);
      for (std::size_t i = 0; i < targets[k].p_z.size(); ++i) {
        // the DEM's rows from p_max to about 0; the model's branch ends are held beyond its range
        const double d = interp(xy, std::clamp(targets[k].p_z[i], xy.front().first, xy.back().first)) - targets[k].rho[i];
        ss += d * d, ++n;
      }
      const double d_end = rows.back().density - targets[k].rho.back();
      ss_end += d_end * d_end;
      if (unloaded) unloaded->push_back(rows.back().density);
    }
    return std::sqrt((1.0 - end_weight) * ss / double(n) + end_weight * ss_end / double(targets.size()));
  };
  auto load_all = [&](const ModelParameters& m) {
    const NanopowderMaterial mat(m);
    std::vector<Loaded> out(targets.size());
    for (std::size_t k = 0; k < targets.size(); ++k) {
      const std::vector<PointRow> rows = run_point(mat, targets[k].settings, &out[k].state);
      out[k].eps = Eigen::Vector3d(rows.back().eps_xx, rows.back().eps_yy, rows.back().eps_zz);
    }
    return out;
  };

  fit.reference = model.reverse.reference;
  ModelParameters off = model;
  off.reverse = ReverseParameters{};
  std::vector<double> unloaded_off;
  fit.rms_rho_off = misfit(off, load_all(off), &unloaded_off);

  // memory strain on a grid (ln rho_plast), the ratio by golden section in ln(ratio) for each
  const double memories[] = {0.02, 0.05, 0.1, 0.2, 0.5};
  double best = std::numeric_limits<double>::infinity();
  for (double mem : memories) {
    ModelParameters m = model;
    m.reverse.memory_strain = mem;
    m.reverse.ratio = 0.5;  // any ratio < 1 switches the fabric on; loading does not see it
    const std::vector<Loaded> loaded = load_all(m);
    auto at = [&](double lr) {
      m.reverse.ratio = std::exp(lr);
      return misfit(m, loaded, nullptr);
    };
    const auto [lr, v] = golden_section_min(at, std::log(0.02), 0.0, 24);
    if (v < best) best = v, fit.ratio = std::exp(lr), fit.memory_strain = mem;
  }
  fit.fitted = best < fit.rms_rho_off && fit.ratio < 1.0;
  if (!fit.fitted) return fit;
  // the reported numbers from full runs (loading and unloading) of the fitted model
  ModelParameters m = model;
  m.reverse.ratio = fit.ratio;
  m.reverse.memory_strain = fit.memory_strain;
  std::vector<double> unloaded;
  fit.rms_rho = misfit(m, load_all(m), &unloaded);
  for (std::size_t k = 0; k < targets.size(); ++k) {
    ReverseFit::Process p;
    p.name = targets[k].curve->name;
    p.rho_unloaded_dem = targets[k].rho.back();
    p.rho_unloaded_model = unloaded[k];
    p.rho_unloaded_off = unloaded_off[k];
    fit.processes.push_back(p);
    fit.points += int(targets[k].p_z.size());
  }
  return fit;
}

}  // namespace nanopress::constitutive::calibration
