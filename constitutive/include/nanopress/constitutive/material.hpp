#pragma once
// The nanopowder material law at one material point: what a finite-element code calls at every
// quadrature point. Strain-driven, incremental, implicit (backward Euler) in the invariants
// (p, tau) with the deviator direction kept from the elastic trial (coaxiality, section 6).
//
// Conventions (docs/material.md):
//  * stress tension positive [GPa]; p = -tr(sigma)/3, tau = |dev sigma| (plain norm);
//  * strain increments logarithmic, compression negative; rho_new = rho_old exp(-tr d_eps);
//  * 6-component form = Mandel: (xx, yy, zz, yz, xz, xy), shear components times sqrt(2),
//    for stress and strain alike (a tensorial shear strain eps_yz enters as sqrt(2) eps_yz);
//    the tangent is d sigma_new / d (d_eps) in that form, non-symmetric in general.
// The update never throws: a failed return is reported in UpdateResult so the caller can cut
// its increment.
#include <Eigen/Dense>
#include <memory>
#include <string>

#include "nanopress/constitutive/model_parameters.hpp"
#include "nanopress/constitutive/tensor.hpp"
#include "nanopress/constitutive/yield_surface.hpp"

namespace nanopress::constitutive {

namespace detail {
struct Context;
}

struct MaterialState {
  Eigen::Matrix3d stress = Eigen::Matrix3d::Zero();  ///< tension positive [GPa]
  double density = 0.0;                              ///< relative density rho (solid fraction)
  double density_plast = 0.0;                        ///< rho_plast: the hardening variable
  /// Unit direction (dp, dtau) of the stress path over the last plastic step: sets t and
  /// omega = omega1 - omega2 tau_p of the next one. (1, 0): uniform compression.
  double path_dp = 1.0, path_dtau = 0.0;
  /// Fabric m of reverse loading (ModelParameters::reverse): deviatoric, Mandel, |m| <= 1; zero
  /// for an isotropic compact and whenever the model has no reverse-loading part.
  Vector6 fabric = Vector6::Zero();
  /// The largest tau = |dev sigma| of a forward plastic step (deviator not against the fabric)
  /// [GPa]: the reference of reverse loading with `yield.reverse.reference = loading`.
  double tau_load = 0.0;
  /// Shear hardening (ModelParameters::shear): the offset delta, and the part delta F(rho_c) of
  /// it that density_plast includes (rho_c = density_plast - shear_applied, compaction's own).
  double shear_offset = 0.0, shear_applied = 0.0;
  /// The shear hardening's path memory psi (ShearPathMemory): the strain path's ratio
  /// |dev d eps| / (-tr d eps) remembered over the compaction; 0 at the start, and 0 for good in a
  /// model without the memory.
  double path_ratio = 0.0;
};

struct UpdateResult {
  bool success = true;
  bool plastic = false;             ///< a plastic return on Eq. (14)
  bool tension_cutoff = false;      ///< the state was put on the tension cut-off
  bool extrapolated = false;        ///< rho_plast left the model's valid range (stated extrapolation)
  bool tangent_approximate = false; ///< substepped, and the difference tangent failed: the tangent is that of the last substep
  bool lagged_direction = false;    ///< the fallback flow direction (last step's stress path) was used
  bool angle_search = false;        ///< the implicit return was found by the root search on the path angle
  int iterations = 0;               ///< Newton iterations, all substeps
  int substeps = 1;
  double lambda = 0.0;              ///< plastic multiplier (norm of (e^p, gamma^p) per unit direction)
  double omega = 0.0;               ///< flow weight of the (last) plastic return, Eq. (18)
  double yield_value = 0.0;         ///< f at the end of a plastic return (should be ~0)
  const char* reason = "";          ///< why it failed (static string)
  /// The return's unknowns (p, tau in the return's scale, lambda) where the return ended on a
  /// root in one step (not substepped, not the implicit rule's lagged fallback, not an isotropic
  /// trial, not a failure): a ReturnStart for another update of the same increment.
  bool has_root = false;
  double root[3] = {0.0, 0.0, 0.0};
  /// d root / d strain increment (Mandel, row i = d root[i] / d d_eps) at that root, where the
  /// update also computed the tangent (the same linearisation): with it a ReturnStart for a
  /// nearby increment predicts that increment's root to first order.
  bool has_root_sensitivity = false;
  double root_sensitivity[3][6] = {};
};

/// Where the implicit rule's return starts when the caller knows a root of a nearby update of
/// the same step: the previous iterate of a global Newton at this point. The implicit rule can
/// have several roots at soft states (docs/material.md, "Robustness"); which one the return from
/// the trial finds can change between neighbouring increments, and a finite-element Newton then
/// sees a response that jumps by more than its tolerance under corrections of 1e-7 (the die
/// scene cut 640 times). Started from the root it found before, the return stays on that
/// root while it exists. The secant rule has one root: there the start only saves iterations.
/// With `has_sensitivity` the start is the first-order prediction root + S (d_eps - d_eps_root),
/// S = UpdateResult::root_sensitivity and d_eps_root the increment whose root `root` is: a
/// finite-element Newton's next iterate changes each point's increment by its correction, and
/// the predicted start is then within the square of that change of the new root (bench
/// material's started updates on calibrated_secant.json: 1.50 local Newton iterations instead of
/// 2.37 from the root alone; docs/material.md, "Stress tests and speed").
struct ReturnStart {
  double root[3] = {0.0, 0.0, 0.0};
  bool has_sensitivity = false;
  double sensitivity[3][6] = {};
  double strain_increment[6] = {};  ///< d_eps_root (Mandel)
  /// the start for the increment d_eps: the root, or its prediction where `has_sensitivity`
  void predicted(const Vector6& d_eps, double* x) const;
  /// this update's root (and its sensitivity where the update computed one), for increments near
  /// `d_eps`; false where the update has no root to give (UpdateResult::has_root)
  bool set_from(const UpdateResult& r, const Vector6& d_eps);
};

/// The stress-path direction that sets t and omega = omega1 - omega2 tau_p of a plastic step
/// (Eqs. 18-22; docs/material.md, "Flow direction").
enum class FlowDirection {
  /// the step's own stress increment (the paper's definition, fully implicit). At soft states
  /// (p << K) the return can have several roots and the response jumps between neighbouring
  /// increments: a finite-element solution does not converge under increment refinement.
  implicit,
  /// the secant direction (p, tau) of the state itself, tau_p = tau / p: the proportional-path
  /// value. A function of the state, so the return is a plain non-associated one: unique,
  /// smooth in the increment. Equal to `implicit` where the stress path is straight through the
  /// origin (the DEM processes above ~1 GPa, to 10-20 % in tau_p).
  secant,
};

/// "implicit" or "secant", as the commands' options and the scenes' `Flow direction` name them;
/// throws std::invalid_argument, "<what> '<name>': allowed implicit, secant", otherwise.
FlowDirection parse_flow_direction(const std::string& name, const std::string& what);

struct UpdateOptions {
  FlowDirection flow_direction = FlowDirection::implicit;
  int max_iterations = 40;
  /// Substeps are tried as 2, 4, ... up to this. 256: on the steep cap at low density with a
  /// reversed fabric (rho_plast 0.36-0.39, k = 20) increments of 5-9 % needed 128-256 (fuzz).
  int max_substeps = 256;
  double tolerance = 1e-11;     ///< on the scaled local residuals and on f
  /// Shear hardening with `reverse.reference = loading`: the return's evaluations
  /// take h at its linear prediction where h's solve is that close, and correct the residual
  /// to first order (material.cpp, kHCondenseBelow; the same results to the tolerance, 2-6 % more
  /// off-path updates per second). false: h solved to rounding at every evaluation.
  bool condense_reverse_h = true;
};

class NanopowderMaterial {
 public:
  explicit NanopowderMaterial(const ModelParameters& parameters, UpdateOptions options = {});

