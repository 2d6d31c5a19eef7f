#pragma once
// The solver's own small material interface (deal.II tensors). Materials: isotropic linear
// elasticity, a volumetric-hardening compaction model (both for checks), and the
// nanopowder law of constitutive/ through one adapter (nanopowder_adapter.cc).
#include <deal.II/base/symmetric_tensor.h>

#include <array>
#include <memory>
#include <string>

namespace nanopress::fem {

using dealii::SymmetricTensor;

/// State of one material point. sigma tension-positive [GPa]; density relative.
struct MaterialState {
  SymmetricTensor<2, 3> stress;
  double density = 0;
  double density_plast = 0;
  bool plastic = false;             ///< last increment was plastic
  std::array<double, 12> internal{}; ///< material-specific internal variables
};

/// The local return's unknowns where it ended on a root that another update of the same
/// increment can start from (the nanopowder law's implicit rule; constitutive ReturnStart).
struct LocalRoot {
  bool valid = false;
  std::array<double, 3> x{};
  /// where the update also computed its tangent: d x / d deps (Mandel, row-major 3 x 6) and deps
  /// itself (Mandel), so that the next iterate's return starts from the first-order prediction
  /// for its own increment (constitutive ReturnStart::has_sensitivity)
  bool has_sensitivity = false;
  std::array<double, 18> sensitivity{};
  std::array<double, 6> strain_increment{};
};

/// Result of one local update.
struct LocalResult {
  bool ok = true;
  int iterations = 0;
  std::string message;
  LocalRoot root;
};

class Material {
 public:
  virtual ~Material() = default;
  virtual std::string name() const = 0;
  virtual MaterialState initial_state(double density) const = 0;
  /// Stress update for the strain increment `deps` (small-strain increment on the
  /// configuration of the increment; compression negative). Writes the consistent tangent
  /// d sigma / d deps (not necessarily major-symmetric) when `tangent` is not null. Must not
  /// throw; reports failure through LocalResult.ok so that the solver can cut the increment.
  /// `start`: this point's root at an earlier iterate of the same increment, which a law with
  /// several roots starts from (so that the response does not jump between them).
  virtual LocalResult update(const MaterialState& old, const SymmetricTensor<2, 3>& deps,
                             MaterialState& updated, SymmetricTensor<4, 3>* tangent,
                             const LocalRoot* start = nullptr) const = 0;
  /// The factor by which the law softens its moduli for an increment from `s` (1: none). The
  /// nanopowder law takes it at the start of an increment, so an unloading increment over which
  /// it falls far is inaccurate; the solver shortens or splits such increments (Loading/Softening
  /// tolerance, Loading/Softening substeps).
  virtual double unloading_factor(const MaterialState& /*s*/) const { return 1.0; }
  /// Empty, or why a fill at `density` lies outside what the law was calibrated on.
  virtual std::string fill_warning(double /*density*/) const { return {}; }
};

/// Isotropic linear elasticity, sigma = sigma_old + C : deps; density = rho_old exp(-tr deps).
class LinearElastic final : public Material {
 public:
  LinearElastic(double bulk_modulus, double shear_modulus);
  std::string name() const override { return "elastic"; }
  MaterialState initial_state(double density) const override;
  LocalResult update(const MaterialState& old, const SymmetricTensor<2, 3>& deps,
                     MaterialState& updated, SymmetricTensor<4, 3>* tangent,
                     const LocalRoot* start = nullptr) const override;
  double K, G;
};

/// Volumetric-hardening compaction model (a check material, not the paper's law): elastic
/// deviatoric part (G), volumetric cap p <= p_c = p0 exp(eps_p / lambda) with eps_p the
/// plastic compaction (ln rho_plast / rho0), implicit scalar return, consistent tangent.
/// An increment whose |deps| exceeds `max_increment` is refused (to exercise cutting).
class VolumetricCap final : public Material {
 public:
  VolumetricCap(double bulk_modulus, double shear_modulus, double p0, double lambda,
                double max_increment);
  std::string name() const override { return "cap"; }
  MaterialState initial_state(double density) const override;
  LocalResult update(const MaterialState& old, const SymmetricTensor<2, 3>& deps,
                     MaterialState& updated, SymmetricTensor<4, 3>* tangent,
                     const LocalRoot* start = nullptr) const override;
  double K, G, p0, lambda, max_increment;
};

/// The nanopowder law of constitutive/ (built when that library is present).
/// flow_direction: "implicit" or "secant" (constitutive::FlowDirection); local_tolerance: the
/// return's tolerance on its scaled residuals and on f (constitutive::UpdateOptions::tolerance).
std::unique_ptr<Material> make_nanopowder_material(const std::string& model_file,
                                                   const std::string& flow_direction = "implicit",
                                                   double local_tolerance = 1e-11);
bool nanopowder_material_available();

}  // namespace nanopress::fem
