#include "nanopress/constitutive/calibration.hpp"

#include <Eigen/Dense>
#include <array>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "nanopress/constitutive/elasticity.hpp"
#include "nanopress/constitutive/yield_surface.hpp"

namespace nanopress::constitutive::calibration {

namespace {

const double nan_value = std::numeric_limits<double>::quiet_NaN();

std::string fmt(double v, const char* f = "%g") {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

bool is_uniform(double kx, double ky) { return std::abs(kx - 1) < 1e-9 && std::abs(ky - 1) < 1e-9; }

/// Slopes d y / d density of each y by least squares over rows with |density - d0| <= w.
bool local_slopes(const std::vector<double>& d, const std::vector<const std::vector<double>*>& ys, double d0, double w,
                  std::vector<double>& slopes) {
  std::vector<std::size_t> rows;
  for (std::size_t i = 0; i < d.size(); ++i)
    if (std::abs(d[i] - d0) <= w) rows.push_back(i);
  if (rows.size() < 3) return false;
  double mx = 0;
  for (std::size_t i : rows) mx += d[i];
  mx /= double(rows.size());
  double sxx = 0;
  for (std::size_t i : rows) sxx += (d[i] - mx) * (d[i] - mx);
  if (!(sxx > 0)) return false;
  slopes.assign(ys.size(), 0.0);
  for (std::size_t k = 0; k < ys.size(); ++k) {
    double my = 0, sxy = 0;
    for (std::size_t i : rows) my += (*ys[k])[i];
    my /= double(rows.size());
    for (std::size_t i : rows) sxy += (d[i] - mx) * ((*ys[k])[i] - my);
    slopes[k] = sxy / sxx;
  }
  return true;
}

/// First rising crossing of `level` by y; w is the interpolation weight between rows i and i+1.
bool crossing(const std::vector<double>& y, double level, std::size_t& i, double& w) {
  for (std::size_t k = 0; k + 1 < y.size(); ++k)
    if (y[k] <= level && level <= y[k + 1]) {
      i = k;
      w = y[k + 1] == y[k] ? 0.0 : (level - y[k]) / (y[k + 1] - y[k]);
      return true;
    }
  return false;
}

double lerp(const std::vector<double>& v, std::size_t i, double w) { return v[i] + w * (v[i + 1] - v[i]); }

double max_of(const std::vector<double>& v) {
  double m = -1e300;
  for (double x : v) m = std::max(m, x);
  return m;
}

ProcessAnalysis analyse_loading(const ProcessCurve& c) {
  ProcessAnalysis a;
  a.name = c.name;
  a.kx = c.kx;
  a.ky = c.ky;
  const std::string what = "process " + c.name;
  const Table& t = c.avg;
  const auto& ph = t.at("phase", what);
  std::size_t le = 0;
  while (le < ph.size() && ph[le] == 0.0) ++le;
  if (le < 3) throw std::invalid_argument(what + ": fewer than 3 averaged loading rows");
  if (le == ph.size()) throw std::invalid_argument(what + ": no unloading branch (no averaged 'unload' rows)");
  auto take = [&](const char* name) {
    const auto& v = t.at(name, what);
    return std::vector<double>(v.begin(), v.begin() + long(le));
  };
  a.density = take("density");
  a.p = take("p");
  a.tau = take("tau");
  a.p_x = take("p_x");
  a.p_y = take("p_y");
  a.p_z = take("p_z");
  a.eps_xx = take("eps_xx");
  a.eps_yy = take("eps_yy");
  a.eps_zz = take("eps_zz");
  const auto dpx = take("dp_x_ela"), dpy = take("dp_y_ela"), dpz = take("dp_z_ela"), dev = take("deps_vol_step");
  a.K_probe.resize(le);
  a.nu_x.resize(le);
  a.nu_y.resize(le);
  for (std::size_t i = 0; i < le; ++i) {
    a.K_probe[i] = dev[i] > 0 ? bulk_modulus_probe_GPa({dpx[i], dpy[i], dpz[i]}, dev[i]) : nan_value;
    const bool ok = dev[i] > 0 && dpz[i] != 0.0;
    a.nu_x[i] = ok ? poisson_from_ratio(dpx[i] / dpz[i], c.kx, c.ky, 0) : nan_value;
    a.nu_y[i] = ok ? poisson_from_ratio(dpy[i] / dpz[i], c.kx, c.ky, 1) : nan_value;
  }
  a.rho_pmax = a.density.back();
  a.drho_unload = a.rho_pmax - t.at("density").back();
  return a;
}

void split(ProcessAnalysis& a, const ElasticParameters& law, const Settings& s, std::vector<std::string>& warnings) {
  const std::size_t n = a.density.size();
  a.drho_ela = elastic_density_increment(a.density, a.p, law);
  a.rho_plast.resize(n);
  for (std::size_t i = 0; i < n; ++i) a.rho_plast[i] = a.density[i] - a.drho_ela[i];
  a.drho_ela_pmax = a.drho_ela.back();
  a.rho_plast_pmax = a.rho_plast.back();
  a.eps_p_xx.assign(n, 0.0);
  a.eps_p_yy.assign(n, 0.0);
  a.eps_p_zz.assign(n, 0.0);
  for (std::size_t i = 1; i < n; ++i) {
    const Vec3 deps{a.eps_xx[i] - a.eps_xx[i - 1], a.eps_yy[i] - a.eps_yy[i - 1], a.eps_zz[i] - a.eps_zz[i - 1]};
    const Vec3 dp{a.p_x[i] - a.p_x[i - 1], a.p_y[i] - a.p_y[i - 1], a.p_z[i] - a.p_z[i - 1]};
    const double K = bulk_modulus_GPa(law, 0.5 * (a.density[i] + a.density[i - 1]));
    const Vec3 d = plastic_strain_increment(deps, dp, K);
    a.eps_p_xx[i] = a.eps_p_xx[i - 1] + d[0];
    a.eps_p_yy[i] = a.eps_p_yy[i - 1] + d[1];
    a.eps_p_zz[i] = a.eps_p_zz[i - 1] + d[2];
  }
  std::vector<double> x, y;
  for (std::size_t i = 0; i < n; ++i)
    if (a.p_z[i] >= s.rho_inf_p_min_GPa) x.push_back(1.0 / std::sqrt(a.p_z[i])), y.push_back(a.rho_plast[i]);
  if (x.size() >= 2) a.rho_inf = fit_line(x, y, "rho_inf fit");
  else {
    a.rho_inf.c0 = a.rho_inf.c1 = nan_value;
    warnings.push_back("process " + a.name + ": fewer than 2 rows with p_z >= " + fmt(s.rho_inf_p_min_GPa) +
                       " GPa, no rho_inf");
  }
}

// rho along the unloading ODE of the material, d ln rho / dp = 1 / (K(rho) g(p / p0)), from
// (rho0, p0) down through the pressures `p` (decreasing), RK4 with 4 substeps per interval.
std::vector<double> unloading_densities(const ElasticParameters& law, double rho0, double p0,
                                        const std::vector<double>& p) {
  std::vector<double> out;
  out.reserve(p.size());
  double lr = std::log(rho0), pc = p0;
  auto rate = [&](double lnrho, double pp) {
    const double rho = std::exp(lnrho);
    return 1.0 / (bulk_modulus_GPa(law, rho) * unloading_factor(law, pp / p0));
  };
  for (double target : p) {
    const int n = 4;
    const double h = (target - pc) / n;
    for (int k = 0; k < n; ++k) {
      const double k1 = rate(lr, pc), k2 = rate(lr + 0.5 * h * k1, pc + 0.5 * h), k3 = rate(lr + 0.5 * h * k2, pc + 0.5 * h),
                   k4 = rate(lr + h * k3, pc + h);
      lr += h * (k1 + 2 * k2 + 2 * k3 + k4) / 6.0;
      pc += h;
    }
    out.push_back(std::exp(lr));
  }
  return out;
}

UnloadingFit fit_unloading(const ProcessCurve& c, const ProcessAnalysis& a, const ElasticParameters& law) {
  UnloadingFit f;
  const Table& t = c.avg;
  const auto& ph = t.at("phase");
  const auto& rho = t.at("density");
  const auto& p = t.at("p");
  std::vector<double> pu, ru;
  for (std::size_t i = 0; i < ph.size(); ++i)
    if (ph[i] != 0.0 && p[i] < a.p.back()) pu.push_back(std::max(0.0, p[i])), ru.push_back(rho[i]);
  const double rho0 = a.density.back(), p0 = a.p.back();
  if (pu.size() < 4 || !(p0 > 0.0)) return f;  // (the caller warns: nothing to fit)
  // objective (branch_only = false) or the plain RMS over the branch (reported)
  auto rms = [&](double g0, double m, bool branch_only = false) {
    ElasticParameters e = law;
    e.unload_g0 = g0, e.unload_m = m;
    const std::vector<double> r = unloading_densities(e, rho0, p0, pu);
    double ss = 0;
    for (std::size_t i = 0; i < r.size(); ++i) ss += (r[i] - ru[i]) * (r[i] - ru[i]);
    // half the weight on the branch, half on its end (the rows are equally spaced in p, so the
    // low-pressure end, where g bends most, is sampled sparsely), as in the reverse-loading fit
    const double end = r.back() - ru.back();
    if (branch_only) return std::sqrt(ss / double(r.size()));
    return std::sqrt(0.5 * ss / double(r.size()) + 0.5 * end * end);
  };
  // grid in (g0, ln m), then two zooms around the best cell: the misfit is smooth but not
  // convex far from its minimum (g0 and m trade off near s = 0)
  double best = std::numeric_limits<double>::infinity(), bg = 1, bm = 1;
  double g_lo = 0.02, g_hi = 1.0, lm_lo = std::log(0.05), lm_hi = std::log(5.0);
  int ng = 50, nm = 40;
  for (int round = 0; round < 3; ++round) {
    const double dg = (g_hi - g_lo) / (ng - 1), dm = (lm_hi - lm_lo) / (nm - 1);
    for (int i = 0; i < ng; ++i)
      for (int k = 0; k < nm; ++k) {
        const double g0 = g_lo + dg * i, m = std::exp(lm_lo + dm * k);
        const double v = rms(g0, m);
        if (v < best) best = v, bg = g0, bm = m;
      }
    g_lo = std::max(0.01, bg - dg), g_hi = std::min(1.0, bg + dg);
    lm_lo = std::log(bm) - dm, lm_hi = std::log(bm) + dm;
    ng = nm = 11;
  }
  f.fitted = bg < 1.0;
  f.g0 = bg;
  f.m = bm;
  f.rms_rho = rms(bg, bm, true);
  f.rms_rho_probe = rms(1.0, 1.0, true);
  f.points = int(pu.size());
  f.rho_unloaded_dem = ru.back();
  ElasticParameters e = law;
  e.unload_g0 = bg, e.unload_m = bm;
  f.rho_unloaded_model = unloading_densities(e, rho0, p0, pu).back();
  e.unload_g0 = 1.0;
  f.rho_unloaded_probe = unloading_densities(e, rho0, p0, pu).back();
  return f;
}

}  // namespace

bool ProcessCurve::uniform() const { return is_uniform(kx, ky); }

bool ProcessCurve::three_distinct() const {
  return std::abs(kx - ky) > 1e-9 && std::abs(kx - 1) > 1e-9 && std::abs(ky - 1) > 1e-9;
}

void apex_table(const std::vector<double>& rho, const std::vector<double>& p, const ElasticParameters& law,
                const Settings& s, std::vector<double>& rho_plast, std::vector<double>& p_a) {
  const std::vector<double> drho = elastic_density_increment(rho, p, law);
  std::vector<double> lx, ry;
  for (std::size_t i = 0; i < rho.size(); ++i)
    if (p[i] >= s.pa_p_min_GPa) lx.push_back(std::log(p[i])), ry.push_back(rho[i] - drho[i]);
  if (lx.size() < 4)
    throw std::invalid_argument("process 1:1: fewer than 4 loading rows with p >= " + fmt(s.pa_p_min_GPa) +
                                " GPa, no p_a(rho_plast) table");
  const double lo = *std::min_element(lx.begin(), lx.end()), hi = *std::max_element(lx.begin(), lx.end());
  // the grid starts at the lowest row at or above the reference pressure (as the whole table did
  // before the rows below it entered) and steps down from there
  double ref_lo = hi;
  for (double x : lx)
    if (x >= std::log(s.pa_node_reference_GPa)) ref_lo = std::min(ref_lo, x);
  ref_lo = std::max(ref_lo, lo);
  const double step = (hi - ref_lo) / double(std::max(4, s.pa_nodes) - 1), h = s.pa_bandwidth;
  const int below = int(std::floor((ref_lo - lo) / step + 1e-9));  // nodes below the reference
  const int m = std::max(4, s.pa_nodes) + below;
  std::vector<double> nodes_lp, nodes_r;
  for (int k = 0; k < m; ++k) {
    const double x0 = ref_lo + step * double(k - below);
    // Gaussian-weighted local line in ln p: smooths the realization noise, keeps the ends unbiased
    double sw = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (std::size_t i = 0; i < lx.size(); ++i) {
      const double u = (lx[i] - x0) / h, w = std::exp(-0.5 * u * u);
      sw += w, sx += w * lx[i], sy += w * ry[i], sxx += w * lx[i] * lx[i], sxy += w * lx[i] * ry[i];
    }
    const double mx = sx / sw, my = sy / sw, vxx = sxx / sw - mx * mx;
    const double slope = vxx > 1e-12 ? (sxy / sw - mx * my) / vxx : 0.0;
    nodes_lp.push_back(x0);
    nodes_r.push_back(my + slope * (x0 - mx));
  }
  const std::vector<double> mono = isotonic_increasing(nodes_r);
  rho_plast.clear();
  p_a.clear();
  for (int k = 0; k < m; ++k) {
    if (!rho_plast.empty() && mono[k] <= rho_plast.back() + 1e-6) continue;
    rho_plast.push_back(mono[k]);
    p_a.push_back(std::exp(nodes_lp[k]));
  }
  if (rho_plast.size() < 2) throw std::invalid_argument("process 1:1: rho_plast never increases with p, no p_a table");
}

std::vector<ProcessCurve> average_campaign(const CampaignData& data, const AverageSettings& s,
                                           const std::vector<std::vector<int>>* picks) {
  std::vector<ProcessCurve> out;
  for (std::size_t i = 0; i < data.processes.size(); ++i) {
    const ProcessRuns& pr = data.processes[i];
    std::vector<const Table*> runs;
    if (picks) for (int k : (*picks)[i]) runs.push_back(&pr.runs[std::size_t(k)]);
    else for (const Table& t : pr.runs) runs.push_back(&t);
    ProcessCurve c;
    c.name = pr.name();
    c.kx = pr.kx;
    c.ky = pr.ky;
    c.realizations = int(runs.size());
    c.avg = average_runs(runs, s, "process " + c.name);
    out.push_back(std::move(c));
  }
  return out;
}

Result calibrate(const std::vector<ProcessCurve>& curves_in, const Settings& s) {
  if (s.levels.size() < 2) throw std::invalid_argument("--levels: at least 2 rho_plast levels are needed");
  std::vector<const ProcessCurve*> curves;
  for (const ProcessCurve& c : curves_in) curves.push_back(&c);
  std::sort(curves.begin(), curves.end(), [](auto* a, auto* b) { return a->name < b->name; });
  Result r;
  r.unload_level = s.unload_level;
  r.flow_direction = s.flow_direction;
  const ProcessCurve* uniform = nullptr;
  for (const ProcessCurve* c : curves)
    if (is_uniform(c->kx, c->ky)) uniform = c;
  if (!uniform)
    throw std::invalid_argument("process 1:1 (uniform compression) is missing from the data: p_a(rho_plast) of Eq. (14) "
                                "is its curve");

  // 1. Elastic: Eq. (9) per process, Eq. (12) over processes without extension.
  for (const ProcessCurve* c : curves) r.processes.push_back(analyse_loading(*c));
  std::vector<double> rho_fit, K_fit;
  for (std::size_t k = 0; k < curves.size(); ++k) {
    ProcessAnalysis& a = r.processes[k];
    if (curves[k]->extension()) {
      r.K_excluded.push_back(a.name);
      continue;
    }
    a.in_K_fit = true;
    r.K_processes.push_back(a.name);
    for (std::size_t i = 0; i < a.density.size(); ++i)
      if (std::isfinite(a.K_probe[i]) && a.K_probe[i] > 0 && a.density[i] >= s.k_fit_rho_min)
        rho_fit.push_back(a.density[i]), K_fit.push_back(a.K_probe[i]);
  }
  r.K = fit_bulk_law(rho_fit, K_fit);
  ElasticParameters law;
  law.k1_GPa = r.K.k1_GPa;
  law.k2_GPa = r.K.k2_GPa;
  law.k3 = r.K.k3;
  for (ProcessAnalysis& a : r.processes) {
    double ss = 0;
    int n = 0;
    for (std::size_t i = 0; i < a.density.size(); ++i)
      if (std::isfinite(a.K_probe[i]) && a.K_probe[i] > 0)
        ss += std::pow(a.K_probe[i] - bulk_modulus_GPa(law, a.density[i]), 2), ++n;
    a.K_rms_GPa = n ? std::sqrt(ss / n) : nan_value;
  }

  // 2. Elastic-plastic split, Eqs. (13), (15); rho_inf.
  for (ProcessAnalysis& a : r.processes) split(a, law, s, r.warnings);
  const ProcessAnalysis* ua = nullptr;
  for (const ProcessAnalysis& a : r.processes)
    if (is_uniform(a.kx, a.ky)) ua = &a;
  apex_table(ua->density, ua->p, law, s, r.pa_rho_plast, r.pa_GPa);
  if (s.unloading_softening) {
    r.unloading = fit_unloading(*uniform, *ua, law);
    if (r.unloading.fitted && r.unloading.g0 <= 0.01 + 1e-9)
      r.warnings.push_back("elastic.unloading: g0 at its lower bound 0.01 (the relaxed 1:1 unloading would take a softer "
                           "start; the bound keeps the first increment from a stress-free state away from zero stiffness)");
    if (!r.unloading.fitted)
      r.warnings.push_back("process 1:1: fewer than 4 unloading rows, p <= 0 at p_max, or no softening that fits "
                           "better than the probe moduli: no elastic.unloading, the model unloads with the probe moduli");
  }
  YieldParameters yp;
  yp.rho_plast = r.pa_rho_plast;
  yp.p_a_GPa = r.pa_GPa;
  const ApexTable apex(yp);

  // 3. Yield surface points and Eq. (14) per level.
  std::vector<double> levels = s.levels;
  std::sort(levels.begin(), levels.end());
  std::vector<std::string> unreached;
  for (double L : levels)
    if (!(L <= max_of(ua->rho_plast) && L >= r.pa_rho_plast.front() && L <= r.pa_rho_plast.back()))
      unreached.push_back(fmt(L));
  if (!unreached.empty()) {
    std::string list;
    for (const std::string& u : unreached) list += (list.empty() ? "" : ", ") + u;
    throw std::invalid_argument("rho_plast level(s) " + list + " never reached by process 1:1 (its rho_plast spans " +
                                fmt(r.pa_rho_plast.front(), "%.4f") + " to " + fmt(r.pa_rho_plast.back(), "%.4f") +
                                " up to p_max): choose --levels inside that range");
  }
  // Points: every process where it crosses each level; the usable ones (sheared, p < p_a) enter
  // the fits of the surface's shape.
  struct ShapeRow {
    double level, x, y;  // y = tau / p_a
  };
  std::vector<ShapeRow> shape_rows;
  for (double L : levels) {
    LevelFit lf;
    lf.level = L;
    lf.p_a = apex.p_a_GPa(L);
    {
      std::size_t i;
      double w;
      lf.p_a_raw = crossing(ua->rho_plast, L, i, w) ? lerp(ua->p, i, w) : nan_value;
    }
    for (std::size_t k = 0; k < r.processes.size(); ++k) {
      const ProcessAnalysis& a = r.processes[k];
      std::size_t i;
      double w;
      if (!crossing(a.rho_plast, L, i, w)) {
        r.warnings.push_back("process " + a.name + " never reaches rho_plast = " + fmt(L) + " (it ends at " +
                             fmt(a.rho_plast_pmax, "%.4f") + "); no point there");
        continue;
      }
      LevelPoint pt;
      pt.process = a.name;
      pt.level = L;
      pt.density = lerp(a.density, i, w);
      pt.p = lerp(a.p, i, w);
      pt.tau = lerp(a.tau, i, w);
      pt.p_x = lerp(a.p_x, i, w);
      pt.p_y = lerp(a.p_y, i, w);
      pt.p_z = lerp(a.p_z, i, w);
      pt.p_a = lf.p_a;
      pt.p_y_coaxial = nan_value;
      r.points.push_back(pt);
      if (is_uniform(a.kx, a.ky)) continue;
      const double x = pt.p / lf.p_a;
      if (x >= 1) {
        r.warnings.push_back("process " + a.name + " at rho_plast = " + fmt(L) + ": p = " + fmt(pt.p, "%.4f") +
                             " GPa >= p_a = " + fmt(lf.p_a, "%.4f") + " GPa, outside Eq. (14); not fitted");
        continue;
      }
      shape_rows.push_back({L, x, pt.tau / lf.p_a});
      ++lf.points;
    }
    if (lf.points < 2)
      throw std::invalid_argument("rho_plast level " + fmt(L) + ": " + std::to_string(lf.points) +
                                  " usable point(s) off the p axis; Eq. (14) needs 2 at different p/p_a");
    r.levels.push_back(lf);
  }

  // The laws tau_i = c0 + c1 rho_plast by one (bounded) least-squares fit of the surface to all
  // points at once, in tau/p_a: the same as fitting the per-level (tau1, tau2) with their full covariance.
  // Within a level the two are strongly anticorrelated where its points sit near the apex
  // (p/p_a -> 1), so a plain fit through the per-level values is dragged by such a level
  // (rho_plast = 0.55 at N = 400). With the apex steepness, ln k is linear in rho_plast through
  // its values at the lowest and highest level: for given k the surface is linear in the four
  // coefficients (a separable least-squares problem), so the two values of ln k are found by
  // Nelder-Mead on the residual of that linear fit (variable projection).
  const double L_lo = levels.front(), L_hi = levels.back();
  auto k_law = [&](double lnk_lo, double lnk_hi) {
    LinearLaw lnk;
    lnk.c1 = (lnk_hi - lnk_lo) / (L_hi - L_lo);
    lnk.c0 = lnk_lo - lnk.c1 * L_lo;
    return lnk;
  };
  // The four coefficients are the laws' values at the lowest and highest level, each >= tau_min:
  // tau1 > 0 keeps the stress-free state inside the surface, tau2 > 0 closes it on the tension
  // side (both are required by the material). The DEM's points sit near the apex at low density
  // and say little about the cohesion there: unbounded, the fit trades tau1 < 0 against tau2.
  // Bounded least squares in 4 unknowns, exactly: the best feasible solution over the 16 sets of
  // active bounds.
  constexpr double tau_min = 0.05;
  const double D = L_hi - L_lo;
  auto joint_fit = [&](bool with_k, const LinearLaw& lnk, Eigen::Vector4d& c) {
    Eigen::MatrixXd A(long(shape_rows.size()), 4);
    Eigen::VectorXd y(long(shape_rows.size()));
    for (std::size_t i = 0; i < shape_rows.size(); ++i) {
      const ShapeRow& row = shape_rows[i];
      const double f1 = yield_shape_sqrt(row.x, with_k ? std::exp(lnk.at(row.level)) : 0.0), f2 = row.x * f1;
      const double w_lo = (L_hi - row.level) / D, w_hi = (row.level - L_lo) / D;
      A.row(long(i)) << f1 * w_lo, f1 * w_hi, f2 * w_lo, f2 * w_hi;
      y(long(i)) = row.y;
    }
    double best = std::numeric_limits<double>::infinity();
    Eigen::Vector4d v_best = Eigen::Vector4d::Constant(tau_min);
    for (int active = 0; active < 16; ++active) {
      std::vector<int> free;
      Eigen::VectorXd rhs = y;
      for (int j = 0; j < 4; ++j)
        if (active & (1 << j)) rhs -= tau_min * A.col(j);
        else free.push_back(j);
      Eigen::Vector4d v = Eigen::Vector4d::Constant(tau_min);
      if (!free.empty()) {
        Eigen::MatrixXd Af(A.rows(), long(free.size()));
        for (std::size_t j = 0; j < free.size(); ++j) Af.col(long(j)) = A.col(free[j]);
        const Eigen::VectorXd vf = Af.colPivHouseholderQr().solve(rhs);
        bool feasible = true;
        for (std::size_t j = 0; j < free.size(); ++j) feasible = feasible && vf(long(j)) >= tau_min;
        if (!feasible) continue;
        for (std::size_t j = 0; j < free.size(); ++j) v(free[j]) = vf(long(j));
      }
      const double e = (A * v - y).squaredNorm();
      if (e < best) best = e, v_best = v;
      if (active == 0) break;  // the unconstrained fit is feasible, so it is the optimum
    }
    // back to tau_i = c0 + c1 rho_plast
    const double c1_1 = (v_best(1) - v_best(0)) / D, c1_2 = (v_best(3) - v_best(2)) / D;
    c << v_best(0) - c1_1 * L_lo, c1_1, v_best(2) - c1_2 * L_lo, c1_2;
    return best;
  };
  {
    Eigen::Vector4d c;
    const double n_rows = double(std::max<std::size_t>(1, shape_rows.size()));
    r.law_rms_tau_over_pa_eq14 = std::sqrt(joint_fit(false, {}, c) / n_rows);
    r.has_apex_steepness = s.apex_steepness;
    if (s.apex_steepness) {
      // ln k within [-8, ln 200]: k = e^-8 is Eq. (14) to 1e-4 in phi, 200 the model file's bound
      const double lo_b = -8.0, hi_b = std::log(200.0) * (1 - 1e-12);
      auto ssr = [&](const Eigen::Vector2d& v) {
        Eigen::Vector4d cc;
        return joint_fit(true, k_law(std::clamp(v(0), lo_b, hi_b), std::clamp(v(1), lo_b, hi_b)), cc);
      };
      Eigen::Vector2d best(lo_b, lo_b);
      double best_v = ssr(best);
      for (double a0 = lo_b; a0 <= hi_b + 1e-9; a0 += (hi_b - lo_b) / 8)
        for (double a1 = lo_b; a1 <= hi_b + 1e-9; a1 += (hi_b - lo_b) / 8) {
          const Eigen::Vector2d v(a0, a1);
          const double e = ssr(v);
          if (e < best_v) best_v = e, best = v;
        }
      best = nelder_mead_2d(ssr, best, 0.5, 400);
      best(0) = std::clamp(best(0), lo_b, hi_b);
      best(1) = std::clamp(best(1), lo_b, hi_b);
      r.ln_apex_law = k_law(best(0), best(1));
      for (int e = 0; e < 2; ++e)
        if (best(e) >= hi_b - 1e-6)
          r.warnings.push_back("apex steepness: k at its bound 200 at rho_plast = " + fmt(e ? L_hi : L_lo) +
                               " (the points there lie on a cap steeper than the form can draw, or too few to say)");
    }
    r.law_rms_tau_over_pa = std::sqrt(joint_fit(s.apex_steepness, r.ln_apex_law, c) / n_rows);
    r.tau1_law.c0 = c(0), r.tau1_law.c1 = c(1), r.tau2_law.c0 = c(2), r.tau2_law.c1 = c(3);
  }

  // Per level: (tau1, tau2) with the level's k from the law (a linear fit), for the table and
  // for the spread of the per-level values about the laws.
  for (LevelFit& lf : r.levels) {
    const double kL = r.apex_k(lf.level);
    double a11 = 0, a12 = 0, a22 = 0, b1 = 0, b2 = 0;
    for (const ShapeRow& row : shape_rows) {
      if (row.level != lf.level) continue;
      const double f1 = yield_shape_sqrt(row.x, kL), f2 = row.x * f1;
      a11 += f1 * f1, a12 += f1 * f2, a22 += f2 * f2, b1 += f1 * row.y, b2 += f2 * row.y;
    }
    const double det = a11 * a22 - a12 * a12;
    if (!(std::abs(det) > 1e-14 * (a11 * a22 + 1e-300)))
      throw std::invalid_argument("rho_plast level " + fmt(lf.level) + ": " + std::to_string(lf.points) +
                                  " usable point(s) off the p axis; Eq. (14) needs 2 at different p/p_a");
    lf.tau1 = (a22 * b1 - a12 * b2) / det;
    lf.tau2 = (a11 * b2 - a12 * b1) / det;
    lf.inv11 = a22 / det;
    lf.inv22 = a11 / det;
  }
  // Residual variance of tau/p_a pooled over the levels (a level with 2 points has none of its
  // own); each level's tau1, tau2 then get the standard error its geometry (spread of p/p_a) allows.
  double ssr = 0, dof = 0;
  for (LevelFit& lf : r.levels) {
    const double kL = r.apex_k(lf.level);
    for (const ShapeRow& row : shape_rows)
      if (row.level == lf.level)
        ssr += std::pow(row.y - (lf.tau1 + lf.tau2 * row.x) * yield_shape_sqrt(row.x, kL), 2);
    dof += lf.points - 2;
  }
  const double s2 = dof > 0 ? ssr / dof : 1.0;
  std::vector<double> lv, t1, t2;
  for (LevelFit& lf : r.levels) {
    lf.tau1_se = std::sqrt(s2 * lf.inv11);
    lf.tau2_se = std::sqrt(s2 * lf.inv22);
    lv.push_back(lf.level), t1.push_back(lf.tau1), t2.push_back(lf.tau2);
  }
  // rms of the per-level values about the laws
  for (auto [fit, values] : {std::pair{&r.tau1_law, &t1}, std::pair{&r.tau2_law, &t2}}) {
    double e = 0;
    for (std::size_t i = 0; i < lv.size(); ++i) e += std::pow((*values)[i] - fit->c0 - fit->c1 * lv[i], 2);
    fit->rms = std::sqrt(e / double(lv.size()));
    fit->points = int(lv.size());
  }
  for (LevelFit& lf : r.levels) {
    double ss = 0;
    for (LevelPoint& pt : r.points) {
      if (pt.level != lf.level) continue;
      const double kL = r.apex_k(lf.level);
      pt.residual_level = pt.tau - yield_tau_GPa(pt.p, lf.p_a, lf.tau1, lf.tau2, kL);
      pt.residual_law = pt.tau - yield_tau_GPa(pt.p, lf.p_a, r.tau1_law.c0 + r.tau1_law.c1 * lf.level,
                                               r.tau2_law.c0 + r.tau2_law.c1 * lf.level, kL);
      ss += pt.residual_level * pt.residual_level;
    }
    int n = 0;
    for (const LevelPoint& pt : r.points) n += pt.level == lf.level;
    lf.rms_GPa = std::sqrt(ss / std::max(1, n));
  }

  // 4. Flow rule at every intersection; Eq. (16) along three-rate processes.
  std::vector<double> taup, om, omw;
  std::vector<FlowDirectionPoint> flow_points;
  for (LevelPoint& pt : r.points) {
    const auto it = std::find_if(r.processes.begin(), r.processes.end(), [&](auto& a) { return a.name == pt.process; });
    const ProcessAnalysis& a = *it;
    std::vector<double> sl;
    if (!local_slopes(a.density, {&a.p, &a.tau, &a.eps_p_xx, &a.eps_p_yy, &a.eps_p_zz}, pt.density, s.slope_window, sl)) {
      r.warnings.push_back("process " + a.name + " at rho_plast = " + fmt(pt.level) +
                           ": fewer than 3 rows inside the slope window");
      continue;
    }
    const Vec3 dep{sl[2], sl[3], sl[4]};
    const std::size_t k = std::size_t(it - r.processes.begin());
    if (curves[k]->three_distinct()) pt.p_y_coaxial = coaxial_p_y(dep, pt.p_x, pt.p_z);
    if (is_uniform(a.kx, a.ky)) continue;
    const auto e = plastic_invariants(dep);
    const double ne = std::hypot(e[0], e[1]), nt = std::hypot(sl[0], sl[1]);
    if (!(ne > 0 && nt > 0 && sl[0] > 0)) {
      r.warnings.push_back("process " + a.name + " at rho_plast = " + fmt(pt.level) +
                           ": p does not rise along the path there, no tau_p");
      continue;
    }
    const double t1L = r.tau1_law.c0 + r.tau1_law.c1 * pt.level, t2L = r.tau2_law.c0 + r.tau2_law.c1 * pt.level;
    const double kL = r.apex_k(pt.level);
    const double tau_s = pt.p < pt.p_a ? yield_tau_GPa(pt.p, pt.p_a, t1L, t2L, kL) : pt.tau;
    pt.v = {e[0] / ne, e[1] / ne};
    pt.n = yield_normal(pt.p, tau_s, pt.p_a, t1L, t2L, kL);
    if (s.flow_direction == FlowDirection::secant) {
      // the secant rule's t and tau_p: the state's own direction in (p, tau)
      const double ns = std::hypot(pt.p, pt.tau);
      pt.t = {pt.p / ns, pt.tau / ns};
      pt.tau_p = pt.tau / pt.p;
    } else {
      pt.t = {sl[0] / nt, sl[1] / nt};
      pt.tau_p = sl[1] / sl[0];
    }
    pt.omega = omega_eq21(pt.v, pt.n, pt.t);
    // Near the apex n and t both point along p and Eq. (21) is 0/0: omega is not measurable there.
    const double angle_deg = std::acos(std::min(1.0, pt.n[0] * pt.t[0] + pt.n[1] * pt.t[1])) * 180.0 / 3.14159265358979;
    const bool fitted_level = pt.level >= s.omega_level_min, measurable = angle_deg >= s.omega_min_angle_deg;
    pt.has_flow = std::isfinite(pt.omega) && measurable && fitted_level;
    if (std::isfinite(pt.omega) && !measurable && fitted_level)
      r.warnings.push_back("process " + a.name + " at rho_plast = " + fmt(pt.level) + ": normal and path direction only " +
                           fmt(angle_deg, "%.2g") + " degrees apart, omega (Eq. 21) not measurable; left out of Eq. (22)");
    if (pt.has_flow) {
      // Weight by how well Eq. (21) determines omega here: its sensitivity to the direction of v
      // (the plastic strain rate, the noisiest of the three) is large where n and t nearly
      // coincide, as on the steep cap at low density, where single points gave omega = -3 ... 5.
      const double d = 1e-4, c = std::cos(d), sn = std::sin(d);
      const std::array<double, 2> vp{pt.v[0] * c - pt.v[1] * sn, pt.v[0] * sn + pt.v[1] * c},
          vm{pt.v[0] * c + pt.v[1] * sn, -pt.v[0] * sn + pt.v[1] * c};
      const double sens = std::fabs(omega_eq21(vp, pt.n, pt.t) - omega_eq21(vm, pt.n, pt.t)) / (2 * d);
      // one degree of scatter in v's direction: weight 1 / (variance of omega it gives + 0.1^2)
      const double sd = sens * 3.14159265358979 / 180.0;
      pt.omega_weight = 1.0 / (sd * sd + 0.01);
      taup.push_back(pt.tau_p), om.push_back(pt.omega), omw.push_back(pt.omega_weight);
      flow_points.push_back({pt.tau_p, pt.v, pt.n, pt.t});
    }
  }
  // Eq. (22) is the line through the measured omega, weighted by its conditioning. Where that
  // line is not admissible (omega2 below its bound: on data/dem_defaults it came out
  // omega = -0.32 + 2.24 tau_p, pulled by points of omega = -5 ... -1 whose v lies outside the
  // cone between n and t), it is fitted to the flow directions themselves instead
  // (calibration_formulas.hpp), which weighs each point by what omega changes there.
  r.omega_line = fit_line_weighted(taup, om, omw, "omega(tau_p), Eq. (22)");
  r.omega_directions = fit_omega_to_flow_directions(flow_points, r.omega_line, s.omega2_min);
  r.omega_from_directions = -r.omega_line.c1 < s.omega2_min;
  r.omega_law = r.omega_from_directions ? r.omega_directions : r.omega_line;
  r.omega_law_rms = 0.0;
  for (std::size_t i = 0; i < taup.size(); ++i) {
    const double e = std::clamp(r.omega_law.c0 + r.omega_law.c1 * taup[i], 0.0, 1.0) - om[i];
    r.omega_law_rms += e * e;
  }
  r.omega_law_rms = std::sqrt(r.omega_law_rms / double(std::max<std::size_t>(1, taup.size())));
  for (std::size_t k = 0; k < curves.size(); ++k) {
    ProcessAnalysis& a = r.processes[k];
    a.p_y_coaxial.assign(a.density.size(), nan_value);
    if (!curves[k]->three_distinct()) continue;
    std::vector<double> sl;
    for (std::size_t i = 0; i < a.density.size(); ++i)
      if (local_slopes(a.density, {&a.eps_p_xx, &a.eps_p_yy, &a.eps_p_zz}, a.density[i], s.slope_window, sl))
        a.p_y_coaxial[i] = coaxial_p_y({sl[0], sl[1], sl[2]}, a.p_x[i], a.p_z[i]);
  }
  try {
    const auto [lo, hi] = r.admissible_range();
    if (lo > levels.front() || hi < levels.back())
      r.warnings.push_back("the laws give tau1 <= 0 or tau2 <= 0 at some levels: the model's rho_plast_range is cut to [" +
                           fmt(lo) + ", " + fmt(hi) + "] (tau1, tau2 held at its ends outside)");
  } catch (const std::invalid_argument& e) {
    r.warnings.push_back(e.what());
  }
  if (s.shear_hardening) {
    try {
      ModelParameters m = r.model();
      m.validate();
      r.shear = fit_shear(curves_in, m, s);
      if (!r.shear.fitted)
        r.warnings.push_back("no sheared process with loading rows, or shear hardening fits no better than "
                             "without: no yield.shear_hardening");
    } catch (const std::exception& e) {
      r.warnings.push_back(std::string("shear-hardening fit skipped: ") + e.what());
    }
  }
  if (s.reverse_loading) {
    try {
      ModelParameters m = r.model();
      m.validate();
      m.reverse.reference = s.reverse_reference;
      r.reverse = fit_reverse(curves_in, m, s.reverse_strain_step, s.reverse_end_weight, s.flow_direction);
      if (!r.reverse.fitted)
        r.warnings.push_back("no sheared process with an unloading branch, or reverse loading fits no better than "
                             "without: no yield.reverse");
    } catch (const std::exception& e) {
      r.warnings.push_back(std::string("reverse-loading fit skipped: ") + e.what());
    }
  }
  if (s.refine_evaluations > 0) {
    try {
      ModelParameters m = r.model();
      m.validate();
      r.refine = refine_jointly(curves_in, m, s);
      if (!r.refine.fitted)
        r.warnings.push_back("joint refinement: no point of " + std::to_string(r.refine.evaluations) +
                             " evaluations improved on the sequential fit; its numbers are kept");
    } catch (const std::exception& e) {
      r.refine.skipped = e.what();
      r.warnings.push_back(std::string("joint refinement skipped: ") + e.what());
    }
  }
  return r;
}

std::vector<std::pair<std::string, double>> Result::scalars() const {
  std::vector<std::pair<std::string, double>> s = {
      {"k1_GPa", K.k1_GPa},     {"k2_GPa", K.k2_GPa},     {"k3", K.k3},
      {"tau1.c0", tau1_law.c0}, {"tau1.c1", tau1_law.c1}, {"tau2.c0", tau2_law.c0},
      {"tau2.c1", tau2_law.c1}, {"omega1", omega_law.c0}, {"omega2", -omega_law.c1}};
  if (has_apex_steepness) {
    s.push_back({"apex_steepness.ln_k.c0", ln_apex_law.c0});
    s.push_back({"apex_steepness.ln_k.c1", ln_apex_law.c1});
  }
  if (unloading.fitted) {
    s.push_back({"unloading.g0", unloading.g0});
    s.push_back({"unloading.m", unloading.m});
  }
  for (const LevelFit& l : levels) {
    s.push_back({"level " + fmt(l.level) + " tau1", l.tau1});
    s.push_back({"level " + fmt(l.level) + " tau2", l.tau2});
    s.push_back({"level " + fmt(l.level) + " p_a_GPa", l.p_a});
    if (has_apex_steepness) s.push_back({"level " + fmt(l.level) + " k", apex_k(l.level)});
  }
  for (const ProcessAnalysis& a : processes) {
    if (std::isfinite(a.rho_inf.c0)) {
      s.push_back({a.name + " rho_inf", a.rho_inf.c0});
      s.push_back({a.name + " k_rho", -a.rho_inf.c1});
    }
    s.push_back({a.name + " drho_ela(pmax)", a.drho_ela_pmax});
    s.push_back({a.name + " rho(pmax)", a.rho_pmax});
    s.push_back({a.name + " rho_plast(pmax)", a.rho_plast_pmax});
    s.push_back({a.name + " drho_u", a.drho_unload});
    for (double d : {0.5, 0.6, 0.7}) {
      for (int comp = 0; comp < 2; ++comp) {
        const std::vector<double>& nu = comp ? a.nu_y : a.nu_x;
        double sum = 0;
        int n = 0;
        for (std::size_t i = 0; i < a.density.size(); ++i)
          if (std::abs(a.density[i] - d) <= 0.025 && std::isfinite(nu[i])) sum += nu[i], ++n;
        if (n) s.push_back({a.name + (comp ? " nu_y" : " nu_x") + "(rho=" + fmt(d) + ")", sum / n});
      }
    }
  }
  for (const LevelPoint& p : points) {
    const std::string k = p.process + " @" + fmt(p.level);
    s.push_back({k + " p", p.p});
    s.push_back({k + " tau", p.tau});
    if (p.has_flow) {
      s.push_back({k + " tau_p", p.tau_p});
      s.push_back({k + " omega", p.omega});
    }
    if (std::isfinite(p.p_y_coaxial)) s.push_back({k + " p_y - p_y_ass", p.p_y - p.p_y_coaxial});
  }
  return s;
}

std::vector<std::pair<std::string, double>> Result::model_scalars() const {
  const ModelParameters m = model();
  std::vector<std::pair<std::string, double>> s = {
      {"model.elastic.k1_GPa", m.elastic.k1_GPa},  {"model.elastic.k2_GPa", m.elastic.k2_GPa},
      {"model.elastic.k3", m.elastic.k3},          {"model.yield.tau1.c0", m.yield.tau1.c0},
      {"model.yield.tau1.c1", m.yield.tau1.c1},    {"model.yield.tau2.c0", m.yield.tau2.c0},
      {"model.yield.tau2.c1", m.yield.tau2.c1},    {"model.flow.omega1", m.flow.omega1},
      {"model.flow.omega2", m.flow.omega2}};
  // the model file's nu block holds nu0, nu1 whatever the law (calibration_output.cpp)
  s.push_back({"model.elastic.nu.nu0", m.elastic.nu0});
  s.push_back({"model.elastic.nu.nu1", m.elastic.nu1});
  if (m.elastic.unload_softening()) {
    s.push_back({"model.elastic.unloading.g0", m.elastic.unload_g0});
    s.push_back({"model.elastic.unloading.m", m.elastic.unload_m});
  }
  if (m.yield.has_apex_steepness) {
    s.push_back({"model.yield.apex_steepness.ln_k.c0", m.yield.ln_apex_steepness.c0});
    s.push_back({"model.yield.apex_steepness.ln_k.c1", m.yield.ln_apex_steepness.c1});
  }
  const ShearHardening& sh = m.shear;
  if (sh.active()) {
    s.push_back({"model.yield.shear_hardening.eta", sh.eta});
    s.push_back({"model.yield.shear_hardening.threshold", sh.threshold});
    s.push_back({"model.yield.shear_hardening.recovery_density", sh.recovery_density});
    s.push_back({"model.yield.shear_hardening.fade_rho_plast[0]", sh.fade_start});
    s.push_back({"model.yield.shear_hardening.fade_rho_plast[1]", sh.fade_end});
    if (sh.path.present) {
      s.push_back({"model.yield.shear_hardening.path.eta_ratio_slope", sh.path.eta_ratio_slope});
      s.push_back({"model.yield.shear_hardening.path.eta_lode_slope", sh.path.eta_lode_slope});
      s.push_back({"model.yield.shear_hardening.path.recovery_ratio_slope", sh.path.recovery_ratio_slope});
    }
  }
  if (m.reverse.active()) {
    s.push_back({"model.yield.reverse.ratio", m.reverse.ratio});
    s.push_back({"model.yield.reverse.memory_strain", m.reverse.memory_strain});
  }
  return s;
}

std::pair<double, double> Result::admissible_range() const {
  // the longest run of consecutive levels where both laws stay > 0 (Eq. 14 must contain p = 0)
  std::size_t best_a = 0, best_n = 0;
  for (std::size_t a = 0; a < levels.size();) {
    std::size_t e = a;
    while (e < levels.size() && tau1_law.c0 + tau1_law.c1 * levels[e].level > 0 &&
           tau2_law.c0 + tau2_law.c1 * levels[e].level > 0)
      ++e;
    if (e - a > best_n) best_a = a, best_n = e - a;
    a = e + 1;
  }
  if (best_n < 2) {
    std::string list;
    for (const LevelFit& l : levels)
      list += (list.empty() ? "" : ", ") + fmt(l.level) + ": tau1 = " + fmt(tau1_law.c0 + tau1_law.c1 * l.level, "%.3g") +
              ", tau2 = " + fmt(tau2_law.c0 + tau2_law.c1 * l.level, "%.3g");
    throw std::invalid_argument("the fitted laws tau1(rho_plast), tau2(rho_plast) are > 0 (as the material requires) "
                                "at fewer than 2 consecutive levels (" + list + "); try other --levels");
  }
  return {levels[best_a].level, levels[best_a + best_n - 1].level};
}

ModelParameters Result::model() const {
  if (refine.fitted) return refine.model;  // the sequential fit's model below, with the refined numbers
  ModelParameters m;
  m.elastic.law = ElasticLaw::k_rho_eq15;
  m.elastic.k1_GPa = K.k1_GPa;
  m.elastic.k2_GPa = K.k2_GPa;
  m.elastic.k3 = K.k3;
  if (unloading.fitted) m.elastic.unload_g0 = unloading.g0, m.elastic.unload_m = unloading.m;
  m.elastic.unload_level = unload_level;
  for (const ProcessAnalysis& a : processes) {
    if (!(std::abs(a.kx) < 1e-9 && std::abs(a.ky) < 1e-9)) continue;  // nu(rho) from "0:0", the die-pressing alternative
    std::vector<double> x, y;
    for (std::size_t i = 0; i < a.density.size(); ++i)
      if (a.density[i] >= 0.45 && std::isfinite(a.nu_x[i])) x.push_back(a.density[i]), y.push_back(a.nu_x[i]);
    if (x.size() >= 2) {
      const LineFit f = fit_line(x, y, "nu(rho) of 0:0");
      m.elastic.nu0 = f.c0;
      m.elastic.nu1 = f.c1;
    }
  }
  m.yield.rho_plast = pa_rho_plast;
  m.yield.p_a_GPa = pa_GPa;
  m.yield.tau1 = {tau1_law.c0, tau1_law.c1};
  m.yield.tau2 = {tau2_law.c0, tau2_law.c1};
  m.yield.has_apex_steepness = has_apex_steepness;
  m.yield.ln_apex_steepness = ln_apex_law;
  const auto [lo, hi] = admissible_range();
  m.yield.rho_plast_min = lo;
  m.yield.rho_plast_max = hi;
  m.flow.omega1 = omega_law.c0;
  m.flow.omega2 = -omega_law.c1;
  m.flow.fitted_for_secant = flow_direction == FlowDirection::secant;
  if (shear.fitted) m.shear = shear.shear;
  if (reverse.fitted) {
    m.reverse.ratio = reverse.ratio;
    m.reverse.memory_strain = reverse.memory_strain;
    m.reverse.reference = reverse.reference;
  }
  return m;
}

}  // namespace nanopress::constitutive::calibration
