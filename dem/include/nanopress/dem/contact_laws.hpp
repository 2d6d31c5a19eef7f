#pragma once
// The paper's interaction laws (Eqs. 3-7), each a small pure function of the contact geometry.
// Conventions: h = d_g - r is the overlap (positive when the spheres interpenetrate); every
// force returned here is a magnitude (attraction pulls the centres together, repulsion pushes).
#include <cmath>

#include "nanopress/dem/material.hpp"

namespace nanopress::dem::laws {

/// Hamaker attraction, Eq. (3), uncapped and without cutoff [nN]. Diverges at r = d_g - alpha d0.
inline double hamaker_raw(const Material& m, double r) {
  const double s = r + m.alpha_d0;
  const double d2 = m.diameter * m.diameter;
  const double d6 = d2 * d2 * d2;
  const double gap = s * s - d2;
  return (M_PI * M_PI / 3.0) * m.hamaker_nd03 * m.epsilon * d6 / (s * s * s * gap * gap);
}

/// Precomputed attraction with the paper's cap f_a(r <= d_g) = f_a(d_g) and a smooth cutoff:
/// a C1 switch S(t) = 1 - 3t^2 + 2t^3 over [r_cut - width, r_cut] keeps the force continuous.
/// The constant (pi^2/3) n d0^3 epsilon d_g^6 of Eq. (3) is multiplied out once, in the order
/// hamaker_raw uses, so raw(r) equals hamaker_raw(m, r) bit for bit.
class Attraction {
 public:
  Attraction() = default;
  explicit Attraction(const Material& m)
      : enabled_(m.adhesion),
        diameter_(m.diameter),
        cutoff_(m.adhesion_cutoff),
        switch_on_(std::max(m.diameter, m.adhesion_cutoff - m.adhesion_switch_width)),
        f_max_(hamaker_raw(m, m.diameter)),
        alpha_d0_(m.alpha_d0),
        d2_(m.diameter * m.diameter),
        c_((M_PI * M_PI / 3.0) * m.hamaker_nd03 * m.epsilon * (d2_ * d2_ * d2_)) {}

  bool enabled() const { return enabled_; }
  double cutoff() const { return enabled_ ? cutoff_ : diameter_; }
  double max_force() const { return enabled_ ? f_max_ : 0.0; }

  /// Eq. (3) without cap or cutoff; equals hamaker_raw.
  double raw(double r) const {
    const double s = r + alpha_d0_;
    const double gap = s * s - d2_;
    return c_ / (s * s * s * gap * gap);
  }

  double operator()(double r) const {
    if (!enabled_ || r >= cutoff_) return 0.0;
    if (r <= diameter_) return f_max_;
    const double f = raw(r);
    if (r <= switch_on_) return f;
    const double t = (r - switch_on_) / (cutoff_ - switch_on_);
    return f * (1.0 - t * t * (3.0 - 2.0 * t));
  }

  /// Same value as operator() for an enabled attraction, written without branches so that a
  /// loop over many distances vectorises (the raw law is evaluated and discarded where capped).
  double select(double r) const {
    const double f = raw(r);
    const double t = (r - switch_on_) / (cutoff_ - switch_on_);
    const double switched = r <= switch_on_ ? f : f * (1.0 - t * t * (3.0 - 2.0 * t));
    const double capped = r <= diameter_ ? f_max_ : switched;
    return r >= cutoff_ ? 0.0 : capped;
  }

