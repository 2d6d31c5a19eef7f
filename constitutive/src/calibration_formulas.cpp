#include "nanopress/constitutive/calibration_formulas.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "apex_shape.hpp"
#include "nanopress/constitutive/elasticity.hpp"

namespace nanopress::constitutive::calibration {

namespace {
const double nan_value = std::numeric_limits<double>::quiet_NaN();
}

double bulk_modulus_probe_GPa(const Vec3& dp, double deps_vol) {
  if (!(deps_vol != 0.0)) return nan_value;
  return (dp[0] + dp[1] + dp[2]) / 3.0 / deps_vol;
}

double poisson_from_ratio(double r, double kx, double ky, int component) {
  const double ki = component == 0 ? kx : ky;
  if (std::abs(ki - 1.0) < 1e-12) return nan_value;
  const double s = kx + ky + 1.0;
  const double den = s * (r - 1.0) + 3.0 * (ki - r);
  if (den == 0.0) return nan_value;
  const double a = s * (r - 1.0) / den;
  if (a == -2.0) return nan_value;
  return (1.0 - a) / (2.0 + a);
}

std::vector<double> elastic_density_increment(const std::vector<double>& rho, const std::vector<double>& p,
                                              const ElasticParameters& law) {
  std::vector<double> out(rho.size(), 0.0);
  if (rho.empty()) return out;
  auto g = [&](std::size_t i) { return rho[i] / bulk_modulus_GPa(law, rho[i]); };
  out[0] = g(0) * p[0];
  for (std::size_t i = 1; i < rho.size(); ++i) out[i] = out[i - 1] + 0.5 * (g(i) + g(i - 1)) * (p[i] - p[i - 1]);
  return out;
}

Vec3 plastic_strain_increment(const Vec3& deps, const Vec3& dp, double K) {
  Vec3 out;
  for (int i = 0; i < 3; ++i) out[i] = deps[i] + dp[i] / (3.0 * K);
  return out;
}

std::array<double, 2> plastic_invariants(const Vec3& d) {
  const double tr = d[0] + d[1] + d[2];
  double g2 = 0;
  for (int i = 0; i < 3; ++i) g2 += (d[i] - tr / 3.0) * (d[i] - tr / 3.0);
  return {-tr, std::sqrt(g2)};
}

double coaxial_p_y(const Vec3& d, double p_x, double p_z) {
  const double den = d[2] - d[0];
  if (den == 0.0) return nan_value;
  return (d[2] - d[1]) / den * p_x + (d[1] - d[0]) / den * p_z;
}

std::array<double, 2> yield_normal(double p, double tau, double p_a, double t1, double t2, double k) {
  const double x = p / p_a, g = t1 + t2 * x, q = tau / p_a;
  double dphi;
  const double phi = detail::apex_phi(x, k, dphi);
  const double gp = detail::yield_df_dx(g, t2, phi, dphi), gt = 2.0 * q;
  const double n = std::hypot(gp, gt);
  return {gp / n, gt / n};
}

double yield_shape_sqrt(double x, double k) {
  if (x >= 1.0) return 0.0;
  double dphi;
  return std::sqrt(detail::apex_phi(x, k, dphi));
}

double yield_tau_GPa(double p, double p_a, double t1, double t2, double k) {
  const double x = p / p_a;
  return p_a * (t1 + t2 * x) * yield_shape_sqrt(x, k);
}

double flow_direction_misfit(const FlowDirectionPoint& pt, double omega1, double omega2) {
  const double omega = std::clamp(omega1 - omega2 * pt.tau_p, 0.0, 1.0);
  const double m0 = (1.0 - omega) * pt.n[0] + omega * pt.t[0], m1 = (1.0 - omega) * pt.n[1] + omega * pt.t[1];
  return std::atan2(pt.v[0] * m1 - pt.v[1] * m0, pt.v[0] * m0 + pt.v[1] * m1);
}

LineFit fit_omega_to_flow_directions(const std::vector<FlowDirectionPoint>& points, const LineFit& start,
                                     double omega2_min) {
  if (points.size() < 2)
    throw std::invalid_argument("omega(tau_p), Eq. (22): the flow-direction fit needs at least 2 points, got " +
                                std::to_string(points.size()));
  auto cost = [&](const Eigen::Vector2d& w) {
    const double omega2 = std::max(w[1], omega2_min);
    double s = 0.0;
    for (const FlowDirectionPoint& pt : points) {
      const double a = flow_direction_misfit(pt, w[0], omega2);
      s += a * a;
    }
    return s;
  };
  std::vector<Eigen::Vector2d> starts{{0.9, 1.0}, {0.5, 0.5}, {0.6, 1.5}};
  if (std::isfinite(start.c0) && std::isfinite(start.c1)) starts.insert(starts.begin(), Eigen::Vector2d(start.c0, -start.c1));
  Eigen::Vector2d best = starts.front();
  double best_cost = cost(best);
  for (const Eigen::Vector2d& s0 : starts) {
    // two rounds: a restart from the first minimum leaves the flat regions the clamp makes
    Eigen::Vector2d w = nelder_mead_2d(cost, s0, 0.1, 600);
    w = nelder_mead_2d(cost, w, 0.02, 600);
    const double c = cost(w);
    if (c < best_cost) best = w, best_cost = c;
  }
  LineFit f;
  f.c0 = best[0];
  f.c1 = -std::max(best[1], omega2_min);
  f.points = int(points.size());
  f.rms = std::sqrt(best_cost / double(points.size())) * 180.0 / 3.14159265358979323846;
  return f;
}

Eigen::Vector2d nelder_mead_2d(const std::function<double(const Eigen::Vector2d&)>& f, Eigen::Vector2d start,
                               double step, int max_evaluations) {
  std::array<Eigen::Vector2d, 3> x{start, start + Eigen::Vector2d(step, 0), start + Eigen::Vector2d(0, step)};
  std::array<double, 3> v{f(x[0]), f(x[1]), f(x[2])};
  int evals = 3;
  while (evals < max_evaluations) {
    // order: x[0] best, x[2] worst
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 2 - i; ++j)
        if (v[std::size_t(j + 1)] < v[std::size_t(j)]) std::swap(v[std::size_t(j)], v[std::size_t(j + 1)]), std::swap(x[std::size_t(j)], x[std::size_t(j + 1)]);
    if (std::fabs(v[2] - v[0]) <= 1e-14 * (std::fabs(v[0]) + 1e-300) && (x[2] - x[0]).norm() < 1e-9) break;
    const Eigen::Vector2d c = 0.5 * (x[0] + x[1]);
    const Eigen::Vector2d xr = c + (c - x[2]);
    const double vr = f(xr);
    ++evals;
    if (vr < v[0]) {
      const Eigen::Vector2d xe = c + 2.0 * (c - x[2]);
      const double ve = f(xe);
      ++evals;
      if (ve < vr) x[2] = xe, v[2] = ve;
      else x[2] = xr, v[2] = vr;
      continue;
    }
    if (vr < v[1]) {
      x[2] = xr, v[2] = vr;
      continue;
    }
    const bool outside = vr < v[2];
    const Eigen::Vector2d xc = outside ? Eigen::Vector2d(c + 0.5 * (xr - c)) : Eigen::Vector2d(c + 0.5 * (x[2] - c));
    const double vc = f(xc);
    ++evals;
    if (vc < (outside ? vr : v[2])) {
      x[2] = xc, v[2] = vc;
      continue;
    }
    for (std::size_t i = 1; i < 3; ++i) x[i] = x[0] + 0.5 * (x[i] - x[0]), v[i] = f(x[i]);
    evals += 2;
  }
  return v[0] <= v[1] && v[0] <= v[2] ? x[0] : (v[1] <= v[2] ? x[1] : x[2]);
}

