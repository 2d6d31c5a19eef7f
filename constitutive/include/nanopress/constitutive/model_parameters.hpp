#pragma once
// The calibrated material: every coefficient of the continuum model and where it came from.
// Read from a JSON model file (docs/material.md, "Model file"); validated on reading so that
// the stress update never meets an inadmissible parameter.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace nanopress::constitutive {

enum class ElasticLaw {
  k_rho_eq15,  ///< d eps^e_ii = -d p_i / (3 K(rho)): Hooke with nu = 0 (the calibration split)
  nu_rho,      ///< Hooke with K(rho) and a Poisson ratio nu(rho) = nu0 + nu1 rho
};

struct ElasticParameters {
  ElasticLaw law = ElasticLaw::k_rho_eq15;
  double k1_GPa = 10.987, k2_GPa = 0.638, k3 = 5.744;  ///< K(rho) = k1 rho + k2 rho exp(k3 rho), Eq. (12)
  double nu0 = 0.0, nu1 = 0.0;                          ///< nu(rho) for ElasticLaw::nu_rho
  /// Softening inside the yield surface (`elastic.unloading` of the model file): both moduli
  /// scaled by g(s) = g0 + (1 - g0) s^m, s = YieldSurface::level_ratio of the stress at the start
  /// of the increment (1 on the surface, so loading keeps the probe moduli the split was made
  /// with; 0 at zero stress). It stands for what the elastic probe cannot see: the non-affine
  /// relaxation that makes the DEM's relaxed unloading several times softer than the probe near
  /// p = 0. g0 = 1 switches it off (the paper's model).
  double unload_g0 = 1.0, unload_m = 1.0;
  /// What s measures (`elastic.unloading.level`): `stress`, the level ratio of (p, tau); or
  /// `forward`, that of (p, tau_f), tau_f >= 0 the part of the deviator along the reverse-loading
  /// fabric (the direction the compact was pressed in; tau_f = tau without a fabric). Both give
  /// s = 1 on the forward surface and agree on "1:1". With `stress` a sheared unloading that ends
  /// with a small reversed deviator at p_z = 0 keeps s near 0.1 and g near 0.6 (m = 0.23), and
  /// springs back less than the DEM (docs/material.md).
  enum class UnloadLevel { stress, forward } unload_level = UnloadLevel::stress;
  bool unload_softening() const { return unload_g0 < 1.0; }
};

struct LinearLaw {
  double c0 = 0.0, c1 = 0.0;  ///< value = c0 + c1 rho_plast
  double at(double rho_plast) const { return c0 + c1 * rho_plast; }
};

struct YieldParameters {
  std::vector<double> rho_plast;  ///< table abscissae, strictly increasing
  std::vector<double> p_a_GPa;    ///< apex pressure p_a(rho_plast), strictly increasing, > 0
  LinearLaw tau1{2.40, -3.62}, tau2{0.51, -0.42};  ///< Eq. (14) coefficients
  double rho_plast_min = 0.0, rho_plast_max = 0.0;  ///< valid range of the calibration
  /// Apex steepness k(rho_plast) = exp(c0 + c1 rho_plast) (`yield.apex_steepness`, optional; not
  /// in the paper): Eq. (14)'s 1 - x becomes phi(x; k) = (1 - x) E(k (x - 1)) / E(-k),
  /// E(z) = (e^z - 1)/z, a cap at the apex for large k (the DEM's low-density iso-levels) and
  /// Eq. (14) for k -> 0. Frozen at the ends of the range like tau1, tau2. Absent: k = 0.
  bool has_apex_steepness = false;
  LinearLaw ln_apex_steepness;
  double apex_steepness(double rho_plast_clamped) const {
    return has_apex_steepness ? std::exp(ln_apex_steepness.at(rho_plast_clamped)) : 0.0;
  }
};

struct FlowParameters {
  double omega1 = 0.9, omega2 = 1.0;  ///< omega = omega1 - omega2 tau_p, Eq. (22)
  double omega_min = 0.0, omega_max = 1.0;  ///< clamp
  /// the rule the coefficients were fitted for (`flow.tau_p_definition`): false,
  /// "implicit_step_angle", tau_p = dtau/dp of the step (the paper's); true, "secant_state",
  /// tau_p = tau/p of the state (`calibrate --flow-direction secant`). `nanopress point` runs the
  /// model's own rule unless told otherwise.
  bool fitted_for_secant = false;
};

struct TensionParameters {
  /// p_cut = fraction * p_tip, p_tip = -tau1 p_a / tau2 < 0 the point where Eq. (14) closes on the
  /// tension side; 0 = no tension at all, must be < 1 so that the cut-off lies inside (14).
  double cutoff_fraction_of_tip = 0.5;
};

