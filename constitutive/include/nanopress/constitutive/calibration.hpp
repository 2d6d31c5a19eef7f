#pragma once
// `nanopress calibrate`: the continuum model of sections 4-6 from averaged DEM point tests.
// calibrate() is the paper's analysis on one set of averaged curves; bootstrap() repeats it on
// realizations resampled per process to put an interval on every coefficient.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "nanopress/constitutive/calibration_data.hpp"
#include "nanopress/constitutive/calibration_formulas.hpp"
#include "nanopress/constitutive/material.hpp"
#include "nanopress/constitutive/model_parameters.hpp"

namespace nanopress::constitutive::calibration {

struct Settings {
  std::vector<double> levels = {0.55, 0.58, 0.60, 0.61, 0.617, 0.622, 0.627};  ///< rho_plast iso-lines (Fig. 7)
  AverageSettings average;
  double rho_inf_p_min_GPa = 1.0;   ///< rows with p_z >= this enter rho_plast = rho_inf - k_rho / sqrt(p_max)
  double slope_window = 0.01;       ///< half-width in density of the local fits that give path directions
  double k_fit_rho_min = 0.0;       ///< probe rows with density >= this enter Eq. (12)
  /// nodes of the p_a(rho_plast) table from the lowest 1:1 row at or above p =
  /// pa_node_reference_GPa (or pa_p_min_GPa, the higher) to the top of the 1:1 curve, equally
  /// spaced in ln p; below, the same spacing goes on down to pa_p_min_GPa, so that the nodes
  /// above do not move with pa_p_min_GPa (the table of sessions <= 19 is the part above)
  int pa_nodes = 40;
  double pa_node_reference_GPa = 1e-3;
  double omega_min_angle_deg = 3.0; ///< points where n and t are closer than this leave Eq. (22) out
  /// Eq. (22) from the levels at and above this (the paper's Fig. 7 levels start at 0.55). Below,
  /// on the cap of the steep apex, the DEM's plastic strain rate lies beyond t (omega > 1, which
  /// the clamp cannot follow) and rises with tau_p, the opposite of the trend above.
  double omega_level_min = 0.55;
  double omega2_min = 0.05;  ///< lower bound of omega2 in Eq. (22) (the material needs omega2 > 0)
  /// elastic.unloading.level of the calibrated model (model_parameters.hpp); the reverse-loading
  /// fit runs with it. `forward` since session 8: on data/dem 5 of the 13 sheared unloadings end
  /// within 2 SEM (1 with `stress`), the largest miss 0.0067 (0.0084), loading unchanged.
  ElasticParameters::UnloadLevel unload_level = ElasticParameters::UnloadLevel::forward;
  double pa_bandwidth = 0.03;       ///< Gaussian smoothing half-width of rho_plast(ln p) for p_a [in ln p]
  /// lowest p of the 1:1 curve that enters the p_a table. The DEM fill is at p < 0 (adhesion,
  /// -35 kPa on data/dem); from 10 kPa the table follows the DEM's 1:1 curve, where the earlier
  /// 1 MPa left rho 0.25-0.31 to the table's ln p_a extrapolation (session 20: the DEM's loading
  /// rows met within 2 SEM, 0.25-0.30, 20 -> 61 %; every process, 60 -> 66 %; docs/material.md)
  double pa_p_min_GPa = 1e-5;
  bool unloading_softening = true;  ///< fit elastic.unloading (g0, m) to the relaxed 1:1 unloading
  bool reverse_loading = true;      ///< fit yield.reverse (ratio, memory strain) to the sheared unloadings
  /// yield.reverse.reference of that fit. On data/dem `loading` (the default since session 12)
  /// ends the 14 processes' unloadings (point driver, implicit rule, d eps 0.0005) at RMS 0.0018
  /// from the DEM's densities, largest miss 0.0041, 5 within 2 SEM; `surface` at RMS 0.0027,
  /// largest 0.0056, 3 within 2 SEM (session 12; docs/material.md, "Against the DEM").
  ReverseParameters::Reference reverse_reference = ReverseParameters::Reference::loading;
  bool apex_steepness = true;       ///< fit yield.apex_steepness k(rho_plast) with the laws (false: Eq. 14)
  /// |d eps_zz| of the point runs of that fit: the point driver's default, at which the
  /// comparisons with the DEM run. A sheared unloaded density moves by up to 0.001 between the
  /// steps 0.001 and 0.0005 (the loose start's first-order error carries through), as much as
  /// its 2 SEM: fitted at 0.001 and compared at 0.0005, session 20's model kept 8 of 14 unloaded
  /// densities within 2 SEM, fitted at 0.0005 10 (`calibrate --bootstrap 0` on data/dem 21.9 s
  /// instead of 18.2 s).
  double reverse_strain_step = 0.0005;
  /// weight of the unloaded densities in that fit's loss (the rest on the unloading rows):
  /// loss = (1 - w) mean over rows + w mean over processes of ln(1 + (d / 2 SEM)^2), d the rho
  /// error (ReverseFit). Under least squares (sessions 16-19): on data/dem 0.5 ended the 14
  /// processes at RMS 0.0018, 5 within 2 SEM, the sheared branches at 0.207 GPa RMS in p_z;
  /// 0.75 at 0.0011, 9 within, 0.219 GPa; 1.0 at 0.0010, 8 within, 0.227 GPa (session 16);
  /// with shear hardening (session 17) 0.75 at 0.0012, 7 within; 0.9 at 0.0011, 10 within,
  /// 0.210 GPa; 1.0 at 0.0010, 9 within: 0.9 since.
  double reverse_end_weight = 0.9;
  /// the flow direction the model is fitted for: every point run of the fit (shear hardening,
  /// reverse loading, joint refinement, the report's section 5) integrates the material with it,
  /// and Eq. (21)'s omega column takes t and tau_p as that rule does (implicit: the path's (dp,
  /// dtau); secant: the state's (p, tau), tau_p = tau / p). The model file records it
  /// (flow.tau_p_definition). The pressing scenes run the secant rule (docs/fem.md).
  FlowDirection flow_direction = FlowDirection::implicit;
  /// fit yield.shear_hardening (eta) to the loading of the sheared processes (ShearFit)
  bool shear_hardening = true;
  /// its recovery density, fade and hardening floor, held (ModelParameters::ShearHardening). With
  /// the floor 0.5 of session 17 the saturation C bound the offset wherever the fade was narrow
  /// (eta then made no difference); the floor 0.2 lets C reach 0.074 here. On data/dem, each a
  /// full calibrate (docs/material.md, "Against the DEM"): the DEM's loading rows met within 2
  /// SEM, mean over the processes, 50 % with 0.12 / [0.44, 0.60] / 0.5 (session 17), 60 % with
  /// 0.3 / [0.34, 0.54] / 0.2, 60 % with 0.5 / [0.30, 0.54], 53 % with 0.2 / [0.30, 0.54]
  double shear_recovery_density = 0.3;
  double shear_fade_start = 0.34, shear_fade_end = 0.54;
  double shear_hardening_floor = 0.2;  ///< ShearHardening::hardening_floor of the fitted model
  double shear_fit_pz_max_GPa = 1.0;  ///< the DEM's loading rows up to this p_z enter the fit
  /// the thresholds tried (ShearHardening::threshold), eta fitted for each
  std::vector<double> shear_thresholds = {0.0, 0.5, 1.0, 1.5, 2.0, 3.0};
  double shear_strain_step = 0.001;   ///< |d eps_zz| of its point runs
  /// Joint refinement (RefineFit): Nelder-Mead evaluations of its loss, 0 = off. Each runs every
  /// sheared process at refine_strain_step, loading and unloading (65 ms on data/dem, 2 threads).
  /// `nanopress calibrate` sets 1000.
  int refine_evaluations = 0;
  double refine_strain_step = 0.001;
  double refine_unload_weight = 20.0;  ///< of each unloaded density against one loading row
  /// also move the shear hardening's held numbers (fade, recovery density, threshold)
  bool refine_shear_shape = false;
  /// give the shear hardening its path memory (ShearPathMemory, from zero slopes) and let the
  /// refinement move its three slopes; `nanopress calibrate` sets it (session 33)
  bool refine_shear_path = false;
  /// weight of each loading row's p_x and p_y (in their 2 SEM) against its p_z; 0: p_z alone
  double refine_lateral_weight = 0.0;
};

/// Softening of the moduli inside the surface, g(s) = g0 + (1 - g0) s^m (ElasticParameters),
/// fitted to the relaxed unloading branch of "1:1": the material's own unloading ODE
/// d ln rho / dp = 1 / (K(rho) g(p / p_start)) from the last loading row, least squares in rho
/// at the DEM's unloading pressures.
struct UnloadingFit {
  bool fitted = false;
  double g0 = 1.0, m = 1.0;
  double rms_rho = 0;                         ///< of the fit
  double rms_rho_probe = 0;                   ///< the same with g = 1 (the probe moduli alone)
  double rho_unloaded_dem = 0, rho_unloaded_model = 0, rho_unloaded_probe = 0;  ///< at the last unloading row
  int points = 0;
};

/// Reverse loading (ModelParameters::reverse) fitted to the relaxed unloading branches of every
/// process but "1:1" with the point driver: a robust (Cauchy) loss of the rho errors at the DEM's
/// unloading p_z in units of 2 SEM (Settings::reverse_end_weight), the memory strain on a grid,
/// the ratio on a grid in ln(ratio) and then by golden section about the grid's best.
struct ReverseFit {
  bool fitted = false;
  double ratio = 1.0, memory_strain = 0.05;
  ReverseParameters::Reference reference = ReverseParameters::Reference::surface;
  double strain_step = 0.001;  ///< of the point runs
  double end_weight = 0.9;     ///< of the unloaded densities in the misfit (Settings::reverse_end_weight)
  /// RMS in rho of the fit, sqrt((1 - end_weight) mean over rows + end_weight mean over the
  /// unloaded densities of the squared errors), over the sheared processes
  double rms_rho = 0;
  double rms_rho_off = 0;      ///< the same without reverse loading (the paper's model)
  struct Process {
    std::string name;
    double rho_unloaded_dem = 0, rho_unloaded_model = 0, rho_unloaded_off = 0;
  };
  std::vector<Process> processes;
  int points = 0;
};

/// The joint refinement (calibration_refine.cpp): tau1, tau2, ln k at the ends of the levels'
/// range, ln eta, omega1, omega2 and ln ratio (those the model has; with refine_shear_shape the
/// shear hardening's fade, recovery and threshold too) moved together, from the sequential fit, by
/// Nelder-Mead on point runs of every sheared process: a Cauchy loss of each loading row's p_z in
/// 2 SEM (p_z >= 1 MPa; p_x and p_y too with lateral_weight > 0) plus unload_weight x that of each
/// unloaded density.
struct RefineFit {
  bool fitted = false;
  int evaluations = 0, rounds = 0, processes = 0;  ///< rounds: Nelder-Mead restarts from the best point
  int unknowns = 0;  ///< 6 (tau1, tau2 at both ends, omega1, omega2) + 2 (ln k) + 1 (ln eta) + 1 (ln ratio) where present, + 4 (shear shape)
  int refused = 0, failed = 0;  ///< evaluations outside the model file's ranges; with a point run that failed
  std::string skipped;          ///< why calibrate() did not run it although asked to
  double strain_step = 0.001, unload_weight = 20.0, lateral_weight = 0.0;
  double loss_start = 0, loss = 0;
  double within_start = 0, within = 0;  ///< loading rows within 2 SEM, mean share over the processes
  int unloaded_within_start = 0, unloaded_within = 0;
  ModelParameters model;  ///< the refined model (where fitted): the sequential fit's with the moved numbers
};

/// Shear hardening (ModelParameters::ShearHardening) fitted to the loading of every process but
/// "1:1" with the point driver: least squares in rho at the DEM's loading p_z up to
/// Settings::shear_fit_pz_max_GPa, eta by golden section in ln(eta) for each threshold of a grid,
/// recovery and fade held.
struct ShearFit {
  bool fitted = false;
  ShearHardening shear;       ///< the fitted law (eta = 0 where not fitted)
  double strain_step = 0.001;
  double pz_max_GPa = 1.0;
  double rms_rho = 0;         ///< of the fit, over the loading rows used
  double rms_rho_off = 0;     ///< the same without shear hardening
  struct Process {
    std::string name;
    double rms_rho = 0, rms_rho_off = 0;
  };
  std::vector<Process> processes;
  int points = 0;
};

/// One process's averaged curve.
struct ProcessCurve {
  std::string name;  ///< "0:-0.3"
  double kx = 0, ky = 0;
  int realizations = 0;
  Table avg;  ///< average_runs() output
  /// Extension along Ox or Oy: excluded from the K fit as in the paper.
  bool extension() const { return kx < 0 || ky < 0; }
  /// Three distinct strain rates: Eq. (16) is a check, not a symmetry.
  bool three_distinct() const;
  /// "1:1", uniform compression: the p_a table's process, no deviator, no reverse loading.
  bool uniform() const;
};

/// Everything derived along one loading curve (rows of its averaged table with phase load).
struct ProcessAnalysis {
  std::string name;
  double kx = 0, ky = 0;
  std::vector<double> density, p, tau, p_x, p_y, p_z, eps_xx, eps_yy, eps_zz;
  std::vector<double> K_probe, nu_x, nu_y;        ///< Eqs. (9), (11); NaN where undefined
  std::vector<double> drho_ela, rho_plast;        ///< Eq. (13) with the fitted K(rho)
  std::vector<double> eps_p_xx, eps_p_yy, eps_p_zz;  ///< cumulative plastic strain, Eq. (15)
  std::vector<double> p_y_coaxial;                ///< Eq. (16) from local slopes; NaN unless three_distinct
  double drho_ela_pmax = 0, rho_pmax = 0, rho_plast_pmax = 0, drho_unload = 0;
  LineFit rho_inf;  ///< c0 = rho_inf, c1 = -k_rho against 1/sqrt(p_z)
  bool in_K_fit = false;
  double K_rms_GPa = 0;  ///< residual of Eq. (12) on this process's probe points
};

/// A point (p, tau) where a process reaches a rho_plast level, with its flow-rule vectors.
struct LevelPoint {
  std::string process;
  double level = 0;
  double density = 0, p = 0, tau = 0, p_x = 0, p_y = 0, p_z = 0;
  double p_a = 0;            ///< p_a(level) from the table
  double residual_level = 0; ///< tau - tau of Eq. (14) with this level's own tau1, tau2 [GPa]
  double residual_law = 0;   ///< tau - tau of Eq. (14) with the linear laws [GPa]
  bool has_flow = false;     ///< not uniform compression, slopes defined
  std::array<double, 2> v{}, n{}, t{};  ///< unit plastic strain (e, gamma), normal, path direction
  double tau_p = 0, omega = 0;
  double omega_weight = 0;  ///< weight in the fit of Eq. (22): 1 / (omega's variance from 1 degree in v + 0.1^2)
  double p_y_coaxial = 0;    ///< Eq. (16) at the point (NaN unless three distinct rates)
};

struct LevelFit {
  double level = 0, p_a = 0, tau1 = 0, tau2 = 0, rms_GPa = 0;
  double p_a_raw = 0;               ///< p where the averaged 1:1 curve itself crosses the level (no smoothing)
  double tau1_se = 0, tau2_se = 0;  ///< standard errors from the fit (pooled residual variance)
  double inv11 = 0, inv22 = 0;      ///< diagonal of (A^T A)^-1 of the level's fit
  int points = 0;
};

struct Result {
  BulkLawFit K;
  UnloadingFit unloading;
  ElasticParameters::UnloadLevel unload_level = ElasticParameters::UnloadLevel::stress;  ///< Settings::unload_level
  FlowDirection flow_direction = FlowDirection::implicit;  ///< Settings::flow_direction
  ReverseFit reverse;
  ShearFit shear;
  RefineFit refine;  ///< where fitted, model() is its model
  std::vector<std::string> K_processes, K_excluded;
  std::vector<ProcessAnalysis> processes;  ///< sorted by name
  std::vector<double> pa_rho_plast, pa_GPa;  ///< the p_a table from "1:1"
  std::vector<LevelFit> levels;
  LineFit tau1_law, tau2_law;  ///< against rho_plast, one joint (bounded) fit of the surface to all points; rms: of the per-level values about them
  bool has_apex_steepness = false;
  LinearLaw ln_apex_law;       ///< ln k(rho_plast), fitted jointly with the laws (Settings::apex_steepness)
  double law_rms_tau_over_pa = 0, law_rms_tau_over_pa_eq14 = 0;  ///< RMS of tau/p_a about the joint fit; the same with k = 0
  double apex_k(double level) const { return has_apex_steepness ? std::exp(ln_apex_law.at(level)) : 0.0; }
  std::vector<LevelPoint> points;
  LineFit omega_law;         ///< omega = c0 + c1 tau_p: omega1 = c0, omega2 = -c1 (omega_line or omega_directions)
  LineFit omega_line;        ///< the weighted line through the measured omega of Eq. (21)
  LineFit omega_directions;  ///< Eq. (22) fitted to the flow directions; rms: misfit angle [degrees]
  bool omega_from_directions = false;  ///< omega_line's omega2 was below its bound, omega_law is omega_directions
  double omega_law_rms = 0;  ///< RMS of clamped omega_law minus the measured omega
  std::vector<std::string> warnings;