double omega_eq21(const std::array<double, 2>& v, const std::array<double, 2>& n, const std::array<double, 2>& t) {
  const double den = v[0] * (n[1] - t[1]) - v[1] * (n[0] - t[0]);
  if (std::abs(den) < 1e-14) return nan_value;
  return (v[0] * n[1] - v[1] * n[0]) / den;
}

LineFit fit_line(const std::vector<double>& x, const std::vector<double>& y, const char* what) {
  if (x.size() != y.size() || x.size() < 2)
    throw std::invalid_argument(std::string(what) + ": a straight-line fit needs at least 2 points, got " +
                                std::to_string(x.size()));
  const double n = double(x.size());
  double sx = 0, sy = 0;
  for (std::size_t i = 0; i < x.size(); ++i) sx += x[i], sy += y[i];
  const double mx = sx / n, my = sy / n;
  double sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < x.size(); ++i) sxx += (x[i] - mx) * (x[i] - mx), sxy += (x[i] - mx) * (y[i] - my);
  if (!(sxx > 0)) throw std::invalid_argument(std::string(what) + ": all points share one abscissa");
  LineFit f;
  f.c1 = sxy / sxx;
  f.c0 = my - f.c1 * mx;
  double ss = 0;
  for (std::size_t i = 0; i < x.size(); ++i) ss += std::pow(y[i] - f.c0 - f.c1 * x[i], 2);
  f.rms = std::sqrt(ss / n);
  f.points = int(x.size());
  return f;
}