/// Reverse loading (`yield.reverse` of the model file; docs/material.md, "Reverse loading"): a
/// compact pressed along a deviatoric direction yields early when the deviator turns against it
/// (the DEM's "0;0" unloading: the lateral stress overtakes p_z and is limited at a fraction of
/// the forward surface). The state carries a fabric m, a deviatoric Mandel vector with |m| <= 1
/// that follows the unit deviator direction of the stress over a plastic compaction ln rho_plast
/// of `memory_strain` (weighted by min(1, tau / (1e-4 p)) where p > 0: a nearly isotropic
/// compaction makes a weak fabric, material.cpp); Eq. (14) holds for tau / h(n : m) instead of tau, h the distance along
/// the deviator direction n to a circle through 1 along m and 1 - (1 - ratio)|m| against it.
/// Loading along the fabric and isotropic states (m = 0) are untouched, so the calibration of
/// Eq. (14) stands. ratio = 1 switches it off (the paper's model).
///
/// `reference` (`yield.reverse.reference`) says what the reversed strength is a fraction of:
/// `surface`, the forward surface at the current pressure (h = ratio at c = -1); or `loading`,
/// tau_load, the largest deviator of a forward plastic step (MaterialState::tau_load): h at full
/// reversal is then ratio x tau_load / sqrt(tau_f(p)^2 + (ratio x tau_load)^2), at least 0.02,
/// the smooth minimum of ratio x tau_load and the forward surface tau_f at the return's own
/// pressure (NanopowderMaterial::reverse_ratio, Context::h_of_p). The DEM's
/// reversed deviator saturates at about a third of the deviator at the end of loading on every
/// sheared process, from 0.75:1 (0.23 -> 0.06 GPa) to "0;0" (1.14 -> 0.42 GPa), while tau_f(p)
/// grows as p falls away from the apex (docs/material.md, "Reverse loading").
struct ReverseParameters {
  double ratio = 1.0;           ///< h at full reversal (c = -1), in (0, 1]; with `loading` the fraction of tau_load
  double memory_strain = 0.05;  ///< plastic compaction ln(rho_plast) over which m follows n
  enum class Reference { surface, loading } reference = Reference::surface;
  bool active() const { return ratio < 1.0; }
};

/// The path memory of the shear hardening (`yield.shear_hardening.path`, optional; not in the
/// paper; session 33). At equal density the loose powder's hardening by shear depends on its
/// strain path beyond what the return's own plastic shear carries: the joint refinement made
/// path-dependent per process wins back most of the loading rows it misses (docs/material.md,
/// "Shear hardening's path memory"). The state carries psi (MaterialState::path_ratio), a memory
/// of the strain path's ratio |dev d eps| / (-tr d eps), and the offset grows and recovers at
///     eta exp(eta_ratio_slope (psi - reference_ratio) + eta_lode_slope l),
///     recovery_density exp(recovery_ratio_slope (psi - reference_ratio)),
/// l the Lode parameter of the fabric's direction (-1 on the compression meridian, +1 on the
/// extension one; 0 without a fabric). Both are taken from the old state, fixed over an
/// increment (the return and its tangent keep their form; psi is updated after it).
struct ShearPathMemory {
  bool present = false;             ///< the model file has the block (in force where eta > 0)
  double eta_ratio_slope = 0.0;     ///< d ln eta / d psi
  double eta_lode_slope = 0.0;      ///< d ln eta / d l
  double recovery_ratio_slope = 0.0;  ///< d ln recovery_density / d psi
  double reference_ratio = 0.5;     ///< psi at which eta and recovery_density are the file's
  /// compaction -tr d eps over which psi forgets its past (1/e): psi <- psi + (1 - e^{-dv / m})
  /// (r - psi), the same however a path of one ratio is cut into increments
  double memory_strain = 0.02;
  double ratio_max = 1.5;           ///< r is clamped to [0, ratio_max] (data/dem spans 0 ... 1.38)
  /// The factors of eta and of recovery_density at psi and the Lode parameter l.
  void factors(double psi, double l, double& eta_factor, double& recovery_factor) const {
    const double u = psi - reference_ratio;
    eta_factor = std::exp(eta_ratio_slope * u + eta_lode_slope * l);
    recovery_factor = std::exp(recovery_ratio_slope * u);
  }
  /// their extremes over psi in [0, ratio_max] and l in [-1, 1]: at the corners (the exponents
  /// are linear in both)
  double eta_factor_max() const { return corner_factor(true); }
  double recovery_factor_min() const { return corner_factor(false); }

