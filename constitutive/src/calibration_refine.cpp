// Joint refinement of the calibrated model on point runs (Settings::refine_evaluations > 0;
// docs/calibration.md, "Joint refinement"). Sections 4-6 fit each part of the model to its own
// measurement: the surface laws to the iso-level points, omega to Eq. (21)'s angles, eta to the
// loading below 1 GPa, the reverse ratio to the unloading. Each is a good fit of its own data, but
// the loading curves they give together are what the point driver is judged by, and there the
// parts trade against each other (session 20's model with tau1 and tau2 scaled by 0.97, nothing
// refitted, met 67.5 % of the DEM's loading rows within 2 SEM instead of 65.1 %). The refinement
// starts from the sequential fit and moves up to ten of its numbers at once: tau1, tau2 and ln k
// at the two ends of the levels' range (so that the laws stay linear in rho_plast), omega1,
// omega2, ln eta and ln ratio (fourteen with Settings::refine_shear_shape), by Nelder-Mead on one loss:
// per DEM loading row with p_z >= 1 MPa, ln(1 + (dp_z / 2 SEM)^2) at the row's density, and per
// process `refine_unload_weight` x the same of its unloaded density. A Cauchy loss, as in the
// reverse fit: a row within its error bars costs little, one far out costs only logarithmically,
// so one process the model cannot follow does not drag the others off theirs.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "nanopress/constitutive/calibration.hpp"
#include "nanopress/constitutive/calibration_formulas.hpp"
#include "nanopress/constitutive/curve_compare.hpp"
#include "nanopress/constitutive/point_driver.hpp"
#include "calibration_point_runs.hpp"

