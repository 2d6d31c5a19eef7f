#pragma once
// The return's residual, Jacobian and input derivatives where the reverse-loading scale h follows
// the return's own pressure (Context::h_of_p, `yield.reverse.reference = loading`), by hand.
//
// There the residual is the plain one (local_jacobian.hpp) in the scaled inputs
//     T = tau_tr / h,  G = 2G / h^2,  N = tau_n / h,   R1 multiplied by h,
// with h = H(p, rho_plast; c) (local_problem.hpp, the h_of_p block): the ratio
// limit / sqrt(p_a^2 g^2 phi + limit^2) depends on p and rho_plast only, c = n . m is an input of
// the increment. So the derivatives compose: the plain evaluation with inputs gives dR/dx at
// fixed (T, G, N) and dR/d(T, G, N); h's own partials carry p, rho_plast and c into T, G, N.
// Before this the Newton evaluated the template on Dual<3> and the tangent on Dual<9>: 7.2e5
// plastic updates/s without and 5.3e5 with the tangent on a `loading` model (secant rule).
// tests/constitutive/test_local_jacobian.cpp compares it with the Dual<9> template.
#include <cmath>

#include "local_jacobian.hpp"

namespace nanopress::constitutive::detail {

/// The evaluation of residual_jacobian_reverse(): LocalEval with B in the inputs
/// y = (p_tr, tau_tr, K, 2G, rho_new, c) (c replaces tau_n, which is fixed by the old state),
/// and the gradient of h itself, which the tangent needs for tau = h x_1.
struct ReverseEval {
  LocalEval e;
  double h_p = 0;         ///< dh/dp along the return (through rho_plast(p) too)
  double h_t = 0;         ///< dh/dtau (scaled tau): with shear hardening, through rho_plast (material.cpp)
  double h_y[6] = {0, 0, 0, 0, 0, 0};  ///< dh/dy
};

/// h of local_problem.hpp at (p, rho_plast) with its partials: h_p at fixed rho_plast, h_r at
/// fixed p, h_c in the input c. `cache` receives the transcendental values (rho_key, x_key, ...)
/// so that the plain evaluation at the same point reuses them.
struct ReverseH {
  double h = 1, h_p = 0, h_r = 0, h_c = 0;
};

inline ReverseH reverse_h(const Context& c, double p, double rho, double rev_c, LocalEval& cache) {
  // the surface exactly as residual_jacobian() forms it (one stage), so that its keys match
  const SurfaceStage ss = surface_stage(c, rho, p, &cache, cache);
  const double pa = ss.pa, pa_r = ss.pa_r, inv_pa = ss.inv_pa, x = ss.x;
  const double t2 = ss.t2, k_r = ss.k_r;
  const double x_p = inv_pa, x_r = -x * pa_r * inv_pa;
  const double g = ss.t1 + t2 * x, g_p = t2 * x_p, g_r = ss.t1_r + ss.t2_r * x + t2 * x_r;
  const double phi = ss.phi, phi_x = ss.phi_x, phi_k = ss.phi_k;
  ReverseH out;
  double ratio = 1.0, ratio_p = 0.0, ratio_r = 0.0;
  if (phi > 0 && g > 0) {
    const double L = c.rev_limit, S = pa * pa * g * g * phi + L * L;
    ratio = L / std::sqrt(S);
    if (ratio < 0.02) {
      ratio = 0.02;
    } else {
      const double dr_dS = -0.5 * ratio / S;
      const double phi_p = phi_x * x_p, phi_r = phi_x * x_r + phi_k * k_r;
      ratio_p = dr_dS * pa * pa * (2.0 * g * g_p * phi + g * g * phi_p);
      ratio_r = dr_dS * (2.0 * pa * pa_r * g * g * phi + pa * pa * (2.0 * g * g_r * phi + g * g * phi_r));
    }
  }
  const double sm = std::sqrt(c.rev_m2);
  const double a = 0.5 * (1.0 - ratio), b = 1.0 - a * sm, gap = c.rev_m2 - rev_c * rev_c;
  const double inner = b * b - a * a * gap;
  // d/d ratio of a, b, inner
  const double a_q = -0.5, b_q = -sm * a_q, inner_q = 2.0 * b * b_q - 2.0 * a * a_q * gap;
  const double root = inner > 0 ? std::sqrt(inner) : 0.0;
  const double root_q = inner > 0 ? inner_q / (2.0 * root) : 0.0;
  out.h = a * rev_c + root;
  const double h_q = a_q * rev_c + root_q;
  out.h_p = h_q * ratio_p;
  out.h_r = h_q * ratio_r;
  out.h_c = a + (inner > 0 ? a * a * rev_c / root : 0.0);
  return out;
}

/// h = H(p, rho_plast(p, tau; tau_tr / h, 2G / h^2)) with shear hardening (local_problem.hpp's
/// solve_reverse_h, by Newton with the hand-derived slope 1 - H_r d rho / dh here;
/// newton_reverse_h, local_problem.hpp). tau_tr and 2G unscaled. The start is the linear
/// prediction from the last solve of this return (History::h_start and its gradient): the outer
/// Newton's iterates are close, and its own step is the linearisation that predicts h. Where the
/// root is the Newton's last evaluation, `H` and `cache` hold that evaluation (`at_root` true):
/// its rho_plast is formed as residual_jacobian() forms it from T = tau_tr / h and G = 2G / h^2, so
/// that the caller's plain evaluation at the root reuses the surface's transcendental values.
/// Condensed (Context::h_condense_below > 0, the first Newton step from the prediction below it
/// relative): the prediction itself is returned, evaluated (`at_root` true), with that step in
/// `h_step` and the residual h - H(h) there in `h_residual`; both 0 where h is solved.
inline double solve_reverse_h_newton(const Context& c, const History& hist, double p, double tau, double rho_c,
                                     double tau_tr, double G2, double rev_c, ReverseH& H, LocalEval& cache,
                                     bool& at_root, double& h_step, double& h_residual) {
  auto F = [&](double hh, double* slope) {
    const double inv_h = 1.0 / hh, T = tau_tr * inv_h, G = G2 * inv_h * inv_h;
    const double gamma = (T - tau) / G;
    const ShearOffset so = shear_offset(c.shear, hist, rho_c, gamma > 0 ? gamma : 0.0, c.shear_rates);
    H = reverse_h(c, p, so.rho, rev_c, cache);
    // for the plain evaluation at the root (residual_jacobian), which forms the same rho_c and gamma
    cache.so = so;
    cache.so_rho_c = rho_c;
    cache.so_gamma = gamma > 0 ? gamma : 0.0;
    // d gamma / dh of gamma = h (tau_tr - h tau) / 2G
    if (slope) *slope = 1.0 - H.h_r * (gamma > 0 ? so.d_gamma : 0.0) * (tau_tr - 2.0 * hh * tau) / G2;
    return hh - H.h;
  };
  double h0;
  if (hist.h_start > 0.0) {
    h0 = hist.h_start + hist.h_grad_p * (p - hist.h_at_p) + hist.h_grad_tau * (tau - hist.h_at_tau);
    if (!(h0 > 0.0 && h0 <= 1.0)) h0 = hist.h_start;
  } else {
    h0 = reverse_h(c, p, rho_c, rev_c, cache).h;
  }
  h_step = h_residual = 0.0;
  if (c.h_condense_below > 0.0) {
    // condensed (Context::h_condense_below): one evaluation where the prediction is that close
    double slope;
    const double f = F(h0, &slope), step = f / slope, next = h0 - step;
    const bool exact = std::fabs(f) <= 4.5e-16;
    if (exact || (std::fabs(step) <= c.h_condense_below * h0 && next > 0.0 && next <= 1.0)) {
      at_root = true;
      h_step = exact ? 0.0 : step;
      h_residual = exact ? 0.0 : f;
      hist.h_start = h0 - h_step;
      hist.h_at_p = p;
      hist.h_at_tau = tau;
      return h0;
    }
    if (next > 0.0) h0 = std::min(next, 1.0);  // the Newton goes on from its first step
  }
  const double h = newton_reverse_h(F, h0, &at_root);
  hist.h_start = h;
  hist.h_at_p = p;
  hist.h_at_tau = tau;
  return h;
}

/// R, dR/dx and dR/dy of local_problem.hpp's residual with Context::h_of_p, at x = (p, tau, lam),
/// tau the scaled tau (the actual deviator norm is h tau); tau_tr, G2 and tau_n unscaled.
/// `with_inputs = false`: R and dR/dx only (the Newton's iterations; B then holds the plain
/// evaluation's columns, not composed with h, and h_p, h_t, h_y are left as they were), a third
/// less work: the plain evaluation skips its inputs' rho_plast paths.
/// `s` receives the evaluation (ReverseEval::e) and `out` h's gradient; with_inputs = false
/// needs no `out` (nullptr): the return's Newton evaluates straight into its own LocalEval, one
/// copy of it fewer per evaluation.
template <bool with_inputs = true>
inline void residual_jacobian_reverse(const Context& c, const History& hist, double p, double tau, double lam,
                                      double p_tr, double tau_tr, double K, double G2, double rho_new, double tau_n,
                                      double rev_c, LocalEval& s, ReverseEval* out) {
  const double ep = (p_tr - p) / K;
  const bool hardens = ep > 0;
  const double rho_c = hardens ? hist.rho_c_n() + rho_new * ep : hist.rho_c_n();
  // Without shear hardening rho_plast = rho_c(p) and h = H(p, rho_c) directly. With it the offset
  // follows the scaled tau, so h = H(p, rho_plast(p, tau, T(h), G(h))): h is solved first
  // (solve_reverse_h_newton) and its gradient below is the implicit one.
  const bool sheared = shear_hardening_on(c, hist);
  // h's surface evaluations leave their transcendental values in `s` itself, where the plain
  // evaluation below reuses them (surface_stage reads each before it overwrites it). Those of
  // an earlier evaluation of this return are as good: pure functions of their keys, the shear
  // offset's of the return's fixed History as well.
  LocalEval& cache = s;
  ReverseH H;
  double h;
  bool at_root = false;
  double h_step = 0.0, h_residual = 0.0;
  if (!sheared) {
    H = reverse_h(c, p, rho_c, rev_c, cache);
    h = H.h;
  } else {
    h = solve_reverse_h_newton(c, hist, p, tau, rho_c, tau_tr, G2, rev_c, H, cache, at_root, h_step, h_residual);
  }
  const double inv_h = 1.0 / h;
  const double T = tau_tr * inv_h, G = G2 * inv_h * inv_h, N = tau_n * inv_h;
  if (sheared && !at_root) {
    // H's partials at the final rho_plast (the bisection's root), formed as residual_jacobian()
    // forms it, so that the plain evaluation reuses the surface's transcendental values
    const double gamma = (T - tau) / G;
    H = reverse_h(c, p, shear_offset(c.shear, hist, rho_c, gamma > 0 ? gamma : 0.0, c.shear_rates).rho, rev_c, cache);
  }
  residual_jacobian<true, with_inputs>(c, hist, p, tau, lam, p_tr, T, K, G, rho_new, N, s, &cache);
  // h = H(p, rho), rho = rho(p, tau, T, G; y), T = tau_tr / h, G = 2G / h^2: dh (1 - H_r rho_h) =
  // (H_p + H_r rho_p) dp + H_r rho_tau dtau + ..., rho_h = d rho / dh through T and G (0 without
  // shear hardening)
  const double rho_h = s.rho_y[1] * (-T * inv_h) + s.rho_y[3] * (-2.0 * G * inv_h);
  const double inv_D = 1.0 / (1.0 - H.h_r * rho_h);
  const double H_p = (H.h_p + H.h_r * s.rho_x[0]) * inv_D, H_t = H.h_r * s.rho_x[1] * inv_D;
  if (sheared) {  // the next solve's prediction (solve_reverse_h_newton)
    hist.h_grad_p = H_p;
    hist.h_grad_tau = H_t;
  }
  // d(T, G, N) along p and tau
  const double T_p = -T * H_p * inv_h, G_p = -2.0 * G * H_p * inv_h, N_p = -N * H_p * inv_h;
  const double T_t = -T * H_t * inv_h, G_t = -2.0 * G * H_t * inv_h, N_t = -N * H_t * inv_h;
  const double R1s = s.R[1];
  // a condensed evaluation (h_step != 0): R at h - h_step to first order, dR/dh = dR/d(T, G, N)
  // d(T, G, N)/dh with R1 = h R1s (its error is h_step^2: below rounding where it is used)
  double dR_dh[3] = {0.0, 0.0, 0.0};
  if (h_step != 0.0) {
    for (int i = 0; i < 3; ++i) dR_dh[i] = -(s.B[i][1] * T + 2.0 * s.B[i][3] * G + s.B[i][5] * N) * inv_h;
    dR_dh[1] = h * dR_dh[1] + R1s;
  }
  double B[3][6];
  if constexpr (with_inputs) {
    // ... and along each input (from s.B before the rows are rescaled below)
    const double r_y[6] = {s.rho_y[0], s.rho_y[1] * inv_h, s.rho_y[2], s.rho_y[3] * inv_h * inv_h, s.rho_y[4], 0.0};
    for (int j = 0; j < 6; ++j) out->h_y[j] = H.h_r * r_y[j] * inv_D;
    out->h_y[5] = H.h_c * inv_D;
    out->h_p = H_p;
    out->h_t = H_t;
    double T_y[6], G_y[6], N_y[6];
    for (int j = 0; j < 6; ++j) {
      T_y[j] = -T * out->h_y[j] * inv_h;
      G_y[j] = -2.0 * G * out->h_y[j] * inv_h;
      N_y[j] = -N * out->h_y[j] * inv_h;
    }
    T_y[1] += inv_h;
    G_y[3] += inv_h * inv_h;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 6; ++j) {
        const double direct = (j == 0 || j == 2 || j == 4) ? s.B[i][j] : 0.0;
        B[i][j] = direct + s.B[i][1] * T_y[j] + s.B[i][3] * G_y[j] + s.B[i][5] * N_y[j];
      }
  }
  for (int i = 0; i < 3; ++i) {
    s.J[i][0] += s.B[i][1] * T_p + s.B[i][3] * G_p + s.B[i][5] * N_p;
    s.J[i][1] += s.B[i][1] * T_t + s.B[i][3] * G_t + s.B[i][5] * N_t;
  }
  // R1 = h R1s: in the units of R0
  s.R[1] = h * R1s;
  for (int j = 0; j < 3; ++j) s.J[1][j] *= h;
  s.J[1][0] += R1s * H_p;
  s.J[1][1] += R1s * H_t;
  if constexpr (with_inputs) {
    for (int j = 0; j < 6; ++j) B[1][j] = h * B[1][j] + R1s * out->h_y[j];
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 6; ++j) s.B[i][j] = B[i][j];
  }
  s.h = h;
  s.h_step = h_step;
  s.h_residual = h_residual;
  if (h_step != 0.0) {
    for (int i = 0; i < 3; ++i) s.R[i] -= dR_dh[i] * h_step;
    s.h = h - h_step;
  }
}

/// The same into a ReverseEval (with_inputs = false leaves its gradient as it was).
template <bool with_inputs = true>
inline void residual_jacobian_reverse(const Context& c, const History& hist, double p, double tau, double lam,
                                      double p_tr, double tau_tr, double K, double G2, double rho_new, double tau_n,
                                      double rev_c, ReverseEval& out) {
  residual_jacobian_reverse<with_inputs>(c, hist, p, tau, lam, p_tr, tau_tr, K, G2, rho_new, tau_n, rev_c, out.e,
                                         with_inputs ? &out : nullptr);
}

}  // namespace nanopress::constitutive::detail
