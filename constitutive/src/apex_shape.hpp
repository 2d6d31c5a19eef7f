#pragma once
// The apex shape of the yield surface (`yield.apex_steepness`; docs/material.md). Eq. (14) reads
// tau = p_a (tau1 + tau2 x) sqrt(phi(x)) with phi = 1 - x. The DEM's low-density iso-levels are
// caps: the sheared processes reach a rho_plast level at nearly the apex pressure of "1:1" with a
// large tau, which sqrt(1 - x) cannot draw. The generalisation
//     phi(x; k) = (1 - x) E(k (x - 1)) / E(-k),   E(z) = (e^z - 1) / z,  E(0) = 1,
// keeps phi(0) = 1 (the cohesion tau1 p_a) and phi(1) = 0 (the apex at p_a), and its slope at
// the apex, -1/E(-k) = -k/(1 - e^-k), steepens with k: k = 0 is Eq. (14) exactly, at k = 20
// sqrt(phi(0.9)) = 0.93 (tests/constitutive/test_apex.cpp). Beyond the apex (x > 1, where only
// Newton iterates go: every root has phi >= 0, so x <= 1) phi continues by its tangent at the apex,
// so nothing overflows and f is C1 there. The second-order Taylor polynomial (C2) grew as k u^2 / 2:
// on a steep cap (k = 20 ... 200) the return's Newton from beyond the apex then only halved its
// distance per iteration, and a finite-element die from loose fill with wall friction stalled
// (docs/material.md, "Robustness").
// Written once for double and dual numbers (the return's Jacobian and tangent differentiate it).
#include <cmath>

#include "dual.hpp"

namespace nanopress::constitutive::detail {

/// E(z) = (e^z - 1)/z; the series near 0 where the quotient cancels.
template <class T>
T expm1_ratio(const T& z) {
  if (std::fabs(value_of(z)) < 1e-3) return 1.0 + z * (0.5 + z * (1.0 / 6.0 + z * (1.0 / 24.0 + z * (1.0 / 120.0))));
  return (exp(z) - 1.0) / z;
}
/// phi(x; k) and d phi / dx. k = 0 (exactly) is Eq. (14)'s 1 - x without any exp.
/// (1 - x) E(k (x - 1)) / E(-k) = expm1(k (x - 1)) / expm1(-k): two expm1 and one division, no
/// series branch near the apex, exact to rounding on both sides of it.
/// `em_k` = expm1(-k), where the caller has it (the same value: the same result to the bit).
template <class T>
T apex_phi(const T& x, const T& k, const T& em_k, T& dphi) {
  if (value_of(k) == 0.0) {
    dphi = T(-1.0);
    return 1.0 - x;
  }
  const T inv_em = 1.0 / em_k, u = x - 1.0;  // expm1(-k) < 0
  if (value_of(u) > 0.0) {  // the tangent at the apex (d phi / dx there is k / expm1(-k))
    dphi = k * inv_em;
    return u * dphi;
  }
  const T em = expm1(k * u);
  dphi = k * (em + 1.0) * inv_em;
  return em * inv_em;
}
template <class T>
T apex_phi(const T& x, const T& k, T& dphi) {
  if (value_of(k) == 0.0) {
    dphi = T(-1.0);
    return 1.0 - x;
  }
  return apex_phi(x, k, T(expm1(T(-k))), dphi);
}

/// df/dx of the squared form f = q^2 - g^2 phi(x), g = tau1 + tau2 x: the p-part of the normal
/// (its tau-part is df/dq = 2 q), shared by the return and the calibration's normals.
template <class T, class U>
T yield_df_dx(const T& g, const U& tau2, const T& phi, const T& dphi) {
  return -g * (2.0 * tau2 * phi + g * dphi);
}

/// psi = phi(x) / (1 - x) for x = 1 - w^2 (w >= 0): smooth at the apex, where phi's square root is
/// not (the level-ratio search runs in w for that reason).
/// `inv_e_k` = 1 / E(-k), constant along a search at fixed k (the caller computes it once).
template <class T>
T apex_psi_of_w(const T& w, double k, double inv_e_k) {
  if (k == 0.0) return T(1.0);
  return expm1_ratio(T(-k * (w * w))) * inv_e_k;
}

}  // namespace nanopress::constitutive::detail
