#pragma once
// A periodic packing: particles, cell, neighbour list and force field, evaluated together.
#include "nanopress/dem/force_field.hpp"
#include "nanopress/dem/neighbor_list.hpp"
#include "nanopress/dem/particles.hpp"
#include "nanopress/dem/periodic_cell.hpp"

namespace nanopress::dem {

class System {
 public:
  System(const Material& m, double skin) : field_(m), skin_(skin) {}

  Particles particles;
  PeriodicCell cell;
  NeighborList list;

  const Material& material() const { return field_.material(); }
  ForceField& field() { return field_; }
  const ForceField& field() const { return field_; }
  double skin() const { return skin_; }
  std::size_t size() const { return particles.size(); }
  double density() const;  ///< solid fraction rho = (pi/6) N d^3 / V

  /// Rebuilds the list if needed, then evaluates forces, torques and stress.
  EvaluationSummary evaluate();
  /// The same after a move whose displacements the caller has checked itself against
  /// list.displacement_limit() (the relaxation does it inside its update loop): rebuilds only
  /// if `moved_too_far`. `after_gather` as in ForceField::evaluate.
  EvaluationSummary evaluate_checked(bool moved_too_far, const ForceField::GatheredChunk& after_gather = {});
  void rebuild_list() { list.build(particles, cell, field_.cutoff(), skin_); }
  /// Diagonal affine step of cell and coordinates (reduced coordinates do not change).
  void deform(const Vec3& d_eps) { cell.deform(d_eps); }

 private:
  ForceField field_;
  double skin_;
};

struct RelaxationSettings {
  // 3e-4 with the strain step of 1e-3 (2e-3 above rho = 0.5): the cheapest protocol measured
  // within the paper's 0.3 % of a tight reference at N = 4000 (docs/performance.md); the paper's
  // own is 1e-4 with 5e-4
  double force_tolerance = 3e-4;   ///< mean |F_i| / mean contact f_e
  double torque_tolerance = 3e-4;  ///< mean |T_i| / (mean contact f_e * R)
  long max_iterations = 200000;
  // FIRE 2.0 (Guenole et al. 2020) on all six degrees of freedom, time in units of sqrt(m/k_max)
  double dt_start = 0.1;
  double dt_max = 0.5;
  double dt_min = 0.002;
  int n_delay = 5;
  double f_inc = 1.1, f_dec = 0.5, alpha_start = 0.1, f_alpha = 0.99;
  /// Rotational inertia I = factor m R^2 (mass scaling; 0.4 is a solid sphere). Equilibria do not
  /// depend on it; the relaxation speed does.
  double rotational_inertia = 1.0;
  /// Mass scaling per particle: `none` gives every particle m and I = rotational_inertia m R^2
  /// (time in sqrt(m/k_max)); `jacobi` sets each particle's mass to the sum of its contact
  /// stiffnesses and its inertia to the rotational sum (the diagonal of the stiffness matrix),
  /// so every particle has about the same natural frequency (time in units of 1/that frequency).
  enum class Preconditioner { none, jacobi } preconditioner = Preconditioner::none;
  /// Iterations between refreshes of the Jacobi masses (new contacts, new overlaps).
  int preconditioner_interval = 50;
};

struct RelaxationResult {
  long iterations = 0;
  double force_residual = 0, torque_residual = 0;
  bool converged = false;
  EvaluationSummary summary;  ///< at the relaxed state
};

/// Relaxes forces and torques to static equilibrium at fixed cell with FIRE, starting from the
/// evaluated state `current` (e.g. the elastic probe) and velocities zero.
RelaxationResult relax(System& sys, const RelaxationSettings& settings, const EvaluationSummary& current);

}  // namespace nanopress::dem
