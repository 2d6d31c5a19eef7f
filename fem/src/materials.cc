// Check materials of the pressing solver (elasticity, volumetric cap).
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "nanopress/fem/material.hpp"

namespace nanopress::fem {

using dealii::identity_tensor;
using dealii::outer_product;
using dealii::unit_symmetric_tensor;

namespace {
SymmetricTensor<4, 3> isotropic(double bulk_like, double G) {
  const SymmetricTensor<2, 3> I = unit_symmetric_tensor<3>();
  const SymmetricTensor<4, 3> II = outer_product(I, I);
  return bulk_like * II + 2.0 * G * (identity_tensor<3>() - II / 3.0);
}
}  // namespace

LinearElastic::LinearElastic(double bulk_modulus, double shear_modulus)
    : K(bulk_modulus), G(shear_modulus) {}

MaterialState LinearElastic::initial_state(double density) const {
  MaterialState s;
  s.density = density;
  s.density_plast = density;
  return s;
}

LocalResult LinearElastic::update(const MaterialState& old, const SymmetricTensor<2, 3>& deps,
                                  MaterialState& updated, SymmetricTensor<4, 3>* tangent,
                                  const LocalRoot* /*start: one root*/) const {
  const SymmetricTensor<4, 3> C = isotropic(K, G);
  updated = old;
  updated.stress = old.stress + C * deps;
  updated.density = old.density * std::exp(-dealii::trace(deps));
  updated.plastic = false;
  if (tangent) *tangent = C;
  return {};
}

VolumetricCap::VolumetricCap(double bulk_modulus, double shear_modulus, double p0_,
                             double lambda_, double max_increment_)
    : K(bulk_modulus), G(shear_modulus), p0(p0_), lambda(lambda_), max_increment(max_increment_) {}

MaterialState VolumetricCap::initial_state(double density) const {
  MaterialState s;
  s.density = density;
  s.density_plast = density;
  s.internal[0] = density;  // rho0: reference of the plastic compaction
  return s;
}

LocalResult VolumetricCap::update(const MaterialState& old, const SymmetricTensor<2, 3>& deps,
                                  MaterialState& updated, SymmetricTensor<4, 3>* tangent,
                                  const LocalRoot* /*start: one root*/) const {
  LocalResult res;
  if (!std::isfinite(deps.norm()) || deps.norm() > max_increment) {
    std::ostringstream m;
    m << "strain increment " << deps.norm() << " above the local limit " << max_increment;
    res.ok = false;
    res.message = m.str();
    return res;
  }
  const SymmetricTensor<2, 3> I = unit_symmetric_tensor<3>();
  const double e = -dealii::trace(deps);
  const double p_old = -dealii::trace(old.stress) / 3.0;
  const SymmetricTensor<2, 3> s = dealii::deviator(old.stress) + 2.0 * G * dealii::deviator(deps);
  const double p_trial = p_old + K * e;
  const double kappa_old = std::log(old.density_plast / old.internal[0]);
  auto pc = [&](double k) { return p0 * std::exp(k / lambda); };
  double dkappa = 0, dpde = K;
  if (p_trial > pc(kappa_old)) {
    int it = 0;
    for (; it < 60; ++it) {
      const double g = p_trial - K * dkappa - pc(kappa_old + dkappa);
      const double dg = -K - pc(kappa_old + dkappa) / lambda;
      const double step = -g / dg;
      dkappa += step;
      if (std::abs(step) < 1e-15 * (1 + std::abs(dkappa))) break;
    }
    res.iterations = it + 1;
    if (it == 60 || !std::isfinite(dkappa)) {
      res.ok = false;
      res.message = "volumetric cap return did not converge";
      return res;
    }
    const double H = pc(kappa_old + dkappa) / lambda;
    dpde = K * H / (K + H);
  }
  const double p = p_trial - K * dkappa;
  updated = old;
  updated.stress = s - p * I;
  updated.density = old.density * std::exp(e);
  updated.density_plast = old.density_plast * std::exp(dkappa);
  updated.plastic = dkappa > 0;
  if (tangent) *tangent = isotropic(dpde, G);
  return res;
}

#ifndef NANOPRESS_FEM_WITH_CONSTITUTIVE
std::unique_ptr<Material> make_nanopowder_material(const std::string&, const std::string&, double) {
  throw std::runtime_error(
      "Material model 'nanopowder' needs the constitutive library (branch material), which "
      "this build does not have; use 'elastic' or 'cap'");
}
bool nanopowder_material_available() { return false; }
#endif

}  // namespace nanopress::fem