 private:
  bool enabled_ = false;
  double diameter_ = 10.0, cutoff_ = 10.0, switch_on_ = 10.0, f_max_ = 0.0;
  double alpha_d0_ = 0.1, d2_ = 100.0, c_ = 0.0;
};

/// Coefficients of the elastic law (4) in the form f_e = E d^2 [A x^{3/2} + B (-(x + ln(1-x)))],
/// x = h/d, precomputed so the kernel does no divisions by material constants.
struct ElasticCoefficients {
  double A = 0.0, B = 0.0, Ed2 = 0.0, Ed = 0.0, inv_d = 0.0;
  ElasticCoefficients() = default;
  explicit ElasticCoefficients(const Material& m) {
    const double nu = m.poisson;
    switch (m.normal_law) {
      case NormalLaw::paper: A = 1.0 / (3.0 * (1.0 - nu) * (1.0 - nu)); break;
      case NormalLaw::paper_textbook:
      case NormalLaw::hertz: A = 1.0 / (3.0 * (1.0 - nu * nu)); break;
    }
    B = m.normal_law == NormalLaw::hertz ? 0.0
                                         : (M_PI / 4.0) * (1.0 - nu) / ((1.0 - 2.0 * nu) * (1.0 + nu));
    Ed2 = m.young * m.diameter * m.diameter;
    Ed = m.young * m.diameter;
    inv_d = 1.0 / m.diameter;
  }
};

/// -(x + ln(1 - x)) = sum_{k>=2} x^k / k, the bulk term of Eq. (4). For x <= 0.05 (overlaps up
/// to 0.5 nm) eleven terms are exact to 1e-15 relative and cheaper than log1p; beyond, log1p.
inline double bulk_series(double x) {
  double s = 1.0 / 12.0;
  s = 1.0 / 11.0 + x * s;
  s = 1.0 / 10.0 + x * s;
  s = 1.0 / 9.0 + x * s;
  s = 1.0 / 8.0 + x * s;
  s = 1.0 / 7.0 + x * s;
  s = 1.0 / 6.0 + x * s;
  s = 1.0 / 5.0 + x * s;
  s = 1.0 / 4.0 + x * s;
  s = 1.0 / 3.0 + x * s;
  s = 1.0 / 2.0 + x * s;
  return x * x * s;
}
inline constexpr double bulk_series_limit = 0.05;  ///< bulk_term uses the series up to here
inline double bulk_term(double x) {
  if (x > bulk_series_limit) return -(x + std::log1p(-x));
  return bulk_series(x);
}

/// Eq. (4) from x = h/d_g > 0 and its square root (which the caller shares with the contact radius).
inline double elastic_force_x(const ElasticCoefficients& c, double x, double sqrt_x) {
  return c.Ed2 * (c.A * x * sqrt_x + c.B * bulk_term(x));
}
/// Same, with the bulk term given (the kernel evaluates its series in a vectorised pre-pass).
inline double elastic_force_xb(const ElasticCoefficients& c, double x, double sqrt_x, double bulk) {
  return c.Ed2 * (c.A * x * sqrt_x + c.B * bulk);
}

/// Elastic repulsion, Eq. (4) [nN]; zero for h <= 0.
inline double elastic_force(const ElasticCoefficients& c, double h) {
  if (h <= 0.0) return 0.0;
  const double x = h * c.inv_d;
  return elastic_force_x(c, x, std::sqrt(x));
}

/// Normal stiffness df_e/dh of Eq. (4) [nN/nm].
inline double elastic_stiffness(const ElasticCoefficients& c, double h) {
  if (h <= 0.0) return 0.0;
  const double x = h * c.inv_d;
  return c.Ed * (1.5 * c.A * std::sqrt(x) + c.B * x / (1.0 - x));
}

/// Contact radius a = sqrt(h d_g)/2 [nm] (section 2).
inline double contact_radius(double h, double diameter) { return h > 0.0 ? 0.5 * std::sqrt(h * diameter) : 0.0; }

/// Tangential stiffness k_t with f_t = k_t delta, Eq. (5) [nN/nm].
inline double tangential_stiffness(const Material& m, double a) {
  const double nu = m.poisson;
  const double paper = 4.0 * m.young * a / ((2.0 - nu) * (1.0 + nu));
  return m.tangential_law == TangentialLaw::paper ? paper : 0.5 * paper;
}

/// Sliding limit of |f_t|, Eq. (5): min(mu f_e, pi a^2 sigma_b); the mu-limit is dropped for bonded contacts.
inline double tangential_limit(const Material& m, double a, double f_e, bool bonded) {
  const double strength = M_PI * a * a * m.shear_strength;
  return bonded ? strength : std::min(m.friction * f_e, strength);
}

/// Twisting stiffness with M_p = k_p theta_p, Eq. (6) [nN nm/rad].
inline double twisting_stiffness(const Material& m, double a) {
  return 8.0 * m.young * a * a * a / (3.0 * (1.0 + m.poisson));
}

/// Twisting limit, Eq. (6): min(mu M(a), pi/2 a^3 sigma_b) with M(a) = (3 pi / 16) f_e a for a Hertz
/// pressure distribution (model notes); the mu-limit is dropped for bonded contacts.
inline double twisting_limit(const Material& m, double a, double f_e, bool bonded) {
  const double strength = 0.5 * M_PI * a * a * a * m.shear_strength;
  return bonded ? strength : std::min(m.friction * (3.0 * M_PI / 16.0) * f_e * a, strength);
}

/// Rolling (bending) stiffness with M_r = k_r theta_r, Eq. (7) [nN nm/rad].
inline double rolling_stiffness(const Material& m, double a) {
  return (4.0 / 3.0) * m.young * a * a * a / (1.0 - m.poisson * m.poisson);
}

/// Rolling limit, Eq. (7): a f_e / 3.
inline double rolling_limit(double a, double f_e) { return a * std::max(f_e, 0.0) / 3.0; }

}  // namespace nanopress::dem::laws
