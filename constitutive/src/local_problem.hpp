#pragma once
// The local (return-mapping) residual, written once for double and dual numbers.
//
// Unknowns x = (p, tau, lambda); inputs y = (p_tr, tau_tr, K, 2G, rho_new); history
// (p_n, tau_n, rho_plast_n). With the deviator direction fixed to the trial one,
//   R0 = (p_tr - p - K lambda m_p) / s           (volumetric elastic relation)
//   R1 = (tau_tr - tau - 2G lambda m_tau) / s     (deviatoric elastic relation)
//   R2 = f(p, tau; rho_plast)                     (consistency, squared form of Eq. 14)
// m = (1 - omega) n + omega t: n the unit normal of the iso-level in (p, tau), t the unit
// stress-path direction of this very step (implicit), omega from the step's stress-path angle
// (docs/material.md, "The tau_p hazard"). rho_plast = rho_plast_n + rho_new e^p, e^p =
// (p_tr - p)/K: Eq. (13)'s split, the one the p_a table was derived with.
#include <cmath>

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
};

struct Context {
  const ApexTable* apex = nullptr;
  LinearLaw tau1, tau2;
  double rho_min = 0, rho_max = 1;
  FlowParameters flow;
  double scale = 1;  ///< residual scale [GPa]
  // unit t at the two edges of the calibrated cone
  double t_lo_p = 1, t_lo_t = 0, t_hi_p = 1, t_hi_t = 0, s_lo = 0, s_hi = 0;

  void set_flow(const FlowParameters& f) {
    flow = f;
    s_lo = (f.omega1 - f.omega_max) / f.omega2;  // slope where omega reaches its upper clamp
    s_hi = (f.omega1 - f.omega_min) / f.omega2;  // ... its lower clamp
    t_lo_p = 1 / std::sqrt(1 + s_lo * s_lo);
    t_lo_t = s_lo * t_lo_p;
    t_hi_p = 1 / std::sqrt(1 + s_hi * s_hi);
    t_hi_t = s_hi * t_hi_p;
  }
};

/// omega and unit t from the stress-path increment (dp, dtau) of the step.
/// Inside the cone s_lo <= dtau/dp <= s_hi (dp > 0) this is Eq. (22) with tau_p = dtau/dp;
/// above it omega = omega_min (associated), below it (down to dp = 0) omega = omega_max with t
/// held at the cone edge; paths that recede in p (dp < 0) are associated except a linear ramp
/// in angle over the 45 degrees next to straight down, which makes omega continuous around
/// the whole circle. t always has t_p > 0: the stress-path part of the flow always compacts.
template <class T>
void flow_weight(const Context& c, const T& dp, const T& dt, T& omega, T& tp, T& tt) {
  const double p = value_of(dp), q = value_of(dt);
  const FlowParameters& f = c.flow;
  if (p > 0 && q >= c.s_lo * p && q <= c.s_hi * p) {
    const T slope = dt / dp;
    omega = f.omega1 - f.omega2 * slope;
    const T inv = 1.0 / sqrt(1.0 + slope * slope);
    tp = inv;
    tt = slope * inv;
    return;
  }
  if ((p >= 0 && q > c.s_hi * p) || (p < 0 && q > 0)) {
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
};

template <class T>
LocalOut<T> residual(const Context& c, const History& h, const T& p, const T& tau, const T& lam, const T& p_tr,
                     const T& tau_tr, const T& K, const T& G2, const T& rho_new) {
  LocalOut<T> o;
  o.rho_plast = h.rho_plast_n + rho_new * (p_tr - p) / K;
  const double rp = value_of(o.rho_plast);
  double ln_pa, dln_pa;
  c.apex->evaluate(rp, ln_pa, dln_pa);
  const T pa = exp(lift(o.rho_plast, ln_pa, dln_pa));
  T t1, t2;
  if (rp >= c.rho_min && rp <= c.rho_max) {
    t1 = c.tau1.c0 + c.tau1.c1 * o.rho_plast;
    t2 = c.tau2.c0 + c.tau2.c1 * o.rho_plast;
  } else {
    const double r = rp < c.rho_min ? c.rho_min : c.rho_max;
    t1 = c.tau1.at(r);
    t2 = c.tau2.at(r);
  }
  const T x = p / pa, g = t1 + t2 * x, h1 = 1.0 - x, q = tau / pa;
  const T f = q * q - g * g * h1;
  const T gp = g * (g - 2.0 * t2 * h1), gt = 2.0 * q;
  const T gn = sqrt(gp * gp + gt * gt);
  const T np = gp / gn, nt = gt / gn;
  T tp, tt;
  flow_weight(c, p - h.p_n, tau - h.tau_n, o.omega, tp, tt);
  const T mp = (1.0 - o.omega) * np + o.omega * tp;
  const T mt = (1.0 - o.omega) * nt + o.omega * tt;
  o.R[0] = (p_tr - p - K * lam * mp) / c.scale;
  o.R[1] = (tau_tr - tau - G2 * lam * mt) / c.scale;
  o.R[2] = f;
  return o;
}

}  // namespace nanopress::constitutive::detail