 private:
  double corner_factor(bool eta_max) const {
    double best = eta_max ? 0.0 : std::numeric_limits<double>::infinity();
    for (double psi : {0.0, ratio_max})
      for (double l : {-1.0, 1.0}) {
        double e, r;
        factors(psi, l, e, r);
        best = eta_max ? std::max(best, e) : std::min(best, r);
      }
    return best;
  }
};

/// Hardening by plastic shear (`yield.shear_hardening`, optional; not in the paper). At equal
/// density the DEM's sheared processes below rho ~ 0.48 sit at 1.1-1.7 x the pressure of "1;1"
/// (docs/material.md, "Shear hardening"), which no surface with its apex at p_a(rho_plast)
/// holds: the powder hardens by plastic shear as well as by compaction. The hardening variable
/// becomes
///     rho_plast = rho_c + delta F(rho_c),
/// rho_c the compaction's own (Eq. 13's rho_new e^p summed), delta an offset that grows with the
/// return's plastic shear gamma^p = max(tau_tr - tau, 0) / 2G (in the scaled variables of
/// reverse loading) beyond `threshold` per unit compaction, and saturates at C,
///     d delta = eta (1 - delta / C) (d gamma^p - threshold d rho_c)+,
/// recovers exponentially with plastic compaction over recovery_density, and F is a smoothstep
/// from 1 below fade[0] to 0 above fade[1]: a sheared compact yields like a denser isotropic one
/// at low density and like the paper's above the fade. All of it runs inside the return (as a
/// function of the return's own p and tau; local_problem.hpp), so the state it puts on its
/// surface is on the new state's surface. C is not free: max(C / recovery, eta threshold) + 1.5 C
/// / fade width = 1/2 keeps d rho_plast / d rho_c >= 1/2, so that compaction never shrinks the
/// surface (where it could, fuzz states ended outside their own surface; docs/material.md).
struct ShearHardening {
  double eta = 0.0;                 ///< offset per unit plastic shear strain at delta = 0 (0: off)
  double threshold = 0.0;           ///< plastic shear per unit compaction (in rho_c) that does not harden
  double recovery_density = 0.12;   ///< plastic compaction (in rho_c) over which delta recovers (1/e)
  double fade_start = 0.44, fade_end = 0.60;  ///< rho_c where the applied offset fades out
  /// the least d rho_plast / d rho_c that the saturation C leaves (compaction always hardens):
  /// 0.5 in files without the key (session 17's bound), calibrate's 0.2 since session 19
  double hardening_floor = 0.5;
  ShearPathMemory path;
  bool active() const { return eta > 0.0; }
  /// the path memory is tracked and used (a `path` block in a model with shear hardening)
  bool path_in_force() const { return path.present && active(); }
  /// the saturation C of delta (above): recovery, fade and threshold growth together take at most
  /// 1 - hardening_floor of d rho_plast / d rho_c; eta threshold <= 0.4 < 1 - floor (validate).
  /// With a path memory, at the largest eta and the least recovery density it can set: C is
  /// the model's constant, and the bound holds on every path.
  double saturation() const {
    const double w = fade_end - fade_start, q = 1.0 - hardening_floor;
    const double e = path_in_force() ? eta * path.eta_factor_max() : eta;
    const double r = path_in_force() ? recovery_density * path.recovery_factor_min() : recovery_density;
    return std::min(q / (1.0 / r + 1.5 / w), (q - e * threshold) * w / 1.5);
  }
  /// F and dF/drho_c
  void fade(double rho_c, double& F, double& dF) const {
    const double w = fade_end - fade_start, u = (rho_c - fade_start) / w;
    if (u <= 0.0) F = 1.0, dF = 0.0;
    else if (u >= 1.0) F = 0.0, dF = 0.0;
    else F = 1.0 - u * u * (3.0 - 2.0 * u), dF = -6.0 * u * (1.0 - u) / w;
  }
};

struct ModelParameters {
  ElasticParameters elastic;
  YieldParameters yield;
  ReverseParameters reverse;
  ShearHardening shear;
  FlowParameters flow;
  TensionParameters tension;
  std::string source;  ///< provenance.source
  std::string notes;   ///< provenance.notes
  std::string file;    ///< where it was read from (for messages)

  /// Throws std::invalid_argument naming the key and the allowed range.
  void validate() const;
};

/// Reads and validates a model file. Errors name the file, the key and the allowed range.
ModelParameters read_model_file(const std::string& path);
/// Same from JSON text; `name` is used in messages in place of a file name.
ModelParameters parse_model_json(const std::string& text, const std::string& name);

}  // namespace nanopress::constitutive
