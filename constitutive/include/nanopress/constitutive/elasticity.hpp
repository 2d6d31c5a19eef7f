#pragma once
// Elastic part of the model: K(rho) of Eq. (12) and its mean over a strain increment.
#include "nanopress/constitutive/model_parameters.hpp"

namespace nanopress::constitutive {

/// K(rho) = k1 rho + k2 rho exp(k3 rho) [GPa], Eq. (12).
double bulk_modulus_GPa(const ElasticParameters& e, double rho);
/// dK/drho [GPa].
double bulk_modulus_slope_GPa(const ElasticParameters& e, double rho);

/// Moduli of one increment from rho_old to rho_new. K is the mean of K over ln rho,
/// K = (1/ln(rho_new/rho_old)) * integral K(rho) dln(rho), so that an elastic volumetric
/// path gives p = integral K dln rho exactly however it is cut (Eq. 9: dp = K drho/rho).
struct IncrementModuli {
  double K_GPa = 0.0;        ///< mean bulk modulus
  double G2_GPa = 0.0;       ///< 2 x shear modulus: 3K for the Eq. (15) split, 3K(1-2nu)/(1+nu) otherwise
  double dK_drho_new = 0.0;  ///< derivatives with respect to rho_new (rho_old fixed)
  double dG2_drho_new = 0.0;
};
/// `level_ratio` (YieldSurface::level_ratio of the start-of-step stress) applies the softening
/// inside the surface (ElasticParameters::unload_*); 1, the default, is the surface itself.
IncrementModuli increment_moduli(const ElasticParameters& e, double rho_old, double rho_new, double level_ratio = 1.0);

/// g(s) = g0 + (1 - g0) s^m of ElasticParameters::unload_g0, s clamped to [0, 1].
double unloading_factor(const ElasticParameters& e, double level_ratio);

/// p reached by elastic uniform compression from rho_from to rho_to, starting at p = 0:
/// integral of K(rho)/rho drho [GPa].
double elastic_pressure_rise_GPa(const ElasticParameters& e, double rho_from, double rho_to);

}  // namespace nanopress::constitutive
