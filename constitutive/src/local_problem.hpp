#pragma once
// The local (return-mapping) residual, written once for double and dual numbers.
//
// Unknowns x = (p, tau, lambda); inputs y = (p_tr, tau_tr, K, 2G, rho_new); history
// (p_n, tau_n, rho_plast_n and the shear offset). With the deviator direction fixed to the trial one,
//   R0 = (p_tr - p - K lambda m_p) / s           (volumetric elastic relation)
//   R1 = (tau_tr - tau - 2G lambda m_tau) / s     (deviatoric elastic relation)
//   R2 = f(p, tau; rho_plast)                     (consistency, squared form of Eq. 14, yield_surface.hpp)
// m = (1 - omega) n + omega t: n the unit normal of the iso-level in (p, tau) at the end of
// the step, t and omega from the stress-path direction (p - p_n, tau - tau_n) of this very
// step (implicit, as Eq. 21 measures it; material.cpp finds that fixed point by Newton on
// (p, tau, lambda) and, where the Newton stalls, by a root search on the path angle), or, as
// the fallback where it has no root (the path turns within the step), from the direction of
// the previous plastic step kept as history (docs/material.md, "The tau_p hazard").
// rho_plast = rho_c + the shear offset (ShearHardening; 0 without it), rho_c = rho_c_n + rho_new
// e^p, e^p = max(p_tr - p, 0)/K: Eq. (13)'s split, the one the p_a table was derived with; the
// offset follows the return's tau as well (shear_offset below).
#include <algorithm>
#include <cmath>

#include "apex_shape.hpp"
#include "dual.hpp"
#include "nanopress/constitutive/model_parameters.hpp"
#include "nanopress/constitutive/yield_surface.hpp"