  /// One strain increment from `old`; writes `updated` and, if `tangent` is not null,
  /// d sigma_new / d d_eps (Mandel).
  UpdateResult update(const MaterialState& old, const Eigen::Matrix3d& strain_increment, MaterialState& updated,
                      Matrix6* tangent, const ReturnStart* start = nullptr) const;
  UpdateResult update(const MaterialState& old, const Vector6& strain_increment_mandel, MaterialState& updated,
                      Matrix6* tangent, const ReturnStart* start = nullptr) const;

  /// Isotropic state at `density` under pressure p >= 0 (default stress free). rho_plast is
  /// the density with the elastic part of the pressure removed; if p exceeds p_a there the
  /// state is put on the apex (rho_plast raised until p_a = p).
  MaterialState initial_state(double density, double pressure_GPa = 0.0) const;
  /// Empty, or a warning for a fill whose stress-free rho_plast lies so far below the p_a table
  /// that p_a there is more than a decade under the table's first value: its first yield and
  /// early hardening are then the floored extrapolation (ApexTable::kBelowTableFloor), not the
  /// calibration. `where` names the setting.
  std::string fill_warning(double density, const std::string& where) const;

  /// f of the squared form at the state (<= 0 admissible, ignoring the tension cut-off).
  double yield_function(const MaterialState& s) const;
  /// The same with the reverse-loading history (fabric, tau_load) of another state. A plastic
  /// return holds f = 0 with the history of the start of its step; the history is updated after
  /// the return (explicitly) and only moves the fabric towards q n (n the stress's deviator
  /// direction, q <= 1) and raises tau_load, neither of which lowers h(n) (the section's
  /// g(s, m) = |s - a m| + a |m| is convex in m and in a): with the new history the state lies on
  /// or inside the surface.
  double yield_function(const MaterialState& s, const MaterialState& history) const;
  /// h at full reversal for a state at (p, rho_plast) with tau_load: the model's ratio, or with
  /// `yield.reverse.reference = loading` ratio x tau_load / tau_f(p) clamped to [0.02, 1].
  double reverse_ratio(double p, double rho_plast, double tau_load) const {
    return reverse_ratio(p, surface_.at(rho_plast), tau_load);
  }
  /// ... with the surface at rho_plast already evaluated
  double reverse_ratio(double p, const YieldPoint& surface_at_rho_plast, double tau_load) const;

  /// The factor g(s) of `elastic.unloading` by which the moduli of an increment from `s` are
  /// scaled (1 on the surface and without the softening).
  double unloading_factor(const MaterialState& s) const;

  const ModelParameters& parameters() const { return params_; }
  const UpdateOptions& options() const { return options_; }
  const YieldSurface& surface() const { return surface_; }

 private:
  /// the level ratio s of the softening at state `s` (YieldPoint of its rho_plast); its stress
  /// `sigma` (Mandel) with p and tau where the caller has them
  double unloading_level(const MaterialState& s, const YieldPoint& y) const;
  double unloading_level(const Vector6& sigma, double p, double tau, const Vector6& fabric, const YieldPoint& y) const;
  UpdateResult single_step(const MaterialState& old, const Vector6& de, MaterialState& out, Matrix6* D,
                           const ReturnStart* start = nullptr) const;

  ModelParameters params_;
  YieldSurface surface_;
  UpdateOptions options_;
  /// The return's context of this model, built once (its flow cone costs square roots and
  /// divisions); each update copies it and points it at this object's surface.
  std::shared_ptr<const detail::Context> context_;
};

}  // namespace nanopress::constitutive
