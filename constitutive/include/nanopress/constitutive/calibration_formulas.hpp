#pragma once
// The paper's formulas as the calibration evaluates them, one function each, so that every one
// can be checked against a hand-computed case (tests/constitutive/test_calibration_formulas.cpp).
// Signs: pressures compression positive, strains logarithmic and compression negative,
// volumetric plastic strain e^p = -tr(d eps^p) compaction positive (docs/calibration.md).
#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <functional>
#include <limits>
#include <cmath>
#include <utility>
#include <vector>

#include "nanopress/constitutive/model_parameters.hpp"

namespace nanopress::constitutive::calibration {

using Vec3 = std::array<double, 3>;

/// Eq. (9): K_p = rho dp/drho|_ela = dp_ela / d eps_vol with d rho / rho = d eps_vol, where
/// d eps_vol = -(d eps_xx + d eps_yy + d eps_zz) is the volumetric compression of the step
/// and dp_ela = (dp_x + dp_y + dp_z)/3 its elastic-probe pressure increment [GPa].
double bulk_modulus_probe_GPa(const Vec3& dp_ela_GPa, double deps_vol);

/// Eq. (11-a/b), all processes at once: Hooke (10) under d eps = (kx, ky, 1) d eps_zz gives
/// dp_i/dp_z = [s(1-a) + 3 a k_i] / [s(1-a) + 3 a], s = kx+ky+1, a = (1-2nu)/(1+nu); solved for
/// nu from the ratio r = dp_i/dp_z of component i (0 = x, 1 = y). Undefined (NaN) where k_i = 1,
/// where r does not determine nu. Reduces to (11-a) for "0.5;1", "0;1", "0;0", to (11-b) for "0;0.5".
double poisson_from_ratio(double ratio, double kx, double ky, int component);

/// Eq. (13) along a loading curve: drho_ela(p_i) = integral_0^{p_i} rho / K(rho) dp, trapezoids in p
/// between rows, the first from p = 0 with rho of the first row.
std::vector<double> elastic_density_increment(const std::vector<double>& rho, const std::vector<double>& p_GPa,
                                              const ElasticParameters& law);

/// Eq. (15): d eps^p_ii = d eps_ii - d eps^e_ii, d eps^e_ii = -dp_i / (3 K).
Vec3 plastic_strain_increment(const Vec3& deps, const Vec3& dp_GPa, double K_GPa);

/// (e^p, gamma^p) of a diagonal plastic strain increment: e^p = -tr, gamma^p = |dev| (plain norm),
/// the pair the material's return mapping uses (p_tr - p = K e^p, tau_tr - tau = 2G gamma^p).
std::array<double, 2> plastic_invariants(const Vec3& deps_p);

/// Eq. (16): p_y that coaxiality of stress and plastic strain-rate deviators implies.
double coaxial_p_y(const Vec3& deps_p, double p_x_GPa, double p_z_GPa);

/// Unit normal (d f/dp, d f/dtau)/|.| of the squared yield form f = (tau/p_a)^2 - (tau1 + tau2 x)^2 phi(x),
/// x = p/p_a, phi = 1 - x for apex steepness k = 0 (Eq. 14), as the material evaluates it
/// (constitutive/src/local_problem.hpp, apex_shape.hpp).
std::array<double, 2> yield_normal(double p_GPa, double tau_GPa, double p_a_GPa, double tau1, double tau2,
                                   double apex_k = 0.0);

/// tau on the surface at p: p_a (tau1 + tau2 x) sqrt(phi(x)), 0 for x >= 1.
double yield_tau_GPa(double p_GPa, double p_a_GPa, double tau1, double tau2, double apex_k = 0.0);

/// sqrt(phi(x; k)) for x < 1 (0 beyond): the shape factor that multiplies p_a (tau1 + tau2 x).
double yield_shape_sqrt(double x, double apex_k);

/// Eq. (21): omega such that v is parallel to (1-omega) n + omega t (unit vectors in the
/// (e, gamma) / (p, tau) plane). NaN where n and t are parallel (uniform compression).
double omega_eq21(const std::array<double, 2>& v, const std::array<double, 2>& n, const std::array<double, 2>& t);

struct LineFit {
  double c0 = 0, c1 = 0;      ///< y = c0 + c1 x
  double rms = 0;             ///< root mean square residual
  int points = 0;
};
/// Least squares straight line; throws std::invalid_argument naming `what` with fewer than 2 points.
LineFit fit_line(const std::vector<double>& x, const std::vector<double>& y, const char* what);

/// Minimum of a function of two variables by Nelder-Mead from `start` with an initial simplex of
/// edge `step`, at most `max_evaluations` calls; stops when the simplex's values agree to 1e-14
/// relative (the functions it is used on are smooth sums of squares).
Eigen::Vector2d nelder_mead_2d(const std::function<double(const Eigen::Vector2d&)>& f, Eigen::Vector2d start,
                               double step, int max_evaluations);

/// One measurement of the flow rule: unit plastic strain direction v = (e^p, gamma^p), unit
/// normal n of the iso-level and unit stress-path direction t in (p, tau), tau_p = dtau/dp.
struct FlowDirectionPoint {
  double tau_p = 0;
  std::array<double, 2> v{}, n{}, t{};
};
/// Signed angle [rad] from v to the model's flow direction m = (1 - omega) n + omega t with
/// omega = clamp(omega1 - omega2 tau_p, 0, 1), the material's Eq. (22).
double flow_direction_misfit(const FlowDirectionPoint& pt, double omega1, double omega2);
/// Eq. (22) fitted to the flow directions: omega1, omega2 (omega2 >= omega2_min) minimising the
/// sum of squared misfit angles, by Nelder-Mead from `start` and from three fixed starts. Unlike a
/// line through the measured omega of Eq. (21), it weighs each point by what omega changes
/// there: where n and t nearly coincide the direction hardly depends on omega, and a v outside
/// the cone between n and t costs its distance to the nearer edge instead of an omega far
/// outside [0, 1] (which dragged the line). Returns c0 = omega1, c1 = -omega2, rms = RMS angle
/// in degrees, points.
LineFit fit_omega_to_flow_directions(const std::vector<FlowDirectionPoint>& points, const LineFit& start,
                                     double omega2_min);

/// Weighted least squares line (weights w_i > 0); rms is the unweighted residual RMS.
LineFit fit_line_weighted(const std::vector<double>& x, const std::vector<double>& y, const std::vector<double>& w,
                          const char* what);

struct BulkLawFit {
  double k1_GPa = 0, k2_GPa = 0, k3 = 0, rms_GPa = 0;
  int points = 0;
};
/// Eq. (12) K = k1 rho + k2 rho exp(k3 rho) by least squares: (k1, k2) linear, k3 by a scan and a
/// golden-section refinement of the profile; k1, k2 >= 0 (the material requires it).
BulkLawFit fit_bulk_law(const std::vector<double>& rho, const std::vector<double>& K_GPa);

/// Golden-section search for a minimum of f on [a, b], `iterations` narrowings after the two
/// first evaluations: the better of the last two interior points and its value (the point fits of
/// reverse loading and shear hardening search ln of their parameter with it).
template <class F>
std::pair<double, double> golden_section_min(F&& f, double a, double b, int iterations) {
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  double x1 = b - g * (b - a), x2 = a + g * (b - a), f1 = f(x1), f2 = f(x2);
  for (int it = 0; it < iterations; ++it) {
    if (f1 < f2) b = x2, x2 = x1, f2 = f1, x1 = b - g * (b - a), f1 = f(x1);
    else a = x1, x1 = x2, f1 = f2, x2 = a + g * (b - a), f2 = f(x2);
  }
  return f1 < f2 ? std::pair{x1, f1} : std::pair{x2, f2};
}

/// Nelder-Mead simplex search for a minimum of f from x0, the first simplex x0 and x0 + steps_i e_i
/// (reflection 1, expansion 2, contraction 1/2, shrink 1/2; Lagarias et al. 1998). Stops after
/// `max_evaluations` evaluations of f, or when the simplex's values span less than `f_tolerance`
/// and its vertices lie within `x_tolerance` of the best in every coordinate. f may return +inf
/// for a point it refuses (a bound); such a point is never kept as best. Returns the best point and
/// its value; `evaluations` (if given) the number of evaluations used.
template <class F>
std::pair<std::vector<double>, double> nelder_mead_min(F&& f, const std::vector<double>& x0,
                                                       const std::vector<double>& steps, int max_evaluations,
                                                       double f_tolerance, double x_tolerance,
                                                       int* evaluations = nullptr) {
  const std::size_t n = x0.size();
  std::vector<std::vector<double>> x(n + 1, x0);
  std::vector<double> v(n + 1);
  int used = 0;
  // past the budget a point scores +inf uncalled, which ends the search within it
  auto eval = [&](const std::vector<double>& p) {
    if (used >= max_evaluations) return std::numeric_limits<double>::infinity();
    ++used;
    return double(f(p));
  };
  v[0] = eval(x[0]);
  for (std::size_t i = 0; i < n; ++i) {
    x[i + 1][i] += steps[i];
    v[i + 1] = eval(x[i + 1]);
  }
  std::vector<std::size_t> order(n + 1);
  auto combine = [&](const std::vector<double>& c, const std::vector<double>& w, double t) {
    std::vector<double> p(n);
    for (std::size_t j = 0; j < n; ++j) p[j] = c[j] + t * (w[j] - c[j]);
    return p;
  };
  while (used < max_evaluations) {
    for (std::size_t i = 0; i <= n; ++i) order[i] = i;
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return v[a] < v[b]; });
    const std::size_t best = order[0], worst = order[n], second = order[n - 1];
    double spread_x = 0;
    for (std::size_t i = 0; i <= n; ++i)
      for (std::size_t j = 0; j < n; ++j) spread_x = std::max(spread_x, std::fabs(x[i][j] - x[best][j]));
    if (v[worst] - v[best] <= f_tolerance && spread_x <= x_tolerance) break;
    std::vector<double> centroid(n, 0.0);
    for (std::size_t i = 0; i <= n; ++i)
      if (i != worst)
        for (std::size_t j = 0; j < n; ++j) centroid[j] += x[i][j] / double(n);
    const std::vector<double> xr = combine(centroid, x[worst], -1.0);
    const double vr = eval(xr);
    if (vr < v[best]) {
      const std::vector<double> xe = combine(centroid, x[worst], -2.0);
      const double ve = eval(xe);
      if (ve < vr) x[worst] = xe, v[worst] = ve;
      else x[worst] = xr, v[worst] = vr;
      continue;
    }
    if (vr < v[second]) {
      x[worst] = xr, v[worst] = vr;
      continue;
    }
    // contraction: outside if the reflection beat the worst, else inside
    const bool outside = vr < v[worst];
    const std::vector<double> xc = combine(centroid, outside ? xr : x[worst], 0.5);
    const double vc = eval(xc);
    if (vc < (outside ? vr : v[worst])) {
      x[worst] = xc, v[worst] = vc;
      continue;
    }
    for (std::size_t i = 0; i <= n && used < max_evaluations; ++i)
      if (i != best) x[i] = combine(x[best], x[i], 0.5), v[i] = eval(x[i]);
  }
  std::size_t best = 0;
  for (std::size_t i = 1; i <= n; ++i)
    if (v[i] < v[best]) best = i;
  if (evaluations) *evaluations = used;
  return {x[best], v[best]};
}

/// Pool-adjacent-violators: the non-decreasing sequence nearest to y in least squares.
std::vector<double> isotonic_increasing(const std::vector<double>& y);

}  // namespace nanopress::constitutive::calibration