LineFit fit_line_weighted(const std::vector<double>& x, const std::vector<double>& y, const std::vector<double>& w,
                          const char* what) {
  if (x.size() != y.size() || x.size() != w.size() || x.size() < 2)
    throw std::invalid_argument(std::string(what) + ": a straight-line fit needs at least 2 points, got " +
                                std::to_string(x.size()));
  double sw = 0, sx = 0, sy = 0;
  for (std::size_t i = 0; i < x.size(); ++i) sw += w[i], sx += w[i] * x[i], sy += w[i] * y[i];
  const double mx = sx / sw, my = sy / sw;
  double sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < x.size(); ++i) sxx += w[i] * (x[i] - mx) * (x[i] - mx), sxy += w[i] * (x[i] - mx) * (y[i] - my);
  if (!(sxx > 0)) throw std::invalid_argument(std::string(what) + ": all points share one abscissa");
  LineFit f;
  f.c1 = sxy / sxx;
  f.c0 = my - f.c1 * mx;
  double ss = 0;
  for (std::size_t i = 0; i < x.size(); ++i) ss += std::pow(y[i] - f.c0 - f.c1 * x[i], 2);
  f.rms = std::sqrt(ss / double(x.size()));
  f.points = int(x.size());
  return f;
}

namespace {

/// (k1, k2) and the sum of squares at fixed k3, with k1, k2 >= 0.
double profile(const std::vector<double>& rho, const std::vector<double>& K, double k3, double& k1, double& k2) {
  const std::size_t n = rho.size();
  Eigen::MatrixXd A(n, 2);
  Eigen::VectorXd b(n);
  for (std::size_t i = 0; i < n; ++i) {
    A(i, 0) = rho[i];
    A(i, 1) = rho[i] * std::exp(k3 * rho[i]);
    b(i) = K[i];
  }
  Eigen::Vector2d c = A.colPivHouseholderQr().solve(b);
  if (c(0) < 0 || c(1) < 0) {
    // best single-term fits; the better admissible one wins
    const double a0 = std::max(0.0, A.col(0).dot(b) / A.col(0).squaredNorm());
    const double a1 = std::max(0.0, A.col(1).dot(b) / A.col(1).squaredNorm());
    const double s0 = (b - a0 * A.col(0)).squaredNorm(), s1 = (b - a1 * A.col(1)).squaredNorm();
    c = s0 <= s1 ? Eigen::Vector2d(a0, 0) : Eigen::Vector2d(0, a1);
  }
  k1 = c(0);
  k2 = c(1);
  return (b - A * c).squaredNorm();
}

}  // namespace

BulkLawFit fit_bulk_law(const std::vector<double>& rho, const std::vector<double>& K) {
  if (rho.size() < 3) throw std::invalid_argument("K(rho) fit (Eq. 12): needs at least 3 probe points");
  double best = 1e300, best_k3 = 0, k1, k2;
  for (double k3 = -5.0; k3 <= 25.0; k3 += 0.1) {
    const double s = profile(rho, K, k3, k1, k2);
    if (s < best) best = s, best_k3 = k3;
  }
  double a = best_k3 - 0.1, b = best_k3 + 0.1;
  const double gr = 0.5 * (std::sqrt(5.0) - 1.0);
  double c = b - gr * (b - a), d = a + gr * (b - a);
  double fc = profile(rho, K, c, k1, k2), fd = profile(rho, K, d, k1, k2);
  for (int it = 0; it < 80; ++it) {
    if (fc < fd) b = d, d = c, fd = fc, c = b - gr * (b - a), fc = profile(rho, K, c, k1, k2);
    else a = c, c = d, fc = fd, d = a + gr * (b - a), fd = profile(rho, K, d, k1, k2);
  }
  BulkLawFit f;
  f.k3 = 0.5 * (a + b);
  const double ss = profile(rho, K, f.k3, f.k1_GPa, f.k2_GPa);
  f.points = int(rho.size());
  f.rms_GPa = std::sqrt(ss / double(rho.size()));
  return f;
}

std::vector<double> isotonic_increasing(const std::vector<double>& y) {
  std::vector<double> val, wt;
  std::vector<std::size_t> len;
  for (double v : y) {
    val.push_back(v), wt.push_back(1.0), len.push_back(1);
    while (val.size() > 1 && val[val.size() - 2] > val.back()) {
      const std::size_t k = val.size() - 1;
      const double w = wt[k - 1] + wt[k];
      val[k - 1] = (val[k - 1] * wt[k - 1] + val[k] * wt[k]) / w;
      wt[k - 1] = w;
      len[k - 1] += len[k];
      val.pop_back(), wt.pop_back(), len.pop_back();
    }
  }
  std::vector<double> out;
  for (std::size_t k = 0; k < val.size(); ++k) out.insert(out.end(), len[k], val[k]);
  return out;
}

}  // namespace nanopress::constitutive::calibration
