#pragma once
// The local residual of local_problem.hpp with its Jacobian dR/d(p, tau, lambda), derived by
// hand, in plain doubles: what the return's Newton evaluates at every iterate.
//
// Why not the Dual<3> residual: every quantity but the two elastic relations depends on
// (p, tau) only, and most on p only (rho_plast, hence p_a, tau1, tau2, k and x = p / p_a; with
// shear hardening rho_plast follows tau too, added as dR/d rho_plast x d rho_plast/d tau), so
// three dual slots carried through every operation did mostly multiplications by zero; the dual
// residual was 45 % of a calibrated-model update (docs/material.md, "Stress tests and speed").
// Each branch here mirrors one of residual() and the template stays the reference:
// tests/constitutive/test_local_jacobian.cpp compares both, value and Jacobian, over random
// states on every branch (flow-weight clamps, reversed paths, dilatant blend, well-posedness
// cap, beyond the apex, rho_plast outside the calibrated range). With `inputs` it also gives
// dR/dy, y = (p_tr, tau_tr, K, 2G, rho_new, tau_n), for the consistent tangent: most of R
// depends on y only through rho_plast, so one partial in rho_plast (the "_r" values) serves
// p_tr, K and rho_new at once. Where the reverse-loading scale h follows p (Context::h_of_p),
// which this function does not know, local_jacobian_reverse.hpp composes it with h's partials.
#include <cmath>
#include <limits>

#include "local_problem.hpp"