  /// Every number the bootstrap puts an interval on, by a stable name.
  std::vector<std::pair<std::string, double>> scalars() const;
  /// The fitted scalars of the model file calibrate writes (model(): the joint refinement's where
  /// it ran), named "model." and their keys in the file (yield.tau1.c0,
  /// yield.shear_hardening.fade_rho_plast[0], ...): what bootstrap_model() gives intervals for.
  /// Not the p_a table or the valid range, which follow the levels.
  std::vector<std::pair<std::string, double>> model_scalars() const;
  ModelParameters model() const;  ///< the calibrated material (validated by the caller)
  /// rho_plast range of the model: the longest run of levels where tau1 and tau2 laws are > 0;
  /// throws naming the levels if shorter than 2 levels.
  std::pair<double, double> admissible_range() const;
};

struct ProcessCurve;
/// See ReverseFit. `model` is the calibrated model without reverse loading.
/// `strain_step` and `end_weight` as Settings::reverse_strain_step and reverse_end_weight.
ReverseFit fit_reverse(const std::vector<ProcessCurve>& curves, const ModelParameters& model, double strain_step,
                       double end_weight, FlowDirection flow = FlowDirection::implicit);

/// See ShearFit. `model` is the calibrated model (its reverse loading does not act on loading).
ShearFit fit_shear(const std::vector<ProcessCurve>& curves, const ModelParameters& model, const Settings& s);

/// See RefineFit. `model` is the sequential fit; of eta, the ratio and ln k only those it has are
/// moved. Returns unfitted where Settings::refine_evaluations is 0 or nothing improves.
RefineFit refine_jointly(const std::vector<ProcessCurve>& curves, const ModelParameters& model, const Settings& s);

/// Runs sections 4-6 on averaged curves. Throws std::invalid_argument naming what is missing
/// ("1:1" absent, a level "1:1" never reaches, too few points for a fit, ...).
Result calibrate(const std::vector<ProcessCurve>& curves, const Settings& s);

/// p_a(rho_plast) table from the "1:1" loading curve, rho_plast by Eq. (13) with `law`:
/// local linear smoothing in ln p, then monotone (isotonic), strictly increasing nodes.
void apex_table(const std::vector<double>& rho, const std::vector<double>& p_GPa, const ElasticParameters& law,
                const Settings& s, std::vector<double>& rho_plast, std::vector<double>& p_a_GPa);

/// Averages every process of the campaign; `picks[i]` (if given) lists the run indices of process i
/// (with repetition) to average instead of all.
std::vector<ProcessCurve> average_campaign(const CampaignData& data, const AverageSettings& s,
                                           const std::vector<std::vector<int>>* picks = nullptr);

struct Interval {
  double lo = 0, hi = 0, sd = 0;
  int samples = 0;
};
struct BootstrapResult {
  int requested = 0, succeeded = 0;
  double level_percent = 95;
  std::map<std::string, Interval> intervals;
  std::vector<std::string> failures;  ///< distinct messages of failed replicates
};
/// Resamples realizations with replacement per process, `n` times, and recomputes the sequential
/// fit (Result::scalars(); without the shear hardening, reverse loading and joint refinement).
/// Percentile intervals. Deterministic for a given seed; independent of file order.
BootstrapResult bootstrap(const CampaignData& data, const Settings& s, int n, std::uint64_t seed);
/// The same over the whole calibration (`calibrate --bootstrap-model`): each replicate runs every
/// fit `s` asks for, the shear hardening, reverse loading and joint refinement included, and the
/// intervals are those of Result::model_scalars(), the model file's own numbers. bootstrap()
/// leaves those fits out (they run the point driver hundreds of times), so the refined numbers
/// have no interval there. Its replicates draw the same realizations as bootstrap()'s first n.
BootstrapResult bootstrap_model(const CampaignData& data, const Settings& s, int n, std::uint64_t seed);

}  // namespace nanopress::constitutive::calibration
