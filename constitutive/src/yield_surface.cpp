#include "nanopress/constitutive/yield_surface.hpp"

#include <algorithm>
#include <cmath>

#include "apex_shape.hpp"

namespace nanopress::constitutive {

ApexTable::ApexTable(const YieldParameters& y) : x_(y.rho_plast) {
  const std::size_t n = x_.size();
  y_.resize(n);
  for (std::size_t k = 0; k < n; ++k) y_[k] = std::log(y.p_a_GPa[k]);
  d_.assign(n, 0.0);
  std::vector<double> h(n - 1), s(n - 1);
  for (std::size_t k = 0; k + 1 < n; ++k) {
    h[k] = x_[k + 1] - x_[k];
    s[k] = (y_[k + 1] - y_[k]) / h[k];
  }
  const std::size_t buckets = 4 * n;
  bucket_origin_ = x_[0];
  bucket_scale_ = double(buckets) / (x_[n - 1] - x_[0]);
  bucket_first_.resize(buckets + 1);
  for (std::size_t b = 0, k = 0; b <= buckets; ++b) {
    const double left = x_[0] + double(b) / bucket_scale_;
    while (k + 2 < n && x_[k + 1] <= left) ++k;
    bucket_first_[b] = std::uint32_t(k);
  }
  if (n == 2) {
    d_[0] = d_[1] = s[0];
    derive_tables();
    return;
  }
  // Fritsch-Carlson: weighted harmonic mean inside, shape-preserving three-point ends
  for (std::size_t k = 1; k + 1 < n; ++k) {
    if (s[k - 1] * s[k] <= 0) continue;
    const double w1 = 2 * h[k] + h[k - 1], w2 = h[k] + 2 * h[k - 1];
    d_[k] = (w1 + w2) / (w1 / s[k - 1] + w2 / s[k]);
  }
  auto end = [](double h0, double h1, double s0, double s1) {
    double d = ((2 * h0 + h1) * s0 - h0 * s1) / (h0 + h1);
    if (d * s0 <= 0) d = 0;
    else if (s0 * s1 <= 0 && std::fabs(d) > std::fabs(3 * s0)) d = 3 * s0;
    return d;
  };
  d_[0] = end(h[0], h[1], s[0], s[1]);
  d_[n - 1] = end(h[n - 2], h[n - 3], s[n - 2], s[n - 3]);
  // a zero end slope would make the extrapolated p_a flat (no hardening): use the secant
  if (d_[0] <= 0) d_[0] = s[0];
  if (d_[n - 1] <= 0) d_[n - 1] = s[n - 2];
  derive_tables();
}

// The intervals' cubics and the floored extrapolation below the table, once the slopes are final
void ApexTable::derive_tables() {
  const std::size_t n = x_.size();
  cells_.resize(n - 1);
  for (std::size_t k = 0; k + 1 < n; ++k) {
    const double h = x_[k + 1] - x_[k], dy = y_[k + 1] - y_[k], m0 = h * d_[k], m1 = h * d_[k + 1];
    cells_[k] = Cell{x_[k], x_[k + 1], 1.0 / h, y_[k], m0, 3.0 * dy - 2.0 * m0 - m1, m0 + m1 - 2.0 * dy};
  }
  x_front_ = x_[0];
  x_back_ = x_[n - 1];
  p_a_first_ = std::exp(y_[0]);
  p_a_floor_ = kBelowTableFloor * p_a_first_;
  d0_below_ = d_[0] * p_a_first_ / (p_a_first_ - p_a_floor_);
}

void ApexTable::evaluate_outside(double r, double& ln_p_a, double& dln_p_a) const {
  const std::size_t n = x_.size();
  if (std::isnan(r)) {  // no interval holds NaN (the search would run off the table)
    ln_p_a = dln_p_a = r;
    return;
  }
  if (r <= x_[0]) {
    const double above_floor = (p_a_first_ - p_a_floor_) * std::exp(d0_below_ * (r - x_[0]));
    const double p = p_a_floor_ + above_floor;
    ln_p_a = std::log(p);
    dln_p_a = d0_below_ * above_floor / p;
    return;
  }
  ln_p_a = y_[n - 1] + d_[n - 1] * (r - x_[n - 1]);
  dln_p_a = d_[n - 1];
}

double ApexTable::p_a_GPa(double r) const {
  double y, d;
  evaluate(r, y, d);
  return std::exp(y);
}

double ApexTable::rho_plast_at(double p) const {
  const double target = std::log(p);
  double lo = x_.front() - 1.0, hi = x_.back() + 1.0;
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (lo + hi);
    double y, d;
    evaluate(mid, y, d);
    (y < target ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

namespace {
double apex_phi_at(double x, const YieldPoint& y, double& dphi) {
  if (y.em_k_of == y.k) return detail::apex_phi(x, y.k, y.em_k, dphi);
  return detail::apex_phi(x, y.k, dphi);
}

/// Where Eq. (14) closes on the tension side: tau1 + tau2 p / p_a = 0.
double tip_pressure(double tau1, double tau2, double p_a) { return -tau1 * p_a / tau2; }
}  // namespace

YieldSurface::YieldSurface(const ModelParameters& m)
    : apex_(m.yield),
      tau1_(m.yield.tau1),
      tau2_(m.yield.tau2),
      rho_min_(m.yield.rho_plast_min),
      rho_max_(m.yield.rho_plast_max),
      cutoff_(m.tension.cutoff_fraction_of_tip),
      has_k_(m.yield.has_apex_steepness),
      ln_k_(m.yield.ln_apex_steepness) {}

double YieldSurface::clamp_rho(double r) const { return std::clamp(r, rho_min_, rho_max_); }

YieldPoint YieldSurface::at(double r) const {
  YieldPoint y;
  y.p_a = apex_.p_a_GPa(r);
  y.tau1 = tau1_.at(clamp_rho(r));
  y.tau2 = tau2_.at(clamp_rho(r));
  y.k = has_k_ ? std::exp(ln_k_.at(clamp_rho(r))) : 0.0;
  if (y.k != 0.0) {
    y.em_k = std::expm1(-y.k);
    y.em_k_of = y.k;
  }
  y.p_tip = tip_pressure(y.tau1, y.tau2, y.p_a);
  y.p_cut = cutoff_ * y.p_tip;
  return y;
}

double YieldSurface::p_cut(double rho_plast, double p_a) const {
  const double r = clamp_rho(rho_plast);
  return cutoff_ * tip_pressure(tau1_.at(r), tau2_.at(r), p_a);
}

double YieldSurface::f(double p, double tau, const YieldPoint& y) {
  const double x = p / y.p_a, g = y.tau1 + y.tau2 * x, q = tau / y.p_a;
  double dphi;
  return q * q - g * g * apex_phi_at(x, y, dphi);
}

YieldSurface::ShapeLinearisation YieldSurface::linearise_shape(double x, double q, double rho_plast,
                                                               const YieldPoint& y) const {
  const bool in_range = in_valid_range(rho_plast);
  const double t1_r = in_range ? tau1_.c1 : 0.0, t2_r = in_range ? tau2_.c1 : 0.0;
  const double k = y.k, k_r = in_range && k > 0.0 ? k * ln_k_.c1 : 0.0;
  double phi, phi_x, phi_k = 0.0;
  if (k == 0.0) {
    phi = 1.0 - x;
    phi_x = -1.0;
  } else {
    // apex_shape.hpp's phi = expm1(k u) / expm1(-k), u = x - 1, continued by its tangent beyond
    // the apex, and its k-derivative
    const double em_k = y.em_k_of == k ? y.em_k : std::expm1(-k), inv_em = 1.0 / em_k;
    const double inv_em_k = inv_em * inv_em * (em_k + 1.0), u = x - 1.0;
    if (u > 0.0) {
      phi_x = k * inv_em;
      phi = u * phi_x;
      phi_k = u * (inv_em + k * inv_em_k);
    } else {
      const double em = std::expm1(k * u), e = em + 1.0;
      phi = em * inv_em;
      phi_x = k * e * inv_em;
      phi_k = u * e * inv_em + em * inv_em_k;
    }
  }
  const double g = y.tau1 + y.tau2 * x;
  ShapeLinearisation l;
  l.f = q * q - g * g * phi;
  l.f_x = detail::yield_df_dx(g, y.tau2, phi, phi_x);
  l.f_q = 2.0 * q;
  l.f_rho = -(2.0 * g * (t1_r + t2_r * x) * phi + g * g * phi_k * k_r);
  return l;
}

double YieldSurface::tau_on_surface(double p, const YieldPoint& y) {
  if (p <= y.p_tip || p >= y.p_a) return 0.0;
  double dphi;
  return (y.tau1 * y.p_a + y.tau2 * p) * std::sqrt(apex_phi_at(p / y.p_a, y, dphi));
}

double YieldSurface::level_ratio(double p, double tau, const YieldPoint& y) {
  const double t1 = y.tau1, t2 = y.tau2;
  tau = std::fabs(tau);
  if (p == 0.0) return std::min(1.0, tau / (t1 * y.p_a));  // the limit from either side
  if (tau == 0.0) return std::min(1.0, p > 0.0 ? p / y.p_a : -p * t2 / (t1 * y.p_a));  // apex or tip
  // On the level of apex P = p / u (u = p / P): tau u = p (tau1 + tau2 u) sqrt(phi(u)). With
  // w = sqrt(1 - u) and phi = w^2 psi (psi smooth and > 0, apex_shape.hpp) this is
  // G(w) = tau (1 - w^2) - p (t1 + t2 (1 - w^2)) w sqrt(psi) = 0, smooth where the form in u has
  // an infinite slope (u -> 1); for k = 0 a cubic. Compression (p > 0): G(0) = tau > 0 >
  // G(1) = -p t1, root in (0, 1). Tension (p < 0, between the tips of the family): G(1) = -p t1 >
  // 0 > G(w_tip) = -tau t1 / t2 with w_tip^2 = 1 + t1 / t2, root in (1, w_tip). One root in each
  // bracket (tau u / p is monotone along the level); Newton, kept inside the shrinking bracket.
  double lo = p > 0.0 ? 0.0 : 1.0, hi = p > 0.0 ? 1.0 : std::sqrt(1.0 + t1 / t2);
  const double k = y.k, inv_e_k = k == 0.0 ? 1.0 : 1.0 / detail::expm1_ratio(-k);
  auto G = [&](double w, double& d) {
    const Dual<1> W = Dual<1>::variable(w, 0), u = 1.0 - W * W;
    const Dual<1> g = tau * u - p * (t1 + t2 * u) * W * sqrt(detail::apex_psi_of_w(W, k, inv_e_k));
    d = g.d[0];
    return g.v;
  };
  double w = 0.5 * (lo + hi);
  for (int it = 0; it < 100; ++it) {
    double d;
    const double v = G(w, d);
    if (v == 0.0) break;
    if (v > 0.0) lo = w;
    else hi = w;
    const double step = d != 0.0 ? -v / d : 0.0;
    double next = w + step;
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    const bool done = std::fabs(next - w) <= 1e-15 * std::max(w, 1e-300) || hi - lo <= 1e-15 * hi;
    w = next;
    if (done) break;
  }
  const double u = (1.0 - w) * (1.0 + w);
  return std::min(1.0, p / (u * y.p_a));
}

}  // namespace nanopress::constitutive
