#pragma once
// Evaluates every pair of the neighbour list with the paper's contact model, updates the
// contact histories, and gathers forces and torques per particle in a fixed order (so results
// do not depend on the thread count). Also returns the Love-formula stress of the evaluated state.
#include <array>
#include <cstddef>
#include <functional>
#include <vector>

#include "nanopress/dem/contact_laws.hpp"
#include "nanopress/dem/neighbor_list.hpp"
#include "nanopress/dem/strong_bond.hpp"

namespace nanopress::dem {

using Tensor3 = std::array<double, 9>;  ///< row-major 3x3

/// What one evaluation measured; sums are over the whole list.
struct EvaluationSummary {
  Tensor3 stress{};              ///< Love formula, Eq. (1): tension positive [GPa]
  std::size_t contacts = 0;      ///< touching pairs (r < d_g)
  std::size_t bonded = 0;        ///< touching pairs with a strong bond
  double elastic_force_sum = 0;  ///< sum of f_e over contacts [nN]
  double max_overlap = 0;        ///< largest h = d_g - r [nm]

  EvaluationSummary& operator+=(const EvaluationSummary& o) {
    for (int k = 0; k < 9; ++k) stress[k] += o.stress[k];
    contacts += o.contacts;
    bonded += o.bonded;
    elastic_force_sum += o.elastic_force_sum;
    max_overlap = std::max(max_overlap, o.max_overlap);
    return *this;
  }
  double mean_elastic_force() const { return contacts ? elastic_force_sum / double(contacts) : 0.0; }
};

class ForceField {
 public:
  explicit ForceField(const Material& m);

  const Material& material() const { return material_; }
  /// Range beyond which pairs do not interact [nm].
  double cutoff() const { return attraction_.cutoff(); }
  const laws::Attraction& attraction() const { return attraction_; }

  /// Called from inside the gather's parallel loop for each reduction chunk [begin, end) of
  /// particles (deterministic_sum.hpp) once their forces and torques are final, so that a caller's
  /// per-particle pass (the relaxation's sums) needs no parallel region and barrier of its own.
  using GatheredChunk = std::function<void(std::size_t begin, std::size_t end)>;

  /// Computes pair forces, updates histories, fills p.f* and p.t*, zeroes p.dphi*.
  EvaluationSummary evaluate(Particles& p, const PeriodicCell& cell, NeighborList& list,
                             const GatheredChunk& after_gather = {});

  /// Largest contact stiffness (normal or tangential) for an overlap h [nN/nm]; sets the time step.
  double max_stiffness(double h) const;

  /// Per-particle sums of the contact stiffnesses of the current state (the diagonal of the
  /// stiffness matrix, bounded from above): translational k_n + k_t [nN/nm] and rotational
  /// k_t R^2 + k_r + k_p [nN nm]. Reads histories, changes nothing; for preconditioning.
  void diagonal_stiffness(const Particles& p, const PeriodicCell& cell, const NeighborList& list,
                          std::vector<double>& k_translation, std::vector<double>& k_rotation) const;

 private:
  Material material_;
  laws::Attraction attraction_;
  laws::BondParameters bond_;
  std::vector<PairForce> pair_forces_;
  /// Torque on i per entry (torque of the tangential force + moment); only when the law has
  /// twisting or rolling moments, otherwise it equals PairForce::torque_j.
  std::vector<std::array<double, 3>> torque_i_;
};

}  // namespace nanopress::dem
