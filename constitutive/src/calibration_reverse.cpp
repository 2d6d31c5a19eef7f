// Reverse loading (ModelParameters::reverse) fitted to the relaxed unloading branches of the
// sheared processes at the DEM's unloading p_z (docs/calibration.md, "Reverse loading"). Each
// density error is scaled by the DEM's SEM of that row and enters a Cauchy loss
// ln(1 + (d / (c SEM))^2) with c = 2: a process within its error bars costs little, one far out
// (0:-0.3 on data/dem, whose springback no ratio gives together with the others') costs only
// logarithmically, so it does not drag the ratio off the others, as it did under least squares.
// The loading of each process does not depend on the ratio (the fabric only acts where the
// deviator turns against it), so each process is loaded once per memory strain and only its
// unloading is repeated for each ratio.
#include <algorithm>
#include <cmath>
#include <limits>

#include "nanopress/constitutive/calibration.hpp"
#include "nanopress/constitutive/curve_compare.hpp"
#include "nanopress/constitutive/point_driver.hpp"
#include "calibration_point_runs.hpp"

namespace nanopress::constitutive::calibration {

namespace {

struct Target {
  const ProcessCurve* curve = nullptr;
  PointSettings settings;
  std::vector<double> p_z, rho;  ///< DEM unloading rows
  std::vector<double> scale;     ///< of each row's density error: 2 SEM, or kNoSemScale without SEM
};

struct Loaded {
  MaterialState state;
  Eigen::Vector3d eps = Eigen::Vector3d::Zero();
};

/// Without SEM columns (a single realization) the errors are scaled by this density difference.
constexpr double kNoSemScale = 2e-3;

}  // namespace

ReverseFit fit_reverse(const std::vector<ProcessCurve>& curves, const ModelParameters& model, double strain_step,
                       double end_weight, FlowDirection flow) {
  if (!(end_weight >= 0.0 && end_weight <= 1.0)) throw std::invalid_argument("reverse end weight must lie in [0, 1]");
  ReverseFit fit;
  fit.strain_step = strain_step;
  fit.end_weight = end_weight;
  std::vector<Target> targets;
  for (const ProcessCurve& c : curves) {
    if (c.uniform()) continue;
    const Table& t = c.avg;
    const auto &ph = t.at("phase"), &pz = t.at("p_z"), &rho = t.at("density");
    const std::vector<double>* sem = t.has("density_sem") ? &t.at("density_sem") : nullptr;
    Target tg;
    tg.curve = &c;
    double pmax = 0;
    for (std::size_t i = 0; i < ph.size(); ++i) {
      if (ph[i] == 0.0) pmax = std::max(pmax, pz[i]);
      else {
        tg.p_z.push_back(pz[i]);
        tg.rho.push_back(rho[i]);
        tg.scale.push_back(sem ? 2.0 * std::max((*sem)[i], kSemFloor) : kNoSemScale);
      }
    }
    if (tg.p_z.size() < 4 || !(pmax > 0.0) || rho.empty()) continue;
    tg.settings = point_run_of(c, pmax, strain_step, false);
    targets.push_back(std::move(tg));
  }
  if (targets.empty()) return fit;

  // the fit's objective (Cauchy loss) and the density RMS it is reported by, each with part of
  // the weight on the branch (its rows are equally spaced in p_z, so they sample the
  // low-pressure end, where most of the springback happens, sparsely) and end_weight on the
  // unloaded density, the number a pressing user reads
  struct Misfit {
    double loss = 0, rms = 0;
  };
  auto misfit = [&](const ModelParameters& m, const std::vector<Loaded>& loaded, std::vector<double>* unloaded) {
    const NanopowderMaterial mat(m, UpdateOptions{flow});
    double ss = 0, ss_end = 0, loss = 0, loss_end = 0;
    long n = 0;
    for (std::size_t k = 0; k < targets.size(); ++k) {
      const Target& tg = targets[k];
      const std::vector<PointRow> rows = run_point_unloading(mat, tg.settings, loaded[k].state, loaded[k].eps);
      const std::vector<std::pair<double, double>> xy = density_of_pz(rows);
      for (std::size_t i = 0; i < tg.p_z.size(); ++i) {
        // the DEM's rows from p_max to about 0; the model's branch ends are held beyond its range
        const double d = interp(xy, std::clamp(tg.p_z[i], xy.front().first, xy.back().first)) - tg.rho[i];
        ss += d * d, loss += cauchy_loss(d, tg.scale[i]), ++n;
      }
      const double d_end = rows.back().density - tg.rho.back();
      ss_end += d_end * d_end, loss_end += cauchy_loss(d_end, tg.scale.back());
      if (unloaded) unloaded->push_back(rows.back().density);
    }
    const double nt = double(targets.size());
    return Misfit{(1.0 - end_weight) * loss / double(n) + end_weight * loss_end / nt,
                  std::sqrt((1.0 - end_weight) * ss / double(n) + end_weight * ss_end / nt)};
  };
  auto load_all = [&](const ModelParameters& m) {
    const NanopowderMaterial mat(m, UpdateOptions{flow});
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
  const Misfit at_off = misfit(off, load_all(off), &unloaded_off);
  fit.rms_rho_off = at_off.rms;

  // memory strain on a grid (ln rho_plast); for each the ratio on a grid in ln(ratio) first (the
  // loss need not have one minimum: the unloaded density of a process can jump where its reverse
  // yield sets in), then a golden section between the best grid point's neighbours
  const double memories[] = {0.02, 0.05, 0.1, 0.2, 0.5};
  const double lr_lo = std::log(0.02), lr_hi = 0.0;
  constexpr int grid = 16;
  double best = std::numeric_limits<double>::infinity();
  for (double mem : memories) {
    ModelParameters m = model;
    m.reverse.memory_strain = mem;
    m.reverse.ratio = 0.5;  // any ratio < 1 switches the fabric on; loading does not see it
    const std::vector<Loaded> loaded = load_all(m);
    auto at = [&](double lr) {
      m.reverse.ratio = std::clamp(std::exp(lr), 0.02, 1.0);  // the model file's range, at the grid's ends too
      return misfit(m, loaded, nullptr).loss;
    };
    const double h = (lr_hi - lr_lo) / double(grid - 1);
    int k_best = 0;
    double v_best = std::numeric_limits<double>::infinity();
    for (int k = 0; k < grid; ++k)
      if (const double v = at(lr_lo + h * double(k)); v < v_best) v_best = v, k_best = k;
    const auto [lr, v] = golden_section_min(at, lr_lo + h * double(std::max(k_best - 1, 0)),
                                            lr_lo + h * double(std::min(k_best + 1, grid - 1)), 14);
    const double lr_pick = v < v_best ? lr : lr_lo + h * double(k_best);
    const double v_pick = std::min(v, v_best);
    if (v_pick < best) best = v_pick, fit.ratio = std::clamp(std::exp(lr_pick), 0.02, 1.0), fit.memory_strain = mem;
  }
  fit.fitted = best < at_off.loss && fit.ratio < 1.0;
  if (!fit.fitted) return fit;
  // the reported numbers from full runs (loading and unloading) of the fitted model
  ModelParameters m = model;
  m.reverse.ratio = fit.ratio;
  m.reverse.memory_strain = fit.memory_strain;
  std::vector<double> unloaded;
  fit.rms_rho = misfit(m, load_all(m), &unloaded).rms;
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
