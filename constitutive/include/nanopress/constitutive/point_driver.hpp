#pragma once
// Material point driver in the spirit of MFront's MTest: diagonal strain paths (the DEM
// processes), stress paths (isostatic, constant stress ratio) and mixed control (lateral stress
// held, axial strain driven), loading to p_max on p_z and unloading. Rows carry the column
// names of the DEM curves (architecture.md).
#include <string>
#include <vector>

#include "nanopress/constitutive/material.hpp"

namespace nanopress::constitutive {

struct PointProcess {
  double kappa_x = 1.0, kappa_y = 1.0;
  /// Parses "kx:ky", "kx;ky" or "kx,ky" with the DEM's rules (kx, ky <= 1, kx + ky > -1).
  static PointProcess parse(const std::string& text);
  std::string name() const;
};

enum class PointControl {
  strain,        ///< d eps = d eps_zz (kx, ky, 1), |d eps_zz| = strain_step
  stress_ratio,  ///< p_x = p_y = ratio p_z, p_z in equal steps (ratio 1: isostatic)
  mixed,         ///< isostatic to p = lateral_GPa (stress_steps steps), then p_x = p_y held, eps_zz driven by strain_step
};

struct PointSettings {
  PointControl control = PointControl::strain;
  PointProcess process;
  double stress_ratio = 1.0;
  double lateral_GPa = 0.0;
  double p_max = 5.0;           ///< load until p_z reaches this [GPa]
  double strain_step = 0.0005;  ///< |d eps_zz| per step (strain and mixed control)
  int stress_steps = 200;       ///< steps to p_max (stress-ratio control)
  double density0 = 0.24;       ///< initial relative density, stress free
  bool unload = true;
  /// Strain control: shorten the last step of each branch to 110 % of the strain that reaches
  /// p_max (or 0) at the last step's slope, as the DEM driver does (`dem run --overshoot-ends`
  /// switches it off there, `point --overshoot-ends` here), so that the unloaded state is not up
  /// to one step past p_z = 0.
  bool land_on_ends = true;
  /// Strain control with `elastic.unloading`: a step that starts inside the surface (softening
  /// factor g < 1) is integrated in this many equal material increments, each with the g of its
  /// own start; the rows stay one per step. The material takes g at the start of an increment
  /// (first order), and near the end of an unloading, where g falls to g0 with slope m s^(m-1),
  /// that error dominates: the calibrated model's "1;1" ends 0.0012 denser at the default step
  /// with 1 (0.6133 against 0.6121; docs/material.md, "Against the DEM"). A fixed count, not one chosen from the change
  /// of g, so that the result stays smooth in the model's parameters (the calibration's
  /// golden-section searches run on it; an adaptive count made the misfit jagged at 1e-5).
  int softening_substeps = 16;
  long max_steps = 1000000;
};

struct PointRow {
  long step = 0;
  int phase = 0;  ///< 0 load, 1 unload
  double eps_xx = 0, eps_yy = 0, eps_zz = 0;
  double density = 0, p_x = 0, p_y = 0, p_z = 0, p = 0, tau = 0;
  double density_plast = 0, omega = 0;
  int plastic = 0, iterations = 0;
};

/// Runs the path; throws std::runtime_error with the step and the reason if the material
/// fails (after its own sub-stepping) or a stress-controlled step does not converge.
/// `final_state`, if given, receives the state after the last step. Mixed control consolidates
/// isostatically to p = lateral_GPa first (stress_steps steps, loading rows), then drives eps_zz.
/// A stress-controlled path that reaches a limit state of the material (stress ratio control: no
/// state carries the imposed stresses; mixed control: a critical state, p_z not rising over 200
/// steps, or the density fallen below density0 on the dilatant side) ends there with the rows so
/// far, and `stop_note`, if given, says so.
std::vector<PointRow> run_point(const NanopowderMaterial& mat, const PointSettings& s,
                                MaterialState* final_state = nullptr, std::string* stop_note = nullptr);

/// The unloading branch of the strain path of `s` from `at_pmax`, the state where its loading
/// stopped (total strain `eps_at_pmax`): what run_point does after p_max, for a caller that
/// unloads one loading with several materials (the reverse-loading fit). The first row is the
/// start state (phase 0).
std::vector<PointRow> run_point_unloading(const NanopowderMaterial& mat, const PointSettings& s,
                                          const MaterialState& at_pmax, const Eigen::Vector3d& eps_at_pmax);

/// CSV with the DEM column names first, then density_plast, plastic, omega, iterations.
void write_point_csv(const std::string& path, const std::vector<PointRow>& rows);

}  // namespace nanopress::constitutive