namespace nanopress::constitutive::detail {

inline double lift(double x, double fx, double) {
  (void)x;
  return fx;
}
template <int N>
Dual<N> lift(const Dual<N>& x, double fx, double dfx) {
  return chain(x, fx, dfx);
}

inline double lift2(double, double, double fx, double, double) { return fx; }
template <int N>
Dual<N> lift2(const Dual<N>& a, const Dual<N>& b, double fx, double dfa, double dfb) {
  Dual<N> r(fx);
  for (int k = 0; k < N; ++k) r.d[k] = dfa * a.d[k] + dfb * b.d[k];
  return r;
}

struct History {
  double p_n = 0, tau_n = 0, rho_plast_n = 0;
  double dir_p = 1, dir_tau = 0;  ///< unit stress-path direction of the last plastic step
  /// shear hardening (model_parameters.hpp, ShearHardening): the offset delta of the old state
  /// and the part of it in rho_plast_n; the compaction's own rho_c_n = rho_plast_n - shear_applied
  double shear_delta = 0, shear_applied = 0;
  double rho_c_n() const { return rho_plast_n - shear_applied; }
  /// the last h solved for this return (local_jacobian_reverse.hpp, solve_reverse_h_newton) at
  /// (h_at_p, h_at_tau), with its implicit gradient there: the next solve starts from the
  /// linear prediction (the Newton's iterates are close; h_start 0: none yet)
  mutable double h_start = 0, h_at_p = 0, h_at_tau = 0, h_grad_p = 0, h_grad_tau = 0;
};

/// The shear hardening's rates for one increment: the path memory's factors (ShearPathMemory, 1
/// without it; the material sets them from the old state) and the model's saturation C, taken
/// once per model (its four divisions were taken in every evaluation of the offset before;
/// <= 0: shear_offset takes ShearHardening::saturation()).
struct ShearRates {
  double eta_factor = 1.0, recovery_factor = 1.0, saturation = 0.0;
};

struct Context {
  const ApexTable* apex = nullptr;
  LinearLaw tau1, tau2;
  bool has_apex_steepness = false;
  LinearLaw ln_apex_steepness;  ///< ln k(rho_plast), apex_shape.hpp
  /// k and expm1(-k) at rho_min and rho_max (make_context): outside the range the shape is held,
  /// and the return's evaluations there (the loose states, a third of bench material's) took
  /// both transcendentals anew each time
  double k_held[2] = {0, 0}, em_k_held[2] = {0, 0};
  double rho_min = 0, rho_max = 1;
  ShearHardening shear;
  ShearRates shear_rates;
  FlowParameters flow;
  double scale = 1;  ///< residual scale [GPa]
  /// Reverse loading with `yield.reverse.reference = loading` (model_parameters.hpp): h depends
  /// on the return's own p and rho_plast, through ratio = rev_limit / tau_f, tau_f = p_a g sqrt(phi)
  /// the forward surface at p, clamped to [0.02, 1]. The residual then takes the unscaled tau_tr,
  /// 2G and tau_n and scales them by h itself; rev_c = n . m (an input: the trial direction
  /// depends on the increment), rev_m2 = |m|^2, rev_limit = ratio x tau_load [GPa].
  bool h_of_p = false;
  double rev_m2 = 0, rev_limit = 0;
  /// With shear hardening h solves h = H(p, rho_plast(h)) at every evaluation. Where the first
  /// Newton step of that solve from its prediction is below h_condense_below h, the evaluation
  /// stays at the predicted h and corrects R by dR/dh times that step (its error is the step
  /// squared): the return's Newton on (p, tau, lambda) then runs as the joint Newton on
  /// (p, tau, lambda, h) would (local_jacobian_reverse.hpp). 0: h solved to rounding each time.
  double h_condense_below = 0;
  double well_posed_beta = 0.1;
  double dilatant_blend = 0.02;
  /// Where the stress-path direction that sets t and omega comes from: this step's own stress
  /// increment (implicit), the fixed direction in History::dir_p, dir_tau (held: the lagged
  /// fallback, the above-cone trial and the angle search), or the state's (p, tau) (secant).
  enum class Direction { step, held, state } direction = Direction::step;
  // The calibrated cone s_lo <= dtau/dp <= s_hi (where omega of Eq. 22 is inside its clamp) and
  // the slope range [t_s_lo, t_s_hi] = [min(s_lo, 0), max(s_hi, 0)] that t may take: t follows
  // the stress path inside it and is held at its ends outside. The range always contains the
  // slope 0 of uniform compression, so on the hydrostatic axis t = (1, 0) for every model
  // (a model with omega1 > omega_max has s_lo > 0: holding t at the cone edge there gave the
  // isotropic path a deviatoric flow that tau = 0 cannot satisfy, docs/material.md).
  double s_lo = 0, s_hi = 0, t_s_lo = 0, t_s_hi = 0;
  double t_lo_p = 1, t_lo_t = 0, t_hi_p = 1, t_hi_t = 0;  ///< unit t at the slopes t_s_lo, t_s_hi

