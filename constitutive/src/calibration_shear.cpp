// Shear hardening (ModelParameters::ShearHardening) fitted to the loading of the sheared
// processes: least squares in rho at the DEM's loading p_z up to Settings::shear_fit_pz_max_GPa
// (docs/material.md, "Sheared loading"). At equal density the DEM's sheared processes below
// rho ~ 0.48 sit at 1.1-1.7 x the pressure of "1:1"; the fit raises their surface by an offset
// of rho_plast that grows with plastic shear beyond a threshold per unit compaction. eta and the
// threshold are fitted; the recovery density and the fade are held (Settings), since with eta
// fitted for each they trade against each other and against the loading at 1 GPa.
#include <algorithm>
#include <cmath>
#include <limits>

#include "nanopress/constitutive/calibration.hpp"
#include "nanopress/constitutive/curve_compare.hpp"
#include "nanopress/constitutive/point_driver.hpp"
#include "calibration_point_runs.hpp"

namespace nanopress::constitutive::calibration {

namespace {

struct LoadingTarget {
  const ProcessCurve* curve = nullptr;
  PointSettings settings;
  std::vector<double> p_z, rho;  ///< the DEM's loading rows used
};

}  // namespace

ShearFit fit_shear(const std::vector<ProcessCurve>& curves, const ModelParameters& model, const Settings& s) {
  ShearFit fit;
  fit.strain_step = s.shear_strain_step;
  fit.pz_max_GPa = s.shear_fit_pz_max_GPa;
  fit.shear.recovery_density = s.shear_recovery_density;
  fit.shear.fade_start = s.shear_fade_start;
  fit.shear.fade_end = s.shear_fade_end;
  fit.shear.hardening_floor = s.shear_hardening_floor;
  std::vector<LoadingTarget> targets;
  for (const ProcessCurve& c : curves) {
    if (c.uniform()) continue;
    const Table& t = c.avg;
    const auto &ph = t.at("phase"), &pz = t.at("p_z"), &rho = t.at("density");
    LoadingTarget tg;
    tg.curve = &c;
    double top = 0;
    for (std::size_t i = 0; i < ph.size(); ++i)
      if (ph[i] == 0.0 && pz[i] > 0.0 && pz[i] <= s.shear_fit_pz_max_GPa) {
        tg.p_z.push_back(pz[i]), tg.rho.push_back(rho[i]);
        top = std::max(top, pz[i]);
      }
    if (tg.p_z.size() < 4 || rho.empty()) continue;
    tg.settings = point_run_of(c, top, s.shear_strain_step, false);
    targets.push_back(std::move(tg));
  }
  if (targets.empty()) return fit;

  // RMS over all rows (per process too, if asked); a material that fails on a path scores +inf
  auto misfit = [&](const ModelParameters& m, std::vector<double>* per_process) {
    const NanopowderMaterial mat(m, UpdateOptions{s.flow_direction});
    double ss = 0;
    long n = 0;
    for (const LoadingTarget& tg : targets) {
      std::vector<PointRow> rows;
      try {
        rows = run_point(mat, tg.settings);
      } catch (const std::runtime_error&) {
        return std::numeric_limits<double>::infinity();
      }
      const std::vector<std::pair<double, double>> xy = density_of_pz(rows);
      double sp = 0;
      for (std::size_t i = 0; i < tg.p_z.size(); ++i) {
        const double d = interp(xy, std::clamp(tg.p_z[i], xy.front().first, xy.back().first)) - tg.rho[i];
        sp += d * d;
      }
      ss += sp, n += long(tg.p_z.size());
      if (per_process) per_process->push_back(std::sqrt(sp / double(tg.p_z.size())));
    }
    return std::sqrt(ss / double(n));
  };

  ModelParameters off = model;
  off.shear = ShearHardening{};
  std::vector<double> per_off;
  fit.rms_rho_off = misfit(off, &per_off);

  ModelParameters m = model;
  m.shear = fit.shear;
  // the threshold on a grid (Settings::shear_thresholds), eta by golden section in ln(eta) for
  // each, from 0.002 to 2 per unit plastic shear strain or to the saturation bound eta threshold
  // <= 0.4
  double best = std::numeric_limits<double>::infinity(), best_eta = 0.0, best_threshold = 0.0;
  for (double threshold : s.shear_thresholds) {
    m.shear.threshold = threshold;
    auto at = [&](double ln_eta) {
      m.shear.eta = std::exp(ln_eta);
      return misfit(m, nullptr);
    };
    const double top = threshold > 0.0 ? std::min(2.0, 0.4 / threshold) : 2.0;
    const auto [ln_eta, v] = golden_section_min(at, std::log(0.002), std::log(top), 20);
    if (v < best) best = v, best_eta = std::exp(ln_eta), best_threshold = threshold;
  }
  if (!(best < fit.rms_rho_off)) return fit;
  fit.fitted = true;
  fit.shear.eta = best_eta;
  fit.shear.threshold = best_threshold;
  m.shear = fit.shear;
  std::vector<double> per;
  fit.rms_rho = misfit(m, &per);
  for (std::size_t k = 0; k < targets.size(); ++k) {
    fit.processes.push_back({targets[k].curve->name, per[k], per_off[k]});
    fit.points += int(targets[k].p_z.size());
  }
  return fit;
}

}  // namespace nanopress::constitutive::calibration
