#pragma once
// Quasi-static compaction of a periodic cell along a process "kx;ky" (section 2): each step is an
// affine deformation of cell and coordinates, the elastic probe (stress before relaxation), a
// relaxation to static equilibrium and the equilibrium stress. Load until p_z >= p_max, then
// unload with the opposite increments until p_z <= 0.
#include <chrono>
#include <stdexcept>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "nanopress/dem/curve.hpp"
#include "nanopress/dem/process.hpp"
#include "nanopress/dem/stress.hpp"
#include "nanopress/dem/structure_analysis.hpp"
#include "nanopress/dem/system.hpp"

namespace nanopress::dem {

struct CompactionSettings {
  Process process;
  std::size_t particles = 4000;
  std::uint64_t seed = 1;
  double initial_density = 0.24;
  double p_max = 5.0;            ///< [GPa], on p_z
  double strain_step = 1e-3;     ///< |d eps_zz| per step (paper: 5e-4; see RelaxationSettings)
  /// Steps that start at a density >= dense_density are dense_step_factor times longer: the
  /// step's error shows at low density (0.1 GPa), not above rho = 0.5 (docs/performance.md).
  double dense_step_factor = 2.0;
  double dense_density = 0.5;
  /// Steps that start below dilute_density are dilute_step_factor times longer (1: off). The
  /// tenuous network below rho ~ 0.35 costs about half the iterations of a run
  /// (docs/performance.md measures what a longer step there does to the error at 0.1 GPa).
  double dilute_step_factor = 1.0;
  double dilute_density = 0.35;
  bool unload = true;
  /// Shorten the last step of loading and of unloading so that p_z passes p_max and 0 by a
  /// little instead of by up to one step: with the step of 0.002 the overshoot biased the
  /// unloaded density by up to +0.37 density points on "1;1" (docs/performance.md). The shortened
  /// step is 110 % of the strain to the target at the last step's slope dp_z/d eps_zz; a branch
  /// still ends at the first step past its target, so every consumer's rule (loading ends at
  /// p_z >= p_max, unloading at p_z <= 0) holds.
  bool land_on_ends = true;
  long max_steps = 200000;       ///< safety stop for the whole run
  double aggregation_step = 0.5; ///< random-walk step of the aggregation [d_g]
  double skin = 0.5;             ///< Verlet skin [nm]
  Material material;
  RelaxationSettings relaxation;
  /// FIRE's largest time step for the relaxation of the aggregated cluster [sqrt(m/k_max)]: the
  /// touching-only tree oscillates at the default (measured: 87753 iterations at 0.5, 10165 at
  /// 0.3 for N = 1000; docs/dem.md section 7).
  double initial_dt_max = 0.3;

  /// Throws std::invalid_argument naming the key and its allowed range.
  void validate() const;
};

/// Driver state besides the particles: what a resume needs to continue exactly.
struct CompactionState {
  long step = 0;
  int phase = 0;          ///< 0 load, 1 unload, 2 finished
  Vec3 initial_length{};  ///< cell edges after the initial relaxation [nm]
  StressInvariants last;  ///< equilibrium invariants of the last step
  StructureReport initial_structure;
  long aggregation_moves = 0;
  double elapsed_seconds = 0;
};

/// Thrown when a force, torque or stress becomes non-finite; the run's state is left as it was
/// at that moment so the caller can write it for inspection.
struct NonFiniteState : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class CompactionRun {
 public:
  explicit CompactionRun(const CompactionSettings& s);

  /// Builds the initial cluster and relaxes it (row 0 of the curve).
  void initialize();
  /// One strain step; false once the run has finished.
  bool advance();
  bool finished() const { return state_.phase == 2; }

  const CompactionSettings& settings() const { return settings_; }
  const std::vector<CurveRow>& curve() const { return curve_; }
  const CompactionState& state() const { return state_; }
  System& system() { return *system_; }
  const System& system() const { return *system_; }

  /// Restores a run written by a checkpoint (curve, state, positions, contact histories).
  void restore(const CompactionState& st, std::vector<CurveRow> curve, const Vec3& cell_length,
               Particles particles, NeighborList saved_contacts);

 private:
  /// |d eps_zz| of the next step: strain_step (times dense_step_factor above dense_density), or
  /// less at the end of a branch (land_on_ends).
  double step_length() const;
  CurveRow record(const EvaluationSummary& eq, long iterations, double res_f, double res_t) const;

  CompactionSettings settings_;
  std::unique_ptr<System> system_;
  CompactionState state_;
  std::vector<CurveRow> curve_;
};

}  // namespace nanopress::dem