  void set_flow(const FlowParameters& f) {
    flow = f;
    s_lo = (f.omega1 - f.omega_max) / f.omega2;  // slope where omega reaches its upper clamp
    s_hi = (f.omega1 - f.omega_min) / f.omega2;  // ... its lower clamp
    t_s_lo = std::min(s_lo, 0.0);
    t_s_hi = std::max(s_hi, 0.0);
    t_lo_p = 1 / std::sqrt(1 + t_s_lo * t_s_lo);
    t_lo_t = t_s_lo * t_lo_p;
    t_hi_p = 1 / std::sqrt(1 + t_s_hi * t_s_hi);
    t_hi_t = t_s_hi * t_hi_p;
  }
};

/// The context of a model (the direction is the caller's to set).
inline Context make_context(const ModelParameters& m, const YieldSurface& surface) {
  Context c;
  c.apex = &surface.apex();
  c.tau1 = m.yield.tau1;
  c.tau2 = m.yield.tau2;
  c.has_apex_steepness = m.yield.has_apex_steepness;
  c.ln_apex_steepness = m.yield.ln_apex_steepness;
  if (c.has_apex_steepness) {
    const double ends[2] = {m.yield.rho_plast_min, m.yield.rho_plast_max};
    for (int i = 0; i < 2; ++i) {
      c.k_held[i] = std::exp(c.ln_apex_steepness.at(ends[i]));
      c.em_k_held[i] = std::expm1(-c.k_held[i]);
    }
  }
  c.rho_min = m.yield.rho_plast_min;
  c.rho_max = m.yield.rho_plast_max;
  c.shear = m.shear;
  c.shear_rates.saturation = m.shear.saturation();
  c.set_flow(m.flow);
  return c;
}

/// rho_plast of a return that compacts to rho_c and shears plastically by gamma (>= 0), with its
/// partials, and the offset delta at its end (model_parameters.hpp, ShearHardening): the old
/// offset recovers by the compaction rho_c - rho_c_n, s = exp(-(rho_c - rho_c_n) / recovery),
/// then grows toward the saturation C by the shear beyond the threshold, delta = C - (C -
/// delta_n s) exp(-eta (gamma - threshold (rho_c - rho_c_n))+ / C), and is applied faded.
struct ShearOffset {
  double rho = 0, d_rho_c = 1, d_gamma = 0, delta = 0;
};
inline ShearOffset shear_offset(const ShearHardening& sh, const History& h, double rho_c, double gamma,
                                const ShearRates& rates = {}) {
  ShearOffset r;
  // exponential recovery: the same over a compaction however it is cut into returns (a linear
  // factor per return made it depend on the step)
  double s = 1.0, ds = 0.0;
  const double gained = rho_c - h.rho_c_n();
  if (gained > 0.0) {
    const double recovery = sh.recovery_density * rates.recovery_factor;
    s = std::exp(-gained / recovery);
    ds = -s / recovery;
  }
  const double d0 = h.shear_delta * s;
  // the shear that grows the offset: beyond `threshold` per unit compaction of this return
  const double g_eff = gamma - (gained > 0.0 ? sh.threshold * gained : 0.0);
  double delta = d0, d_d0 = 1.0, d_g = 0.0, d_rc_growth = 0.0;
  if (sh.active() && g_eff > 0.0) {
    const double eta = sh.eta * rates.eta_factor;
    const double C = rates.saturation > 0.0 ? rates.saturation : sh.saturation(), E = std::exp(-eta * g_eff / C);
    delta = C - (C - d0) * E;
    d_d0 = E;
    d_g = (C - d0) * (eta / C) * E;
    if (gained > 0.0) d_rc_growth = -d_g * sh.threshold;
  }
  double F, dF;
  sh.fade(rho_c, F, dF);
  r.delta = delta;
  r.rho = rho_c + delta * F;
  r.d_rho_c = 1.0 + (d_d0 * h.shear_delta * ds + d_rc_growth) * F + delta * dF;
  r.d_gamma = d_g * F;
  return r;
}

/// Whether the return carries shear hardening: an offset to recover or one that may grow, at a
/// rho_c below the end of the fade (rho_c only grows, so beyond it the offset is 0 for good, and
/// the return is the plain one, with its hand-composed reverse-loading evaluation).
inline bool shear_hardening_on(const Context& c, const History& h) {
  return (c.shear.active() || h.shear_delta > 0.0) && h.rho_c_n() < c.shear.fade_end;
}

/// omega and unit t from the stress-path increment (dp, dtau) of the step.
/// For dp > 0: omega = omega1 - omega2 tau_p clamped (Eq. 22, tau_p = dtau/dp) and
/// t = (1, tau_p)/|.| with its slope clamped to [t_s_lo, t_s_hi] (= [s_lo, s_hi], the cone
/// where omega is inside its clamp, widened to contain 0). Above the cone omega = omega_min
/// (associated), below it (down to dp = 0) omega = omega_max. Paths that recede in p (dp < 0)
/// are associated except a linear ramp in angle over the 45 degrees next to straight down,
/// which makes omega continuous around the whole circle. t always has t_p > 0: the
/// stress-path part of the flow always compacts.
template <class T>
void flow_weight(const Context& c, const T& dp, const T& dt, T& omega, T& tp, T& tt) {
  const double p = value_of(dp), q = value_of(dt);
  const FlowParameters& f = c.flow;
  if (p > 0 && q >= c.t_s_lo * p && q <= c.t_s_hi * p) {
    // t follows the path; omega from Eq. (22), clamped (the clamp only outside [s_lo, s_hi])
    const T slope = dt / dp;
    if (q < c.s_lo * p) omega = T(f.omega_max);
    else if (q > c.s_hi * p) omega = T(f.omega_min);
    else omega = f.omega1 - f.omega2 * slope;
    const T inv = 1.0 / sqrt(1.0 + slope * slope);
    tp = inv;
    tt = slope * inv;
    return;
  }
  if ((p >= 0 && q > c.t_s_hi * p) || (p < 0 && q > 0)) {
    omega = f.omega_min;
    tp = c.t_hi_p;
    tt = c.t_hi_t;
    return;
  }
  tp = c.t_lo_p;
  tt = c.t_lo_t;
  if (p >= 0) {
    omega = f.omega_max;
    return;
  }
  constexpr double pi = 3.14159265358979323846;
  T phi = atan2(dt, dp);
  if (value_of(phi) > 0) phi = phi - 2 * pi;  // dtau = +0 with dp < 0 is the same direction as -0
  const double w = (value_of(phi) + 0.75 * pi) / (0.25 * pi);
  if (w <= 0) omega = f.omega_min;
  else if (w >= 1) omega = f.omega_max;
  else omega = f.omega_min + (f.omega_max - f.omega_min) * ((phi + 0.75 * pi) / (0.25 * pi));
}

template <class T>
struct LocalOut {
  T R[3];
  T rho_plast, omega;
  T h = T(1.0);  ///< the reverse-loading scale (Context::h_of_p), else 1
  double shear_delta = 0;  ///< the shear-hardening offset at the end of the return
  double rho_c = 0;        ///< the compaction's own rho_plast (ShearHardening)
  double p_a = 0;  ///< p_a(rho_plast) [GPa], for the tension test after the return
};

/// p_a, tau1, tau2 and the apex steepness k at rho_plast (held at the range's ends outside it).
template <class T>
struct SurfaceAt {
  T pa, t1, t2, k;
};
template <class T>
SurfaceAt<T> surface_at(const Context& c, const T& rho) {
  SurfaceAt<T> s;
  const double rp = value_of(rho);
  double ln_pa, dln_pa;
  c.apex->evaluate(rp, ln_pa, dln_pa);
  s.pa = exp(lift(rho, ln_pa, dln_pa));
  s.k = T(0.0);
  if (rp >= c.rho_min && rp <= c.rho_max) {
    s.t1 = c.tau1.c0 + c.tau1.c1 * rho;
    s.t2 = c.tau2.c0 + c.tau2.c1 * rho;
    if (c.has_apex_steepness) s.k = exp(c.ln_apex_steepness.c0 + c.ln_apex_steepness.c1 * rho);
  } else {
    const double r = rp < c.rho_min ? c.rho_min : c.rho_max;
    s.t1 = T(c.tau1.at(r));
    s.t2 = T(c.tau2.at(r));
    if (c.has_apex_steepness) s.k = T(std::exp(c.ln_apex_steepness.at(r)));
  }
  return s;
}

/// The reverse-loading scale h at (p, rho_plast) for the trial direction's c (Context::h_of_p):
/// ratio = limit / sqrt(tau_f^2 + limit^2), limit / tau_f far from the apex, 1 at it, and smooth
/// in p through tau_f^2 = p_a^2 g^2 phi (tau_f itself has an infinite slope at the apex, where
/// the Newton then failed: 19 of 2e5 fuzz increments, states loaded next to p_a).
template <class U>
U reverse_h_at(const Context& c, const U& rho, const U& p, const U& rev_c) {
  const SurfaceAt<U> sc = surface_at(c, rho);
  const U xc = p / sc.pa, gc = sc.t1 + sc.t2 * xc;
  U dphic;
  const U phic = apex_phi(xc, sc.k, dphic);
  U ratio(1.0);
  if (value_of(phic) > 0 && value_of(gc) > 0) {
    ratio = c.rev_limit / sqrt(sc.pa * sc.pa * gc * gc * phic + c.rev_limit * c.rev_limit);
    if (value_of(ratio) < 0.02) ratio = U(0.02);
  }
  const U a = 0.5 * (1.0 - ratio), b = 1.0 - a * std::sqrt(c.rev_m2);
  const U inner = b * b - a * a * (c.rev_m2 - rev_c * rev_c);
  return a * rev_c + (value_of(inner) > 0 ? sqrt(inner) : U(0.0));
}

/// rho_plast = rho_c + the shear offset of the return's plastic shear (tau_tr - tau) / 2G in its
/// own variables (scaled where h != 1): flow that raises tau does not harden. `delta`: the
/// offset at the end.
template <class U>
U rho_with_offset(const Context& c, const History& h, const U& rho_c, const U& tau_tr, const U& G2, const U& tau,
                  double& delta) {
  const U gamma = (tau_tr - tau) / G2;
  const double gv = value_of(gamma) > 0 ? value_of(gamma) : 0.0;
  const ShearOffset so = shear_offset(c.shear, h, value_of(rho_c), gv, c.shear_rates);
  delta = so.delta;
  return lift2(rho_c, gamma, so.rho, so.d_rho_c, gv > 0 ? so.d_gamma : 0.0);
}

/// The root of F(h) = h - G(h) in (0, 1], G the reverse-loading scale at the rho_plast that h
/// itself gives (with shear hardening; solve_reverse_h below, local_jacobian_reverse.hpp):
/// Newton from h0, F(h, &slope) giving F and F', steps clamped to h <= 1 (1 along the fabric,
/// where the root is often 1 itself: a step to 1 + 1e-16 is a step to 1). An iterate whose own
/// residual is at rounding (4.5e-16; h and G are <= 1) is the root, and the caller keeps the
/// evaluation made there (`at_last_evaluation`): where the start (solve_reverse_h_newton's linear
/// prediction) is already the root, one evaluation instead of three. Otherwise a
/// step below 1e-13 h settles (quadratic: the root to rounding) and is verified by one more
/// evaluation, which the caller keeps too (a clamped step settles at 1 whether or not it is
/// the root). Accepting a residual of 1e-12 with a step of 1e-14 h instead, one evaluation
/// sooner, ran as fast but moved `calibrate`'s reverse ratio on data/dem from 0.2042 to 0.2065:
/// the implicit rule's point runs switch branches at such differences. Bisection over (0, 1]
/// where the Newton leaves that range or does not settle (`at_last_evaluation` false).
/// (The plain iteration h = G(h) contracts by only -0.4 where h ~ 0.3, fuzz.)
template <class Fn>
double newton_reverse_h(Fn&& F, double h0, bool* at_last_evaluation = nullptr) {
  if (at_last_evaluation) *at_last_evaluation = false;
  double h = h0;
  for (int k = 0; k < 30; ++k) {
    double slope;
    const double f = F(h, &slope);
    const double step = f / slope;
    if (std::fabs(f) <= 4.5e-16) {
      if (at_last_evaluation) *at_last_evaluation = true;
      return h;
    }
    const double next = std::min(h - step, 1.0);
    if (!(next > 0.0)) break;
    const bool settled = std::fabs(next - h) <= 1e-13 * h;
    h = next;
    if (settled && std::fabs(F(h, nullptr)) <= 1e-12) {
      if (at_last_evaluation) *at_last_evaluation = true;
      return h;
    }
  }
  double lo = 1e-6, hi = 1.0;
  for (int k = 0; k < 200 && hi - lo > 1e-16; ++k) {
    const double mid = 0.5 * (lo + hi);
    (F(mid, nullptr) > 0.0 ? hi : lo) = mid;
  }
  return 0.5 * (lo + hi);
}

/// h = H(p, rho_plast(tau_tr / h, 2G / h^2)) where h follows p and the shear offset follows the
/// scaled tau (residual() below), from h at rho_c, the slope 1 - G'(h) on a one-slot dual. The
/// hand-composed evaluation (local_jacobian_reverse.hpp) runs the same Newton with hand-derived
/// slopes. tau_tr and 2G unscaled.
inline double solve_reverse_h(const Context& c, const History& hist, double p, double tau, double rho_c, double tau_tr,
                              double G2, double rev_c) {
  using D1 = Dual<1>;
  double unused;
  auto F = [&](double hh, double* slope) {
    const D1 hd = D1::variable(hh, 0);
    const D1 G = reverse_h_at(c, rho_with_offset(c, hist, D1(rho_c), D1(tau_tr) / hd, D1(G2) / (hd * hd), D1(tau), unused),
                              D1(p), D1(rev_c));
    if (slope) *slope = 1.0 - G.d[0];
    return hh - G.v;
  };
  return newton_reverse_h(F, reverse_h_at(c, rho_c, p, rev_c));
}

/// tau_n is History::tau_n as an input: in reverse loading it is the start-of-step tau scaled by
/// this step's h, which depends on the strain increment (material.cpp).
/// Y is the type of the inputs y: double inside the Newton (only x carries derivatives, and
/// constant duals cost as much as variable ones), dual for the tangent (dx/dy).
template <class T, class Y = T>
LocalOut<T> residual(const Context& c, const History& h, const T& p, const T& tau, const T& lam, const Y& p_tr,
                     const Y& tau_tr_in, const Y& K, const Y& G2_in, const Y& rho_new, const Y& tau_n_in,
                     const Y& rev_c = Y(0.0)) {
  LocalOut<T> o;
  // Only compaction hardens: dilatant plastic volume change (possible on the dilatant side
  // p < p_peak, where n_p < 0) leaves rho_c as it is. Letting it soften the surface made
  // the local problem lose its root there (snap-back, docs/material.md).
  const T ep = (p_tr - p) / K;
  const T rho_c = value_of(ep) > 0 ? T(h.rho_c_n() + rho_new * ep) : T(h.rho_c_n());
  // reverse loading with h(p): the scaled inputs of the return (Context::h_of_p)
  const bool sheared = shear_hardening_on(c, h);
  T tau_tr(tau_tr_in), G2(G2_in), tau_n(tau_n_in);
  o.rho_c = value_of(rho_c);
  o.rho_plast = rho_c;
  if (!c.h_of_p) {
    if (sheared) o.rho_plast = rho_with_offset(c, h, rho_c, tau_tr, G2, tau, o.shear_delta);
  } else if (!sheared) {
    o.h = reverse_h_at(c, rho_c, p, T(rev_c));
  } else {
    // h follows the surface of the return's own rho_plast, which follows the scaled tau through
    // the shear offset: h = G(h) = H(p, rho_plast(tau_tr / h, 2G / h^2)), solved in values
    // (solve_reverse_h), then one Newton step on the duals from the root, which carries the
    // implicit derivatives dh = dG / (1 - G'(h)) and leaves the value as it is.
    const double pv = value_of(p), tv = value_of(tau), rcv = value_of(rho_c), ttr = value_of(tau_tr_in),
                 g2 = value_of(G2_in), cv = value_of(rev_c);
    double unused;
    const double h1 = solve_reverse_h(c, h, pv, tv, rcv, ttr, g2, cv);
    using D1 = Dual<1>;
    const D1 hd = D1::variable(h1, 0);
    const D1 Gd = reverse_h_at(c, rho_with_offset(c, h, D1(rcv), D1(ttr) / hd, D1(g2) / (hd * hd), D1(tv), unused),
                               D1(pv), D1(cv));
    const double slope = Gd.d[0];
    const T Gt = reverse_h_at(c, rho_with_offset(c, h, rho_c, T(tau_tr_in) / h1, T(G2_in) / (h1 * h1), tau, unused), p,
                              T(rev_c));
    o.h = h1 + (Gt - h1) / (1.0 - slope);
  }
  if (c.h_of_p) {
    tau_tr = tau_tr / o.h;
    G2 = G2 / (o.h * o.h);
    tau_n = tau_n / o.h;
    if (sheared) o.rho_plast = rho_with_offset(c, h, rho_c, tau_tr, G2, tau, o.shear_delta);
  }
  const SurfaceAt<T> sf = surface_at(c, o.rho_plast);
  const T pa = sf.pa;
  o.p_a = value_of(pa);
  const T x = p / pa, g = sf.t1 + sf.t2 * x, q = tau / pa, t2 = sf.t2;
  T dphi;
  const T phi = apex_phi(x, sf.k, dphi);
  const T f = q * q - g * g * phi;
  // gp = df/dx, gt = df/dq: the normal in (p, tau) up to the common factor 1/p_a
  const T gp = yield_df_dx(g, t2, phi, dphi), gt = 2.0 * q;
  const T gn = sqrt(gp * gp + gt * gt);
  const T np = gp / gn, nt = gt / gn;
  T tp, tt;
  switch (c.direction) {
    case Context::Direction::step: flow_weight(c, p - h.p_n, tau - tau_n, o.omega, tp, tt); break;
    case Context::Direction::held: flow_weight(c, T(h.dir_p), T(h.dir_tau), o.omega, tp, tt); break;
    case Context::Direction::state: flow_weight(c, p, tau, o.omega, tp, tt); break;
  }
  // Dilatant side (n_p <= 0, left of the top of the iso-level, never visited by the DEM
  // processes): associated flow. The blend over 0 < n_p < n_blend keeps omega continuous.
  // There the surface does not move (no softening, see rho_plast above), the stress-path
  // increment of a plastic step tends to zero and its direction carries no information.
  if (value_of(np) <= 0) o.omega = T(0.0);
  else if (value_of(np) < c.dilatant_blend) o.omega = o.omega * (np / c.dilatant_blend);
  // Well-posedness cap: the flow must push the stress back across the iso-level in the elastic
  // metric, (K n_p m_p + 2G n_tau m_tau) >= beta (K n_p^2 + 2G n_tau^2); where the stress-path
  // direction t points along or out of the surface (near its top, on the dilatant side) omega
  // is lowered just enough. Without it the return has no lambda > 0 root there (model notes).
  const T a = K * np * np + G2 * nt * nt, b = K * np * tp + G2 * nt * tt;
  if (value_of(b) < c.well_posed_beta * value_of(a)) {
    const T cap = (1.0 - c.well_posed_beta) * a / (a - b);
    if (value_of(cap) < value_of(o.omega)) o.omega = cap;
  }
  const T mp = (1.0 - o.omega) * np + o.omega * tp;
  const T mt = (1.0 - o.omega) * nt + o.omega * tt;
  o.R[0] = (p_tr - p - K * lam * mp) / c.scale;
  o.R[1] = (tau_tr - tau - G2 * lam * mt) / c.scale;
  if (c.h_of_p) o.R[1] = o.R[1] * o.h;  // in the units of R0 (material.cpp scales the other path)
  o.R[2] = f;
  return o;
}

}  // namespace nanopress::constitutive::detail