namespace nanopress::constitutive::calibration {

namespace {

/// Loading rows below this p_z stay out: the powder there sits at its fill (p ~ 0, adhesion).
constexpr double kPzMin = 1e-3;

struct Target {
  const ProcessCurve* curve = nullptr;
  PointSettings settings;
  std::vector<double> rho, p_z, scale;  ///< loading rows and 2 SEM of their p_z
  std::vector<double> p_x, p_y, scale_x, scale_y;  ///< the same rows' lateral stresses (Settings::refine_lateral_weight)
  double rho_unloaded = 0, scale_unloaded = 0;
};

/// The refined numbers as one vector (what Nelder-Mead moves) and back: the surface laws by their
/// values at the ends of the levels' range (lo, hi), so that the laws stay linear in rho_plast and
/// the unknowns have one scale; ln eta, ln ratio and ln k only where the model has those parts.
struct Packing {
  double lo = 0.5, hi = 0.626;
  bool apex = false, shear = false, reverse = false, shear_shape = false, shear_path = false;
  enum Slot { tau1_lo, tau1_hi, tau2_lo, tau2_hi, omega1, omega2, ln_k_lo, ln_k_hi, ln_eta, ln_ratio,
              fade_start, fade_end, ln_recovery, threshold, eta_ratio_slope, eta_lode_slope, recovery_ratio_slope };
  std::vector<Slot> slots;
  Packing(const ModelParameters& m, bool with_shear_shape, bool with_shear_path)
      : lo(m.yield.rho_plast_min),
        hi(m.yield.rho_plast_max),
        apex(m.yield.has_apex_steepness),
        shear(m.shear.active()),
        reverse(m.reverse.active()),
        shear_shape(with_shear_shape && m.shear.active()),
        shear_path(with_shear_path && m.shear.path_in_force()) {
    slots = {tau1_lo, tau1_hi, tau2_lo, tau2_hi, omega1, omega2};
    if (apex) slots.insert(slots.end(), {ln_k_lo, ln_k_hi});
    if (shear) slots.push_back(ln_eta);
    if (shear_shape) slots.insert(slots.end(), {fade_start, fade_end, ln_recovery, threshold});
    if (reverse) slots.push_back(ln_ratio);
    if (shear_path) slots.insert(slots.end(), {eta_ratio_slope, eta_lode_slope, recovery_ratio_slope});
  }
  /// first steps of the simplex: a few percent of the surface, omega by 0.1, ln k by 0.2, eta by
  /// 20 %, the ratio by 10 %
  static double step(Slot k) {
    switch (k) {
      case tau1_lo: case tau1_hi: return 0.02;
      case tau2_lo: case tau2_hi: return 0.03;
      case omega1: case omega2: case ln_ratio: case threshold: case eta_lode_slope: return 0.1;
      case eta_ratio_slope: case recovery_ratio_slope: return 0.3;
      case fade_start: case fade_end: return 0.02;
      default: return 0.2;
    }
  }
  double value(const ModelParameters& m, Slot k) const {
    switch (k) {
      case tau1_lo: return m.yield.tau1.at(lo);
      case tau1_hi: return m.yield.tau1.at(hi);
      case tau2_lo: return m.yield.tau2.at(lo);
      case tau2_hi: return m.yield.tau2.at(hi);
      case omega1: return m.flow.omega1;
      case omega2: return m.flow.omega2;
      case ln_k_lo: return m.yield.ln_apex_steepness.at(lo);
      case ln_k_hi: return m.yield.ln_apex_steepness.at(hi);
      case ln_eta: return std::log(m.shear.eta);
      case ln_ratio: return std::log(m.reverse.ratio);
      case fade_start: return m.shear.fade_start;
      case fade_end: return m.shear.fade_end;
      case ln_recovery: return std::log(m.shear.recovery_density);
      case threshold: return m.shear.threshold;
      case eta_ratio_slope: return m.shear.path.eta_ratio_slope;
      case eta_lode_slope: return m.shear.path.eta_lode_slope;
      case recovery_ratio_slope: return m.shear.path.recovery_ratio_slope;
    }
    return 0.0;
  }
  std::vector<double> pack(const ModelParameters& m) const {
    std::vector<double> x;
    for (Slot k : slots) x.push_back(value(m, k));
    return x;
  }
  std::vector<double> steps() const {
    std::vector<double> h;
    for (Slot k : slots) h.push_back(step(k));
    return h;
  }
  LinearLaw line(double v_lo, double v_hi) const {
    const double c1 = (v_hi - v_lo) / (hi - lo);
    return {v_lo - c1 * lo, c1};
  }
  /// the named value of x (the base model's where x does not move it)
  double get(const ModelParameters& base, const std::vector<double>& x, Slot k) const {
    for (std::size_t i = 0; i < slots.size(); ++i)
      if (slots[i] == k) return x[i];
    return value(base, k);
  }
  ModelParameters unpack(const ModelParameters& base, const std::vector<double>& x) const {
    ModelParameters m = base;
    m.yield.tau1 = line(get(base, x, tau1_lo), get(base, x, tau1_hi));
    m.yield.tau2 = line(get(base, x, tau2_lo), get(base, x, tau2_hi));
    m.flow.omega1 = get(base, x, omega1);
    m.flow.omega2 = get(base, x, omega2);
    if (apex) m.yield.ln_apex_steepness = line(get(base, x, ln_k_lo), get(base, x, ln_k_hi));
    if (shear) m.shear.eta = std::exp(get(base, x, ln_eta));
    if (reverse) m.reverse.ratio = std::exp(get(base, x, ln_ratio));
    if (shear_shape) {
      m.shear.fade_start = get(base, x, fade_start);
      m.shear.fade_end = get(base, x, fade_end);
      m.shear.recovery_density = std::exp(get(base, x, ln_recovery));
      m.shear.threshold = get(base, x, threshold);
    }
    if (shear_path) {
      m.shear.path.eta_ratio_slope = get(base, x, eta_ratio_slope);
      m.shear.path.eta_lode_slope = get(base, x, eta_lode_slope);
      m.shear.path.recovery_ratio_slope = get(base, x, recovery_ratio_slope);
    }
    return m;
  }
  /// the box the model file's validation and the calibration's laws allow: the laws' values
  /// positive (0.02 as the sequential fit's bound), omega2 above its bound, the ratio at most 1
  bool admissible(const ModelParameters& base, const std::vector<double>& x, double omega2_min) const {
    for (Slot k : {tau1_lo, tau1_hi, tau2_lo, tau2_hi})
      if (!(get(base, x, k) >= 0.02)) return false;
    return get(base, x, omega2) >= omega2_min && (!reverse || get(base, x, ln_ratio) <= 0.0);
  }
};

}  // namespace

RefineFit refine_jointly(const std::vector<ProcessCurve>& curves, const ModelParameters& model_in, const Settings& s) {
  // the path memory starts from zero slopes: the start model's curves are the sequential fit's
  ModelParameters model = model_in;
  if (s.refine_shear_path && model.shear.active() && !model.shear.path.present) model.shear.path.present = true;
  RefineFit fit;
  fit.strain_step = s.refine_strain_step;
  fit.unload_weight = s.refine_unload_weight;
  fit.lateral_weight = s.refine_lateral_weight;
  if (s.refine_evaluations <= 0) return fit;
  std::vector<Target> targets;
  for (const ProcessCurve& c : curves) {
    if (c.uniform()) continue;
    const Table& t = c.avg;
    if (!t.has("p_z_sem") || !t.has("density_sem")) continue;  // a single realization: no error bars to meet
    const bool lateral = s.refine_lateral_weight > 0.0 && t.has("p_x_sem") && t.has("p_y_sem");
    const auto &ph = t.at("phase"), &pz = t.at("p_z"), &rho = t.at("density");
    const auto &pz_sem = t.at("p_z_sem"), &rho_sem = t.at("density_sem");
    Target tg;
    tg.curve = &c;
    double top = 0;
    for (std::size_t i = 0; i < ph.size(); ++i) {
      if (ph[i] != 0.0) continue;
      top = std::max(top, pz[i]);
      if (pz[i] < kPzMin) continue;
      tg.rho.push_back(rho[i]);
      tg.p_z.push_back(pz[i]);
      tg.scale.push_back(2.0 * std::max(pz_sem[i], kSemFloor));
      if (lateral) {
        tg.p_x.push_back(t.at("p_x")[i]);
        tg.p_y.push_back(t.at("p_y")[i]);
        tg.scale_x.push_back(2.0 * std::max(t.at("p_x_sem")[i], kSemFloor));
        tg.scale_y.push_back(2.0 * std::max(t.at("p_y_sem")[i], kSemFloor));
      }
    }
    if (tg.rho.size() < 4 || ph.back() == 0.0) continue;
    tg.rho_unloaded = rho.back();
    tg.scale_unloaded = 2.0 * std::max(rho_sem.back(), kSemFloor);
    tg.settings = point_run_of(c, top, s.refine_strain_step, true);
    targets.push_back(std::move(tg));
  }
  if (targets.empty()) return fit;

  struct Score {
    double loss = std::numeric_limits<double>::infinity();
    double within = 0;  ///< mean over processes of the share of loading rows within 2 SEM
    int unloaded_within = 0;
  };
  auto score = [&](const ModelParameters& m) {
    Score sc;
    try {
      m.validate();
    } catch (const std::invalid_argument&) {
      ++fit.refused;
      return sc;
    }
    const NanopowderMaterial mat(m, UpdateOptions{s.flow_direction});
    std::vector<double> loss(targets.size()), within(targets.size());
    std::vector<int> end_within(targets.size());
    std::vector<char> failed(targets.size(), 0);
#pragma omp parallel for schedule(dynamic)
    for (std::size_t k = 0; k < targets.size(); ++k) {
      const Target& tg = targets[k];
      std::vector<PointRow> rows;
      try {
        rows = run_point(mat, tg.settings);
      } catch (const std::runtime_error&) {
        failed[k] = 1;
        continue;
      }
      std::vector<std::pair<double, double>> load, load_x, load_y;  // (density, p_z / p_x / p_y) of the loading branch
      for (const PointRow& r : rows)
        if (r.phase == 0) load.emplace_back(r.density, r.p_z), load_x.emplace_back(r.density, r.p_x), load_y.emplace_back(r.density, r.p_y);
      std::sort(load.begin(), load.end());
      std::sort(load_x.begin(), load_x.end());
      std::sort(load_y.begin(), load_y.end());
      double l = 0;
      int in = 0;
      for (std::size_t i = 0; i < tg.rho.size(); ++i) {
        const double p = interp(load, tg.rho[i]);
        // a DEM row beyond the model's densities counts as far out (5 error bars)
        const double d = std::isfinite(p) ? p - tg.p_z[i] : 5.0 * tg.scale[i];
        l += cauchy_loss(d, tg.scale[i]);
        in += std::fabs(d) <= tg.scale[i];
        if (!tg.p_x.empty()) {
          const double px = interp(load_x, tg.rho[i]), py = interp(load_y, tg.rho[i]);
          const double dx = std::isfinite(px) ? px - tg.p_x[i] : 5.0 * tg.scale_x[i];
          const double dy = std::isfinite(py) ? py - tg.p_y[i] : 5.0 * tg.scale_y[i];
          l += s.refine_lateral_weight * (cauchy_loss(dx, tg.scale_x[i]) + cauchy_loss(dy, tg.scale_y[i]));
        }
      }
      const double d_end = rows.back().density - tg.rho_unloaded;
      loss[k] = l + s.refine_unload_weight * cauchy_loss(d_end, tg.scale_unloaded);
      within[k] = double(in) / double(tg.rho.size());
      end_within[k] = std::fabs(d_end) <= tg.scale_unloaded;
    }
    if (std::count(failed.begin(), failed.end(), 1) > 0) {
      ++fit.failed;
      return sc;
    }
    sc.loss = 0;
    for (std::size_t k = 0; k < targets.size(); ++k)
      sc.loss += loss[k], sc.within += within[k] / double(targets.size()), sc.unloaded_within += end_within[k];
    return sc;
  };

  const Packing packing(model, s.refine_shear_shape, s.refine_shear_path);
  const std::vector<double> x0 = packing.pack(model);
  fit.unknowns = int(x0.size());
  const Score start = score(model);
  if (!std::isfinite(start.loss)) throw std::invalid_argument("joint refinement: the sequential fit fails a point run");
  fit.loss_start = start.loss;
  fit.within_start = start.within;
  fit.unloaded_within_start = start.unloaded_within;
  fit.processes = int(targets.size());
  auto objective = [&](const std::vector<double>& x) {
    if (!packing.admissible(model, x, s.omega2_min)) return std::numeric_limits<double>::infinity();
    return score(packing.unpack(model, x)).loss;
  };
  const std::vector<double> steps = packing.steps();
  // Nelder-Mead's simplex collapses onto a valley floor before it has followed it (10 unknowns
  // of different scales): restarted from its best point with the first steps while a round gains
  std::vector<double> x = x0;
  double v = start.loss;
  while (fit.evaluations < s.refine_evaluations) {
    int used = 0;
    const auto [xr, vr] = nelder_mead_min(objective, x, steps, s.refine_evaluations - fit.evaluations, 0.5, 1e-4, &used);
    fit.evaluations += used;
    ++fit.rounds;
    const double gain = v - vr;
    if (vr < v) x = xr, v = vr;
    if (!(gain > 0.5)) break;
  }
  if (!(v < start.loss)) {
    fit.loss = start.loss, fit.within = start.within, fit.unloaded_within = start.unloaded_within;
    return fit;
  }
  const ModelParameters refined = packing.unpack(model, x);
  const Score end = score(refined);
  fit.fitted = true;
  fit.loss = end.loss;
  fit.within = end.within;
  fit.unloaded_within = end.unloaded_within;
  fit.model = refined;
  return fit;
}

}  // namespace nanopress::constitutive::calibration