namespace nanopress::constitutive::detail {

/// Which branches an evaluation took (a bit each, for the test that must visit them all).
enum LocalBranch : unsigned {
  in_cone = 1u << 0,          ///< t follows the path, omega from Eq. (22)
  in_cone_clamped = 1u << 1,  ///< ... with omega at a clamp
  above_cone = 1u << 2,
  below_cone = 1u << 3,
  receding_ramp = 1u << 4,  ///< dp < 0: omega on its ramp in angle
  receding_flat = 1u << 5,  ///< dp < 0: omega constant
  dilatant = 1u << 6,
  dilatant_blend = 1u << 7,
  well_posed_cap = 1u << 8,
  beyond_apex = 1u << 9,
  rho_outside = 1u << 10,
  no_hardening = 1u << 11,  ///< e^p <= 0: rho_c held
  sheared = 1u << 12,       ///< shear hardening on (an offset to recover or to grow)
};

struct LocalEval {
  double R[3];
  double J[3][3];  ///< J[i][j] = dR_i / dx_j, x = (p, tau, lambda)
  /// B[i][j] = dR_i / dy_j, y = (p_tr, tau_tr, K, 2G, rho_new, tau_n); only with `inputs`
  double B[3][6];
  double rho_plast, omega, p_a;
  double rho_c = 0, shear_delta = 0;  ///< compaction's rho_plast and the shear offset at the end
  /// d rho_plast / dx (p, tau) and, with `inputs`, / dy (y as B; local_jacobian_reverse.hpp composes
  /// h(rho_plast) with them)
  double rho_x[2] = {0, 0}, rho_y[6] = {0, 0, 0, 0, 0, 0};
  unsigned branches;  ///< LocalBranch bits
  double h = 1.0;     ///< the reverse-loading scale where it follows p (material.cpp), else 1
  /// where the evaluation was condensed (Context::h_condense_below): h above is the h it was taken
  /// at minus h_step (the first Newton step of h = H(h) from there), h_residual that h - H(h);
  /// R is corrected to the reported h, everything else (J, B, rho_plast, p_a, omega) is at the
  /// h it was taken at, |h_step| = |h_residual / slope| away. Both 0 where h is the solved root
  double h_step = 0.0, h_residual = 0.0;
  /// The transcendental values of this evaluation, for an evaluation at the same point to reuse
  /// (the tangent's at the Newton's solution): ln p_a, its slope, p_a (the field above) and k at
  /// rho_plast = rho_key, and expm1(-k), expm1(k (x - 1)) at x = x_key.
  double rho_key = std::numeric_limits<double>::quiet_NaN(), ln_pa = 0, dln_pa = 0, k = 0;
  double x_key = std::numeric_limits<double>::quiet_NaN(), em_k = 0, em_x = 0;
  /// the shear offset (two exponentials) at rho_c = so_rho_c and gamma = so_gamma
  double so_rho_c = std::numeric_limits<double>::quiet_NaN(), so_gamma = 0;
  ShearOffset so;
};

/// A value with its gradient in (p, tau).
struct Grad2 {
  double v, p, t;
};

/// The surface at (rho_plast, p): p_a, tau1, tau2, k and phi(x; k) of apex_shape.hpp with their
/// partials in rho_plast at fixed p (`_r`) and in x and k (phi_x = dphi, dphi_x, ...): the stage
/// that residual_jacobian() and reverse_h() (local_jacobian_reverse.hpp) share. Writes the
/// transcendental values to `cache` (LocalEval's keys) and reuses those of `prior` where its
/// rho_plast and x are the same to the last bit.
struct SurfaceStage {
  double pa, pa_r, inv_pa, x;
  double t1, t2, k, t1_r = 0.0, t2_r = 0.0, k_r = 0.0;
  double phi, dphi, phi_x, phi_k = 0.0, dphi_x = 0.0, dphi_k = 0.0;
  bool outside = false, beyond_apex = false;
};

inline SurfaceStage surface_stage(const Context& c, double rho, double p, const LocalEval* prior, LocalEval& cache) {
  SurfaceStage st;
  const bool same_rho = prior && prior->rho_key == rho;
  double ln_pa, dln_pa;
  if (same_rho) {
    ln_pa = prior->ln_pa;
    dln_pa = prior->dln_pa;
  } else {
    c.apex->evaluate(rho, ln_pa, dln_pa);
  }
  cache.rho_key = rho;
  cache.ln_pa = ln_pa;
  cache.dln_pa = dln_pa;
  const double pa = same_rho ? prior->p_a : std::exp(ln_pa);
  st.pa = pa;
  st.pa_r = pa * dln_pa;
  cache.p_a = pa;
  double k = 0.0;
  int held = -1;  // outside the range: the end whose shape is held
  if (rho >= c.rho_min && rho <= c.rho_max) {
    st.t1 = c.tau1.c0 + c.tau1.c1 * rho;
    st.t2 = c.tau2.c0 + c.tau2.c1 * rho;
    st.t1_r = c.tau1.c1;
    st.t2_r = c.tau2.c1;
    if (c.has_apex_steepness) {
      k = same_rho ? prior->k : std::exp(c.ln_apex_steepness.c0 + c.ln_apex_steepness.c1 * rho);
      st.k_r = k * c.ln_apex_steepness.c1;
    }
  } else {
    st.outside = true;
    held = rho < c.rho_min ? 0 : 1;
    const double r = held == 0 ? c.rho_min : c.rho_max;
    st.t1 = c.tau1.at(r);
    st.t2 = c.tau2.at(r);
    if (c.has_apex_steepness) k = c.k_held[held];
  }
  st.k = k;
  cache.k = k;
  st.inv_pa = 1.0 / pa;
  const double x = p * st.inv_pa;
  st.x = x;
  if (k == 0.0) {
    st.phi = 1.0 - x;
    st.dphi = st.phi_x = -1.0;
  } else {
    const double E = held >= 0 ? c.em_k_held[held] : same_rho ? prior->em_k : std::expm1(-k), inv_em = 1.0 / E, inv_em_k = inv_em * inv_em * (E + 1.0);
    cache.em_k = E;
    const double u = x - 1.0;
    if (u > 0.0) {  // the tangent at the apex
      // no expm1(k (x - 1)) here: an earlier one at another rho_plast must not match its x later
      // (the return's cache outlives one evaluation, local_jacobian_reverse.hpp)
      cache.x_key = std::numeric_limits<double>::quiet_NaN();
      st.beyond_apex = true;
      st.dphi = st.phi_x = k * inv_em;
      st.phi = u * st.dphi;
      st.dphi_k = inv_em + k * inv_em_k;
      st.phi_k = u * st.dphi_k;
    } else {
      const double em = same_rho && prior->x_key == x ? prior->em_x : std::expm1(k * u), e = em + 1.0;
      cache.x_key = x;
      cache.em_x = em;
      st.phi = em * inv_em;
      st.dphi = st.phi_x = k * e * inv_em;
      st.phi_k = u * e * inv_em + em * inv_em_k;
      st.dphi_x = k * st.dphi;
      st.dphi_k = e * (inv_em * (1.0 + k * u) + k * inv_em_k);
    }
  }
  return st;
}

template <bool inputs = false, bool rho_inputs = inputs>
/// `prior`: an evaluation whose transcendental values are reused where its rho_plast and x are
/// the same to the last bit (then they are the same values; nothing else is taken from it).
/// `rho_inputs = false` (with `inputs`) leaves out the inputs' paths through rho_plast: B's columns
/// tau_tr, 2G and tau_n are exact (with shear hardening including their paths through the
/// offset), the others lack their rho_plast terms (the reverse-loading Newton needs only those
/// three, for the chain through h(p); local_jacobian_reverse.hpp).
inline void residual_jacobian(const Context& c, const History& h, double p, double tau, double lam, double p_tr,
                              double tau_tr, double K, double G2, double rho_new, double tau_n, LocalEval& o,
                              const LocalEval* prior = nullptr) {
  // rho_c (p only): compaction hardens, dilatant plastic volume change does not soften;
  // rho_plast = rho_c + the shear offset, which also follows tau (local_problem.hpp)
  const double ep = (p_tr - p) / K;
  double rho_c = h.rho_c_n(), rc_p = 0.0;
  unsigned br = 0;
  if (!(ep > 0)) br |= no_hardening;
  if (ep > 0) {
    rho_c += rho_new * ep;
    rc_p = -rho_new / K;
  }
  double rho = rho_c, rho_rc = 1.0, rho_g = 0.0, gamma = 0.0;  // d rho_plast / d rho_c, / d gamma
  o.shear_delta = 0.0;
  o.rho_c = rho_c;
  if (shear_hardening_on(c, h)) {
    br |= sheared;
    gamma = (tau_tr - tau) / G2;
    const double g = gamma > 0 ? gamma : 0.0;
    const bool same = prior && prior->so_rho_c == rho_c && prior->so_gamma == g;
    const ShearOffset so = same ? prior->so : shear_offset(c.shear, h, rho_c, g, c.shear_rates);
    o.so = so;
    o.so_rho_c = rho_c;
    o.so_gamma = g;
    rho = so.rho;
    rho_rc = so.d_rho_c;
    if (gamma > 0) rho_g = so.d_gamma;
    o.shear_delta = so.delta;
  }
  const double rho_p = rho_rc * rc_p, rho_t = -rho_g / G2;
  o.rho_x[0] = rho_p;
  o.rho_x[1] = rho_t;
  if constexpr (inputs) {
    const bool hardening = ep > 0;
    o.rho_y[0] = hardening ? rho_new / K * rho_rc : 0.0;
    o.rho_y[1] = rho_g / G2;
    o.rho_y[2] = hardening ? -rho_new * ep / K * rho_rc : 0.0;
    o.rho_y[3] = -rho_g * gamma / G2;
    o.rho_y[4] = hardening ? ep * rho_rc : 0.0;
    o.rho_y[5] = 0.0;
  }
  // the partials in rho_plast at fixed (p, tau) are needed for the inputs and, where rho_plast
  // follows tau, for the tau column itself
  const bool with_r = rho_inputs || rho_g != 0.0;
  o.rho_plast = rho;
  const SurfaceStage ss = surface_stage(c, rho, p, prior, o);
  if (ss.outside) br |= rho_outside;
  if (ss.beyond_apex) br |= beyond_apex;
  const double pa_r = ss.pa_r, pa_p = pa_r * rho_p, inv_pa = ss.inv_pa;
  const double t1 = ss.t1, t2 = ss.t2, t1_r = ss.t1_r, t2_r = ss.t2_r, k_r = ss.k_r;
  const double t1_p = t1_r * rho_p, t2_p = t2_r * rho_p, k_p = k_r * rho_p;
  const double x = ss.x, x_p = (1.0 - x * pa_p) * inv_pa;
  const double g = t1 + t2 * x, g_p = t1_p + t2_p * x + t2 * x_p;
  const double q = tau * inv_pa, q_p = -q * pa_p * inv_pa, q_t = inv_pa;
  const double phi = ss.phi, dphi = ss.dphi, phi_x = ss.phi_x, phi_k = ss.phi_k, dphi_x = ss.dphi_x,
               dphi_k = ss.dphi_k;
  const double phi_p = phi_x * x_p + phi_k * k_p, dphi_p = dphi_x * x_p + dphi_k * k_p;
  // partials in rho_plast at fixed p, tau (for the inputs, and for tau where rho_plast follows it)
  double x_r = 0, g_r = 0, q_r = 0, phi_r = 0, dphi_r = 0;
  if (with_r) {
    x_r = -x * pa_r * inv_pa;
    g_r = t1_r + t2_r * x + t2 * x_r;
    q_r = -q * pa_r * inv_pa;
    phi_r = phi_x * x_r + phi_k * k_r;
    dphi_r = dphi_x * x_r + dphi_k * k_r;
  }

  const double f = q * q - g * g * phi;
  const double f_p = 2.0 * q * q_p - 2.0 * g * g_p * phi - g * g * phi_p, f_t = 2.0 * q * q_t;
  // the normal (unit) from gp = df/dx (p only) and gt = df/dq
  const double w = 2.0 * t2 * phi + g * dphi;
  const double gp = -g * w;
  const double gp_p = -g_p * w - g * (2.0 * t2_p * phi + 2.0 * t2 * phi_p + g_p * dphi + g * dphi_p);
  const double gt = 2.0 * q, gt_p = 2.0 * q_p, gt_t = 2.0 * q_t;
  const double gn = std::sqrt(gp * gp + gt * gt), inv_gn = 1.0 / gn;
  const double np = gp * inv_gn, nt = gt * inv_gn;
  const double sp = np * gp_p + nt * gt_p, st = nt * gt_t;
  const double np_p = (gp_p - np * sp) * inv_gn, nt_p = (gt_p - nt * sp) * inv_gn;
  const double np_t = -np * st * inv_gn, nt_t = (gt_t - nt * st) * inv_gn;
  double f_r = 0, np_r = 0, nt_r = 0;
  if (with_r) {
    f_r = 2.0 * q * q_r - 2.0 * g * g_r * phi - g * g * phi_r;
    const double gp_r = -g_r * w - g * (2.0 * t2_r * phi + 2.0 * t2 * phi_r + g_r * dphi + g * dphi_r);
    const double gt_r = 2.0 * q_r, sr = np * gp_r + nt * gt_r;
    np_r = (gp_r - np * sr) * inv_gn;
    nt_r = (gt_r - nt * sr) * inv_gn;
  }

  // omega and t of flow_weight(), with their gradients; the path (dp, dt) has gradient
  // identity for the step and state directions, zero for the held one
  double dp, dt, dd;
  switch (c.direction) {
    case Context::Direction::step: dp = p - h.p_n, dt = tau - tau_n, dd = 1.0; break;
    case Context::Direction::held: dp = h.dir_p, dt = h.dir_tau, dd = 0.0; break;
    default: dp = p, dt = tau, dd = 1.0; break;
  }
  const FlowParameters& fl = c.flow;
  Grad2 om{0, 0, 0}, tp{0, 0, 0}, tt{0, 0, 0};
  // up to the dilatant blend, .t is the path's derivative only, and d/dtau_n = -d/dtau there
  const double path_n = c.direction == Context::Direction::step ? -1.0 : 0.0;
  if (dp > 0 && dt >= c.t_s_lo * dp && dt <= c.t_s_hi * dp) {
    const double s = dt / dp, s_p = -s / dp * dd, s_t = dd / dp;
    br |= in_cone;
    if (dt < c.s_lo * dp || dt > c.s_hi * dp) {
      om.v = dt < c.s_lo * dp ? fl.omega_max : fl.omega_min;
      br |= in_cone_clamped;
    } else {
      om = {fl.omega1 - fl.omega2 * s, -fl.omega2 * s_p, -fl.omega2 * s_t};
    }
    const double inv = 1.0 / std::sqrt(1.0 + s * s), inv3 = inv * inv * inv;
    tp = {inv, -s * inv3 * s_p, -s * inv3 * s_t};
    tt = {s * inv, inv3 * s_p, inv3 * s_t};
  } else if ((dp >= 0 && dt > c.t_s_hi * dp) || (dp < 0 && dt > 0)) {
    br |= above_cone;
    om.v = fl.omega_min;
    tp.v = c.t_hi_p;
    tt.v = c.t_hi_t;
  } else {
    tp.v = c.t_lo_p;
    tt.v = c.t_lo_t;
    if (dp >= 0) {
      br |= below_cone;
      om.v = fl.omega_max;
    } else {
      constexpr double pi = 3.14159265358979323846;
      double a = std::atan2(dt, dp);
      if (a > 0) a -= 2 * pi;
      const double wr = (a + 0.75 * pi) / (0.25 * pi);
      if (wr <= 0 || wr >= 1) {
        br |= receding_flat;
        om.v = wr <= 0 ? fl.omega_min : fl.omega_max;
      } else {
        br |= receding_ramp;
        const double scale = (fl.omega_max - fl.omega_min) / (0.25 * pi) * dd / (dp * dp + dt * dt);
        om = {fl.omega_min + (fl.omega_max - fl.omega_min) * wr, -dt * scale, dp * scale};
      }
    }
  }
  // derivatives in rho_plast (r), tau_n (n), K and 2G (k, g) beside the (p, tau) gradient
  double om_r = 0, om_n = 0, om_k = 0, om_g = 0, tp_n = 0, tt_n = 0;
  if constexpr (inputs) {
    om_n = path_n * om.t;
    tp_n = path_n * tp.t;
    tt_n = path_n * tt.t;
  }
  // dilatant side and its blend
  if (np <= 0) {
    om = {0, 0, 0};
    om_n = 0;
    br |= dilatant;
  } else if (np < c.dilatant_blend) {
    br |= dilatant_blend;
    const double b = 1.0 / c.dilatant_blend;
    if (with_r) om_r = om.v * np_r * b;
    if constexpr (inputs) om_n = om_n * np * b;
    om = {om.v * np * b, (om.p * np + om.v * np_p) * b, (om.t * np + om.v * np_t) * b};
  }
  // well-posedness cap
  const double a = K * np * np + G2 * nt * nt, b = K * np * tp.v + G2 * nt * tt.v;
  if (b < c.well_posed_beta * a) {
    const double cap = (1.0 - c.well_posed_beta) * a / (a - b);
    if (cap < om.v) {
      br |= well_posed_cap;
      const double a_p = 2.0 * (K * np * np_p + G2 * nt * nt_p), a_t = 2.0 * (K * np * np_t + G2 * nt * nt_t);
      const double b_p = K * (np_p * tp.v + np * tp.p) + G2 * (nt_p * tt.v + nt * tt.p);
      const double b_t = K * (np_t * tp.v + np * tp.t) + G2 * (nt_t * tt.v + nt * tt.t);
      const double r = (1.0 - c.well_posed_beta) / ((a - b) * (a - b));
      om = {cap, r * (a * b_p - b * a_p), r * (a * b_t - b * a_t)};
      if (with_r) {
        const double a_r = 2.0 * (K * np * np_r + G2 * nt * nt_r), b_r = K * np_r * tp.v + G2 * nt_r * tt.v;
        om_r = r * (a * b_r - b * a_r);
      }
      if constexpr (inputs) {
        const double b_n = K * np * tp_n + G2 * nt * tt_n;
        om_n = r * a * b_n;
        om_k = r * (a * np * tp.v - b * np * np);
        om_g = r * (a * nt * tt.v - b * nt * nt);
      }
    }
  }
  o.omega = om.v;
  o.branches = br;
  const double mp = (1.0 - om.v) * np + om.v * tp.v, mt = (1.0 - om.v) * nt + om.v * tt.v;
  const double mp_p = om.p * (tp.v - np) + (1.0 - om.v) * np_p + om.v * tp.p;
  const double mp_t = om.t * (tp.v - np) + (1.0 - om.v) * np_t + om.v * tp.t;
  const double mt_p = om.p * (tt.v - nt) + (1.0 - om.v) * nt_p + om.v * tt.p;
  const double mt_t = om.t * (tt.v - nt) + (1.0 - om.v) * nt_t + om.v * tt.t;
  const double is = 1.0 / c.scale;
  o.R[0] = (p_tr - p - K * lam * mp) * is;
  o.R[1] = (tau_tr - tau - G2 * lam * mt) * is;
  o.R[2] = f;
  o.J[0][0] = (-1.0 - K * lam * mp_p) * is;
  o.J[0][1] = -K * lam * mp_t * is;
  o.J[0][2] = -K * mp * is;
  o.J[1][0] = -G2 * lam * mt_p * is;
  o.J[1][1] = (-1.0 - G2 * lam * mt_t) * is;
  o.J[1][2] = -G2 * mt * is;
  o.J[2][0] = f_p;
  o.J[2][1] = f_t;
  o.J[2][2] = 0.0;
  double R_r[3] = {0.0, 0.0, 0.0};  // dR / d rho_plast at fixed (p, tau)
  if (with_r) {
    const double mp_r = om_r * (tp.v - np) + (1.0 - om.v) * np_r, mt_r = om_r * (tt.v - nt) + (1.0 - om.v) * nt_r;
    R_r[0] = -K * lam * mp_r * is;
    R_r[1] = -G2 * lam * mt_r * is;
    R_r[2] = f_r;
  }
  if (rho_t != 0.0)
    for (int i = 0; i < 3; ++i) o.J[i][1] += R_r[i] * rho_t;
  if constexpr (inputs) {
    const double mp_n = om_n * (tp.v - np) + om.v * tp_n, mt_n = om_n * (tt.v - nt) + om.v * tt_n;
    const double mp_k = om_k * (tp.v - np), mt_k = om_k * (tt.v - nt);
    const double mp_g = om_g * (tp.v - np), mt_g = om_g * (tt.v - nt);
    // rho_c = rho_c_n + rho_new (p_tr - p) / K where e^p > 0
    const bool hardens = ep > 0;
    const double r_ptr = hardens ? rho_new / K * rho_rc : 0.0, r_K = hardens ? -rho_new * ep / K * rho_rc : 0.0;
    const double r_rho = hardens ? ep * rho_rc : 0.0;
    for (int i = 0; i < 3; ++i) {
      o.B[i][0] = R_r[i] * r_ptr;
      o.B[i][2] = R_r[i] * r_K;
      o.B[i][4] = R_r[i] * r_rho;
    }
    o.B[0][0] += is;
    o.B[0][1] = 0.0;
    o.B[1][1] = is;
    o.B[2][1] = 0.0;
    o.B[0][2] += -lam * (mp + K * mp_k) * is;
    o.B[1][2] += -G2 * lam * mt_k * is;
    o.B[0][3] = -K * lam * mp_g * is;
    o.B[1][3] = -lam * (mt + G2 * mt_g) * is;
    o.B[2][3] = 0.0;
    o.B[0][5] = -K * lam * mp_n * is;
    o.B[1][5] = -G2 * lam * mt_n * is;
    o.B[2][5] = 0.0;
  }
  if (inputs && rho_g != 0.0) {
    // gamma = (tau_tr - tau) / 2G: the shear offset's paths from tau_tr and 2G (exact with
    // rho_inputs = false too: the reverse-loading composition needs these two columns)
    const double r_T = rho_g / G2, r_G = -rho_g * gamma / G2;
    for (int i = 0; i < 3; ++i) {
      o.B[i][1] += R_r[i] * r_T;
      o.B[i][3] += R_r[i] * r_G;
    }
  }
}

}  // namespace nanopress::constitutive::detail
