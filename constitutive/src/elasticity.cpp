#include "nanopress/constitutive/elasticity.hpp"

#include <algorithm>
#include <cmath>

namespace nanopress::constitutive {

double bulk_modulus_GPa(const ElasticParameters& e, double rho) {
  return e.k1_GPa * rho + e.k2_GPa * rho * std::exp(e.k3 * rho);
}

double bulk_modulus_slope_GPa(const ElasticParameters& e, double rho) {
  return e.k1_GPa + e.k2_GPa * std::exp(e.k3 * rho) * (1.0 + e.k3 * rho);
}

namespace {
// exp(u) for |u| <= 0.06 by its Taylor series to u^10 (relative error < 1e-16 there); std::exp
// beyond.
double exp_small(double u) {
  if (std::fabs(u) > 0.06) return std::exp(u);
  // Horner in u/k with the reciprocals as constants: ten divisions in a dependent chain cost
  // more than the exp they replace
  static constexpr double inv_k[11] = {0, 1.0, 1.0 / 2, 1.0 / 3, 1.0 / 4, 1.0 / 5, 1.0 / 6, 1.0 / 7, 1.0 / 8, 1.0 / 9, 1.0 / 10};
  double s = 1.0;
  for (int k = 10; k >= 1; --k) s = 1.0 + s * u * inv_k[k];
  return s;
}

// F(rho) = integral K(rho)/rho drho; `ek` = exp(k3 rho)
double primitive(const ElasticParameters& e, double rho, double ek) {
  if (e.k3 == 0.0) return (e.k1_GPa + e.k2_GPa) * rho;
  return e.k1_GPa * rho + e.k2_GPa / e.k3 * ek;
}
double primitive(const ElasticParameters& e, double rho) { return primitive(e, rho, std::exp(e.k3 * rho)); }
}  // namespace


double elastic_pressure_rise_GPa(const ElasticParameters& e, double rho_from, double rho_to) {
  return primitive(e, rho_to) - primitive(e, rho_from);
}

double unloading_factor(const ElasticParameters& e, double s) {
  if (!e.unload_softening()) return 1.0;
  s = std::clamp(s, 0.0, 1.0);
  return e.unload_g0 + (1.0 - e.unload_g0) * std::pow(s, e.unload_m);
}

IncrementModuli increment_moduli(const ElasticParameters& e, double rho_old, double rho_new, double level_ratio) {
  IncrementModuli m;
  const double x = std::log(rho_new / rho_old);
  if (std::fabs(x) > 1e-3) {
    // exp(k3 rho_new) once for F and K (bulk_modulus_GPa's expression)
    const double ek_new = std::exp(e.k3 * rho_new);
    m.K_GPa = (primitive(e, rho_new, ek_new) - primitive(e, rho_old)) / x;
    m.dK_drho_new = (e.k1_GPa * rho_new + e.k2_GPa * rho_new * ek_new - m.K_GPa) / (rho_new * x);
  } else {
    // 3-point Gauss in ln rho: no cancellation for small steps, error O(x^6). The nodes differ
    // from rho_old by less than 0.1 %, so their exponentials come from one exp and a series
    // (the update's most frequent path: 9 calls of exp before, 1 now).
    static const double xi[3] = {0.5 - 0.5 * std::sqrt(0.6), 0.5, 0.5 + 0.5 * std::sqrt(0.6)};
    static const double w[3] = {5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0};
    const double e_old = std::exp(e.k3 * rho_old);
    double dk_dx = 0.0;
    for (int i = 0; i < 3; ++i) {
      const double r = rho_old * exp_small(xi[i] * x);
      const double ek = e_old * exp_small(e.k3 * (r - rho_old));  // exp(k3 r)
      const double K = e.k1_GPa * r + e.k2_GPa * r * ek, dK = e.k1_GPa + e.k2_GPa * ek * (1.0 + e.k3 * r);
      m.K_GPa += w[i] * K;
      dk_dx += w[i] * dK * r * xi[i];
    }
    m.dK_drho_new = dk_dx / rho_new;
  }
  if (e.unload_softening() && level_ratio < 1.0) {  // g is fixed over the increment
    const double g = unloading_factor(e, level_ratio);
    m.K_GPa *= g;
    m.dK_drho_new *= g;
  }
  double nu = 0.0, dnu = 0.0;
  if (e.law == ElasticLaw::nu_rho) nu = e.nu0 + e.nu1 * rho_new, dnu = e.nu1;
  if (e.law == ElasticLaw::k_rho_eq15) {
    m.G2_GPa = 3.0 * m.K_GPa;
    m.dG2_drho_new = 3.0 * m.dK_drho_new;
  } else {
    const double r = (1.0 - 2.0 * nu) / (1.0 + nu), dr = -3.0 / ((1.0 + nu) * (1.0 + nu)) * dnu;
    m.G2_GPa = 3.0 * m.K_GPa * r;
    m.dG2_drho_new = 3.0 * (m.dK_drho_new * r + m.K_GPa * dr);
  }
  return m;
}

}  // namespace nanopress::constitutive
