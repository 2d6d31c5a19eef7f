#pragma once
// Numerical stress tests of the material law, shared by the unit tests (small) and by
// `nanopress bench material` (full size, docs/material.md).
#include <cstdint>
#include <string>
#include <vector>

#include "nanopress/constitutive/material.hpp"

namespace nanopress::constitutive {

struct FuzzSettings {
  long increments = 10000;
  int states = 200;               ///< pool of random admissible starting states
  double min_strain = 1e-6;       ///< increment sizes log-uniform in [min, max] (Frobenius norm)
  double max_strain = 0.1;
  double f_tolerance = 1e-9;      ///< |f| after a plastic return
  std::uint64_t seed = 1;
  bool with_tangent = true;
};

struct FuzzReport {
  long increments = 0, elastic = 0, plastic = 0, tension = 0, substepped = 0, failed = 0;
  long non_finite = 0, yield_violations = 0, negative_lambda = 0, rho_plast_decrease_in_compression = 0;
  long compressive_increments = 0;
  long lagged_direction = 0;  ///< plastic returns that needed the lagged-direction fallback
  /// each single-step plastic return with a root is repeated, with the tangent, from a start
  /// near it (the root scaled by 1 + 0.1 u, u uniform in [-1, 1] per unknown: a finite-element
  /// iterate's ReturnStart): how many, how many failed (or a non-finite stress or tangent),
  /// ended off the surface or with lambda < 0, and (secant rule, whose root is unique) ended
  /// elsewhere than the return without a start (relative stress difference above 1e-8)
  long started = 0, started_failed = 0, started_violations = 0, started_elsewhere = 0;
  double max_abs_f = 0.0, min_lambda = 0.0;
  double mean_iterations = 0.0;
  int max_iterations = 0, max_substeps = 1;
  std::vector<std::string> failure_reasons;  ///< first few
  bool ok() const {
    return failed == 0 && non_finite == 0 && yield_violations == 0 && negative_lambda == 0 &&
           rho_plast_decrease_in_compression == 0 && started_failed == 0 && started_violations == 0 &&
           started_elsewhere == 0;
  }
};

/// Random increments from random admissible states (loaded along random diagonal strain paths,
/// partly unloaded, rotated), chaining some results as new starting states (cycles, reversals).
FuzzReport run_fuzz(const NanopowderMaterial& mat, const FuzzSettings& s);

/// One admissible state: a random compressive diagonal path kx, ky in [-0.3, 1] from rho = 0.32
/// loaded to p_z = pz_max, then unloaded by unload_fraction of p_z.
MaterialState random_loaded_state(const NanopowderMaterial& mat, std::uint64_t seed, double pz_max,
                                  double unload_fraction);

struct ConvergencePoint {
  int steps = 0;
  double strain_step = 0.0;  ///< |d eps| per step
  double error = 0.0;        ///< |sigma - sigma_ref| / |sigma_ref|
};
struct ConvergenceReport {
  std::vector<ConvergencePoint> points;
  int reference_steps = 0;
  double order = 0.0;     ///< least-squares slope of log error against log step (finest half)
  double constant = 0.0;  ///< error / strain_step on the finest point
  double cut_difference = 0.0;  ///< equal vs random unequal cuts at the finest N, relative
};

/// Integrates a fixed non-proportional strain path (uniaxial then shear-compression) from a
/// loaded state with N = 1, 2, 4, ... steps against a reference of `reference_steps` steps.
ConvergenceReport convergence_study(const NanopowderMaterial& mat, int max_steps, int reference_steps);

struct TangentCheck {
  long samples = 0, checked = 0, skipped_branch_change = 0, failed = 0;
  long refined_h = 0;  ///< checked samples that met the tolerance only at h = 1e-8 or 1e-9 (a kink within 1e-7)
  double max_relative_error = 0.0;  ///< at the h where each sample was judged
  double tolerance = 1e-5;
};
/// Consistent tangent against central finite differences at random states and increments.
TangentCheck check_tangent(const NanopowderMaterial& mat, long samples, std::uint64_t seed, double tolerance = 1e-5);

}  // namespace nanopress::constitutive
