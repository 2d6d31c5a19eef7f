#pragma once
// The local (return-mapping) residual, written once for double and dual numbers.
//
// Unknowns x = (p, tau, lambda); inputs y = (p_tr, tau_tr, K, 2G, rho_new); history
// (p_n, tau_n, rho_plast_n). With the deviator direction fixed to the trial one,
//   R0 = (p_tr - p - K lambda m_p) / s           (volumetric elastic relation)
//   R1 = (tau_tr - tau - 2G lambda m_tau) / s     (deviatoric elastic relation)
//   R2 = f(p, tau; rho_plast)                     (consistency, squared form of Eq. 14, yield_surface.hpp)
// m = (1 - omega) n + omega t: n the unit normal of the iso-level in (p, tau) at the end of
// the step, t and omega from the stress-path direction (p - p_n, tau - tau_n) of this very
// step (implicit, as Eq. 21 measures it; material.cpp finds that fixed point by Newton on
// (p, tau, lambda) and, where the Newton stalls, by a root search on the path angle), or, as
// the fallback where it has no root (the path turns within the step), from the direction of
// the previous plastic step kept as history (docs/material.md, "The tau_p hazard"). rho_plast = rho_plast_n + rho_new e^p, e^p =
// max(p_tr - p, 0)/K: Eq. (13)'s split, the one the p_a table was derived with.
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

struct History {
  double p_n = 0, tau_n = 0, rho_plast_n = 0;
  double dir_p = 1, dir_tau = 0;  ///< unit stress-path direction of the last plastic step
};

struct Context {
  const ApexTable* apex = nullptr;
  LinearLaw tau1, tau2;
  bool has_apex_steepness = false;
  LinearLaw ln_apex_steepness;  ///< ln k(rho_plast), apex_shape.hpp
  double rho_min = 0, rho_max = 1;
  FlowParameters flow;
  double scale = 1;  ///< residual scale [GPa]
  /// Reverse loading with `yield.reverse.reference = loading` (model_parameters.hpp): h depends
  /// on the return's own p and rho_plast, through ratio = rev_limit / tau_f, tau_f = p_a g sqrt(phi)
  /// the forward surface at p, clamped to [0.02, 1]. The residual then takes the unscaled tau_tr,
  /// 2G and tau_n and scales them by h itself; rev_c = n . m (an input: the trial direction
  /// depends on the increment), rev_m2 = |m|^2, rev_limit = ratio x tau_load [GPa].
  bool h_of_p = false;
  double rev_m2 = 0, rev_limit = 0;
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
  c.rho_min = m.yield.rho_plast_min;
  c.rho_max = m.yield.rho_plast_max;
  c.set_flow(m.flow);
  return c;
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
  double p_a = 0;  ///< p_a(rho_plast) [GPa], for the tension test after the return
};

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
  // p < p_peak, where n_p < 0) leaves rho_plast as it is. Letting it soften the surface made
  // the local problem lose its root there (snap-back, docs/material.md).
  const T ep = (p_tr - p) / K;
  if (value_of(ep) > 0) o.rho_plast = h.rho_plast_n + rho_new * ep;
  else o.rho_plast = T(h.rho_plast_n);
  const double rp = value_of(o.rho_plast);
  double ln_pa, dln_pa;
  c.apex->evaluate(rp, ln_pa, dln_pa);
  const T pa = exp(lift(o.rho_plast, ln_pa, dln_pa));
  o.p_a = value_of(pa);
  T t1, t2, k(0.0);
  if (rp >= c.rho_min && rp <= c.rho_max) {
    t1 = c.tau1.c0 + c.tau1.c1 * o.rho_plast;
    t2 = c.tau2.c0 + c.tau2.c1 * o.rho_plast;
    if (c.has_apex_steepness) k = exp(c.ln_apex_steepness.c0 + c.ln_apex_steepness.c1 * o.rho_plast);
  } else {
    const double r = rp < c.rho_min ? c.rho_min : c.rho_max;
    t1 = c.tau1.at(r);
    t2 = c.tau2.at(r);
    if (c.has_apex_steepness) k = T(std::exp(c.ln_apex_steepness.at(r)));
  }
  const T x = p / pa, g = t1 + t2 * x, q = tau / pa;
  T dphi;
  const T phi = apex_phi(x, k, dphi);
  const T f = q * q - g * g * phi;
  // reverse loading with h(p): the scaled inputs of the return (Context::h_of_p)
  T tau_tr(tau_tr_in), G2(G2_in), tau_n(tau_n_in);
  if (c.h_of_p) {
    // ratio = limit / sqrt(tau_f^2 + limit^2): limit / tau_f far from the apex, 1 at it, and
    // smooth in p through tau_f^2 = p_a^2 g^2 phi (tau_f itself has an infinite slope at the apex,
    // where the Newton then failed: 19 of 2e5 fuzz increments, states loaded next to p_a)
    T ratio(1.0);
    if (value_of(phi) > 0 && value_of(g) > 0) {
      ratio = c.rev_limit / sqrt(pa * pa * g * g * phi + c.rev_limit * c.rev_limit);
      if (value_of(ratio) < 0.02) ratio = T(0.02);
    }
    const T a = 0.5 * (1.0 - ratio), b = 1.0 - a * std::sqrt(c.rev_m2);
    const T inner = b * b - a * a * (c.rev_m2 - rev_c * rev_c);
    o.h = a * rev_c + (value_of(inner) > 0 ? sqrt(inner) : T(0.0));
    tau_tr = tau_tr / o.h;
    G2 = G2 / (o.h * o.h);
    tau_n = tau_n / o.h;
  }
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
