// `nanopress calibrate`: DEM campaign results -> material model file + report (docs/calibration.md).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "commands.hpp"
#include "nanopress/constitutive/calibration_output.hpp"
#include "nanopress/constitutive/model_parameters.hpp"
#include "nanopress/dem/curve_table.hpp"

namespace nanopress::cli {

namespace {

namespace cal = nanopress::constitutive::calibration;
namespace fs = std::filesystem;

struct CalibrateOptions {
  /// The library's default is the sequential fit alone; the command refines, the shear
  /// hardening's shape included (session 24, docs/material.md "Joint refinement"). 3000
  /// evaluations: on data/dem (secant rule) the loss reaches 1165 (from 1605; 1151 after 5000),
  /// 77 % of the loading rows within 2 SEM at step 0.0005 (session 25; session 24's code: 1155,
  /// 1172 after 1500, 1147 after 4994, converged).
  CalibrateOptions() {
    settings.refine_evaluations = 3000;
    settings.refine_shear_shape = true;
    settings.refine_shear_path = true;
  }
  std::string data, out = "calibrated_model.json", report, figures, paper_model, paper_model_out;
  cal::Settings settings;
  int bootstrap = 200;
  int bootstrap_model = 0;
  double validation_step = 0.0005;
  int seed = 1;
  bool quiet = false;
  bool no_unloading_softening = false;
  bool no_reverse_loading = false;
  bool no_shear_hardening = false;
  bool no_apex_steepness = false;
  std::string unloading_level = "forward";
  std::string reverse_reference = "loading";
  std::vector<double> shear_fade = {settings.shear_fade_start, settings.shear_fade_end};
  std::vector<std::string> hold_out;
  std::string flow_direction = "implicit";
};

void write_text(const std::string& path, const std::string& text) {
  if (fs::path(path).has_parent_path()) fs::create_directories(fs::path(path).parent_path());
  dem::write_text_file(path, text);  // temporary name, then rename: never a half-written model file
}

/// The paper's model file with its p_a table from our "1:1" curve, rho_plast by Eq. (13) with
/// the PAPER's K(rho) (the split that goes with the paper's coefficients).
std::string refresh_paper_model(const std::string& path, const cal::CampaignData& data,
                                const std::vector<cal::ProcessCurve>& curves, const cal::Settings& s) {
  const constitutive::ModelParameters paper = constitutive::read_model_file(path);
  const cal::ProcessCurve* u = nullptr;
  for (const auto& c : curves)
    if (c.name == "1:1") u = &c;
  if (!u) throw std::invalid_argument("--paper-model-out: process 1:1 is missing from the data");
  std::vector<double> rho, p;
  const auto& ph = u->avg.at("phase");
  for (std::size_t i = 0; i < ph.size() && ph[i] == 0.0; ++i)
    rho.push_back(u->avg.at("density")[i]), p.push_back(u->avg.at("p")[i]);
  std::vector<double> tr, tp;
  cal::apex_table(rho, p, paper.elastic, s, tr, tp);
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return cal::model_with_apex_table(text.str(), tr, tp, data.directory, data.version_line);
}

void run(CalibrateOptions& o, const std::string& command) {
  cal::CampaignData data = cal::read_campaign(o.data);
  // Held-out processes leave the data before anything is fitted (the bootstrap resamples the
  // rest): the model never sees them, and section 5 of the report runs it along them as well.
  cal::CampaignData held{data.directory, data.version_line, cal::hold_out_processes(data, o.hold_out, "--hold-out")};
  o.settings.unloading_softening = !o.no_unloading_softening;
  o.settings.reverse_loading = !o.no_reverse_loading;
  o.settings.shear_hardening = !o.no_shear_hardening;
  o.settings.apex_steepness = !o.no_apex_steepness;
  o.settings.flow_direction = nanopress::constitutive::parse_flow_direction(o.flow_direction, "--flow-direction");
  o.settings.reverse_reference = o.reverse_reference == "loading"
                                     ? nanopress::constitutive::ReverseParameters::Reference::loading
                                     : nanopress::constitutive::ReverseParameters::Reference::surface;
  o.settings.unload_level = o.unloading_level == "forward" ? nanopress::constitutive::ElasticParameters::UnloadLevel::forward
                                                            : nanopress::constitutive::ElasticParameters::UnloadLevel::stress;
  const std::vector<cal::ProcessCurve> curves = cal::average_campaign(data, o.settings.average);
  const cal::Result r = cal::calibrate(curves, o.settings);
  if (!o.quiet)
    std::printf("calibrated on %zu processes; bootstrap over realizations: %d replicates ...\n", curves.size(), o.bootstrap);
  const cal::BootstrapResult b = o.bootstrap > 0 ? cal::bootstrap(data, o.settings, o.bootstrap, std::uint64_t(o.seed))
                                                 : cal::BootstrapResult{};
  cal::RunInfo info;
  info.data_directory = o.data;
  info.campaign_version = data.version_line;
  info.command = command;
  info.settings = o.settings;
  info.bootstrap_seed = o.seed;
  if (o.bootstrap_model > 0) {
    if (!o.quiet)
      std::printf("bootstrap of the whole calibration: %d replicates (each as long as the fit above) ...\n", o.bootstrap_model);
    info.model_bootstrap = cal::bootstrap_model(data, o.settings, o.bootstrap_model, std::uint64_t(o.seed));
  }
  for (const auto& p : data.processes) info.processes_realizations.push_back(p.name() + " (" + std::to_string(p.runs.size()) + ")");
  for (const auto& p : held.processes) info.held_out_realizations.push_back(p.name() + " (" + std::to_string(p.runs.size()) + ")");
  try {
    const constitutive::ModelParameters m = r.model();
    m.validate();
    info.validation = cal::validate_against_dem(m, curves, o.settings.average.p_max_GPa, o.validation_step,
                                                o.settings.flow_direction);
    if (!held.processes.empty()) {
      const std::vector<cal::ProcessCurve> held_curves = cal::average_campaign(held, o.settings.average);
      for (cal::ValidationRow v : cal::validate_against_dem(m, held_curves, o.settings.average.p_max_GPa, o.validation_step,
                                                              o.settings.flow_direction)) {
        v.held_out = true;
        info.validation.push_back(v);
      }
    }
  } catch (const std::exception& e) {
    info.validation_note = std::string("Not run: the calibrated model is not admissible (") + e.what() + ").";
  }

  // The report and tables first: they show why, should the model be refused below.
  if (!o.figures.empty()) cal::write_tables(r, b, o.figures + "/tables");
  if (!o.report.empty()) {
    const std::string fig = o.figures.empty() ? "." :
        fs::relative(fs::absolute(o.figures), fs::absolute(fs::path(o.report)).parent_path()).string();
    write_text(o.report, cal::report_markdown(r, b, info, o.out, fig));
  }
  const std::string model = cal::model_json(r, b, info);
  // Never write a model the material would not load: say which coefficient is inadmissible.
  try {
    constitutive::parse_model_json(model, o.out);
  } catch (const std::exception& e) {
    throw std::runtime_error(std::string("the calibrated model is not admissible for the material, not written: ") +
                             e.what() + (o.report.empty() ? "" : " (see " + o.report + ")"));
  }
  write_text(o.out, model);
  if (!o.paper_model_out.empty()) write_text(o.paper_model_out, refresh_paper_model(o.paper_model, data, curves, o.settings));
  if (!o.quiet) {
    std::printf("K(rho): k1 = %.4g GPa, k2 = %.4g GPa, k3 = %.4g (paper 10.987, 0.638, 5.744)\n", r.K.k1_GPa, r.K.k2_GPa, r.K.k3);
    std::printf("tau1 = %.4g + (%.4g) rho_plast, tau2 = %.4g + (%.4g) rho_plast (paper 2.40 - 3.62, 0.51 - 0.42)\n",
                r.tau1_law.c0, r.tau1_law.c1, r.tau2_law.c0, r.tau2_law.c1);
    std::printf("omega = %.4g - (%.4g) tau_p (paper 0.9 - 1.0)\n", r.omega_law.c0, -r.omega_law.c1);
    std::printf("bootstrap: %d of %d replicates succeeded\n", b.succeeded, b.requested);
    for (const std::string& w : r.warnings) std::printf("warning: %s\n", w.c_str());
    std::printf("model written to %s%s%s\n", o.out.c_str(), o.report.empty() ? "" : ", report to ", o.report.c_str());
  }
}

}  // namespace

void add_calibrate_command(CLI::App& app) {
  auto o = std::make_shared<CalibrateOptions>();
  auto input_file = std::make_shared<std::string>();
  CLI::App* cmd = app.add_subcommand("calibrate", "derive the continuum model from DEM campaign results (paper sections 4-6)");
  cmd->add_option("--input", *input_file, "read options from a TOML file (keys = long option names)");
  cmd->add_option("--data", o->data, "campaign output directory (runs/<process>_seed<k>.csv.gz)")->required();
  cmd->add_option("--out", o->out, "model file to write (JSON, the material's schema + provenance)")->capture_default_str();
  cmd->add_option("--levels", o->settings.levels, "rho_plast iso-lines of the yield surface")->delimiter(',')->capture_default_str();
  cmd->add_option("--bootstrap", o->bootstrap, "bootstrap replicates over realizations (0: no intervals)")
      ->check(CLI::Range(0, 100000))->capture_default_str();
  cmd->add_option("--bootstrap-model", o->bootstrap_model,
                  "replicates of a bootstrap over the whole calibration, joint refinement included, for intervals of "
                  "the model file's own numbers (provenance.model_confidence_intervals; 0: none)")
      ->check(CLI::Range(0, 100000))->capture_default_str();
  cmd->add_option("--seed", o->seed, "bootstrap random seed")->capture_default_str();
  cmd->add_option("--report", o->report, "write the markdown report here (e.g. docs/calibration.md)");
  cmd->add_option("--figures", o->figures, "folder for the figure tables (<dir>/tables/*.csv) and PNGs (scripts/calibration_figures.py)");
  cmd->add_option("--pmax", o->settings.average.p_max_GPa, "p_max of the campaign [GPa]")->check(positive_number())->capture_default_str();
  cmd->add_option("--density-spacing", o->settings.average.density_spacing, "loading averaging grid")
      ->check(positive_number())->capture_default_str();
  cmd->add_option("--pressure-spacing", o->settings.average.pressure_spacing, "unloading averaging grid [GPa]")
      ->check(positive_number())->capture_default_str();
  cmd->add_option("--rho-inf-pmin", o->settings.rho_inf_p_min_GPa, "rows with p_z above this enter the rho_inf fit [GPa]")
      ->check(positive_number())->capture_default_str();
  cmd->add_option("--slope-window", o->settings.slope_window, "half-width in density of the local slope fits")
      ->check(positive_number())->capture_default_str();
  cmd->add_option("--k-fit-rho-min", o->settings.k_fit_rho_min, "probe rows with density below this stay out of Eq. (12)")
      ->check(CLI::Range(0.0, 1.0))->capture_default_str();
  cmd->add_flag("--no-unloading-softening", o->no_unloading_softening,
               "leave elastic.unloading out: the model unloads with the probe moduli (the paper's model)");
  cmd->add_option("--unloading-level", o->unloading_level,
                  "what the softening inside the surface measures (elastic.unloading.level): stress, the level "
                  "ratio of (p, tau); forward, that of (p, tau_f), tau_f the part of the deviator along the fabric")
      ->check(CLI::IsMember({"stress", "forward"}))->capture_default_str();
  cmd->add_option("--reverse-reference", o->reverse_reference,
                  "what the reversed strength of reverse loading is a fraction of (yield.reverse.reference): loading, "
                  "the largest deviator of a forward plastic step; surface, the forward surface at the current pressure")
      ->check(CLI::IsMember({"surface", "loading"}))->capture_default_str();
  cmd->add_option("--reverse-strain-step", o->settings.reverse_strain_step,
                  "|d eps_zz| of the reverse-loading fit's point runs")
      ->check(CLI::Range(1e-5, 0.01))->capture_default_str();
  cmd->add_option("--reverse-end-weight", o->settings.reverse_end_weight,
                  "weight of the unloaded densities in the reverse-loading fit's loss, the rest on the unloading "
                  "rows (docs/calibration.md)")
      ->check(CLI::Range(0.0, 1.0))->capture_default_str();
  cmd->add_option("--refine", o->settings.refine_evaluations,
                  "joint refinement after the sequential fit: Nelder-Mead evaluations (each the point driver on every "
                  "sheared process, 65 ms on data/dem with 2 threads) of tau1, tau2, ln k, eta, omega1, omega2, the reverse ratio "
                  "and the shear hardening's shape together against the DEM's loading p_z and unloaded densities; 0 = off "
                  "(docs/calibration.md)")
      ->check(CLI::Range(0, 100000))->capture_default_str();
  cmd->add_option("--refine-strain-step", o->settings.refine_strain_step, "|d eps_zz| of the joint refinement's point runs")
      ->check(CLI::Range(1e-5, 0.01))->capture_default_str();
  cmd->add_flag("--refine-shear-shape,!--no-refine-shear-shape", o->settings.refine_shear_shape,
                "the joint refinement also moves the shear hardening's fade, recovery density and threshold "
                "(held by the sequential fit; on by default, --no-refine-shear-shape holds them, and so does a given --shear-fade "
                "or --shear-recovery-density)");
  cmd->add_flag("--refine-shear-path,!--no-refine-shear-path", o->settings.refine_shear_path,
                "the joint refinement gives the shear hardening its path memory (the growth and recovery rates follow "
                "the strain path's ratio and the fabric's Lode parameter; on by default; --no-refine-shear-path: the "
                "model of session 32, docs/material.md)");
  cmd->add_option("--refine-lateral-weight", o->settings.refine_lateral_weight,
                  "weight of each loading row's p_x and p_y against its p_z in the joint refinement's loss (0: p_z alone)")
      ->check(CLI::Range(0.0, 100.0))->capture_default_str();
  cmd->add_option("--refine-unload-weight", o->settings.refine_unload_weight,
                  "weight of each unloaded density against one loading row in the joint refinement's loss")
      ->check(CLI::Range(0.0, 1000.0))->capture_default_str();
  cmd->add_flag("--no-apex-steepness", o->no_apex_steepness,
                "fit Eq. (14) as the paper writes it (1 - x at the apex) instead of the cap phi(x; k), k(rho_plast) "
                "fitted with tau1, tau2 (yield.apex_steepness, docs/material.md)");
  cmd->add_flag("--no-reverse-loading", o->no_reverse_loading,
                "do not fit yield.reverse (reverse loading, docs/material.md) to the unloading branches of the sheared "
                "processes: the surface is the same in every deviator direction, as in the paper");
  cmd->add_flag("--no-shear-hardening", o->no_shear_hardening,
                "do not fit yield.shear_hardening (hardening by plastic shear, docs/material.md) to the loading of the "
                "sheared processes: the surface hardens by compaction alone, as in the paper");
  cmd->add_option("--shear-fit-pmax", o->settings.shear_fit_pz_max_GPa,
                  "the DEM's loading rows up to this p_z [GPa] enter the shear-hardening fit")
      ->check(CLI::Range(0.01, 100.0))->capture_default_str();
  cmd->add_option("--shear-recovery-density", o->settings.shear_recovery_density,
                  "held in the shear-hardening fit: the plastic compaction (in rho_c) over which the shear offset "
                  "recovers by 1/e (yield.shear_hardening.recovery_density)")
      ->check(CLI::Range(1e-3, 1.0))->capture_default_str();
  cmd->add_option("--shear-hardening-floor", o->settings.shear_hardening_floor,
                  "held in the shear-hardening fit: the least d rho_plast / d rho_c that the offset's saturation "
                  "leaves (yield.shear_hardening.hardening_floor)")
      ->check(CLI::Range(0.05, 0.5))->capture_default_str();
  cmd->add_option("--shear-fade", o->shear_fade,
                  "held in the shear-hardening fit: the rho_c where the applied shear offset fades from full to 0 "
                  "(yield.shear_hardening.fade_rho_plast; end at least 0.01 above start, both in (0, 1))")
      ->expected(2)->delimiter(',')->capture_default_str();
  cmd->add_option("--pa-nodes", o->settings.pa_nodes,
                  "nodes of the p_a(rho_plast) table from p = 1 MPa (or --pa-p-min) to the top of the 1:1 curve, "
                  "equally spaced in ln p; the same spacing below, down to --pa-p-min")
      ->check(CLI::Range(4, 1000))->capture_default_str();
  cmd->add_option("--pa-p-min", o->settings.pa_p_min_GPa,
                  "lowest p [GPa] of the 1:1 curve that enters the p_a(rho_plast) table (below it p_a falls smoothly "
                  "to a floor of 1e-3 x its first value; the DEM's fill is at p < 0)")
      ->check(CLI::Range(1e-7, 1.0))->capture_default_str();
  cmd->add_option("--pa-bandwidth", o->settings.pa_bandwidth, "smoothing half-width of the 1:1 curve for p_a [in ln p]")
      ->check(positive_number())->capture_default_str();
  cmd->add_option("--omega-level-min", o->settings.omega_level_min,
                  "only levels at or above this rho_plast enter Eq. (22) (below, on the cap, omega > 1)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_option("--omega-min-angle", o->settings.omega_min_angle_deg,
                  "intersections where n and t are closer than this [degrees] stay out of Eq. (22)")->check(CLI::Range(0.0, 90.0))->capture_default_str();
  cmd->add_option("--validation-step", o->validation_step, "strain step of the material runs along the DEM processes")
      ->check(positive_number())->capture_default_str();
  cmd->add_option("--paper-model", o->paper_model, "the paper's model file to refresh (with --paper-model-out)")
      ->capture_default_str();
  cmd->add_option("--paper-model-out", o->paper_model_out,
                  "write the paper's coefficients with a p_a table from this data's 1:1 curve (Eq. 13 with the paper's K)");
  cmd->add_option("--hold-out", o->hold_out,
                  "processes (kx:ky, comma-separated) left out of every fit and only checked against the model in the "
                  "report's section 5: a cross-validation (scripts/cross_validation.py); 1:1 cannot be held out")
      ->delimiter(',');
  cmd->add_option("--flow-direction", o->flow_direction,
                  "the flow rule the model is fitted for: every point run of the fit integrates it, and Eq. (21)'s "
                  "omega takes t, tau_p as it does; implicit (the paper's, nanopress point's) or secant (the pressing "
                  "scenes'); written as flow.tau_p_definition")
      ->check(CLI::IsMember({"implicit", "secant"}))
      ->capture_default_str();
  cmd->add_flag("--quiet", o->quiet, "no summary on stdout");
  cmd->callback([o, cmd]() {
    if (!o->paper_model_out.empty() && o->paper_model.empty())
      throw std::invalid_argument("--paper-model-out needs --paper-model (e.g. data/models/paper.json)");
    if (!(o->shear_fade.size() == 2 && o->shear_fade[0] > 0.0 && o->shear_fade[0] + 0.01 <= o->shear_fade[1] &&
          o->shear_fade[1] < 1.0))
      throw std::invalid_argument("--shear-fade: needs two solid fractions start, end with 0 < start, start + 0.01 <= end < 1");
    o->settings.shear_fade_start = o->shear_fade[0];
    o->settings.shear_fade_end = o->shear_fade[1];
    // a shape the user chose is the user's: the refinement holds it too, unless told to move it
    const bool shape_given = cmd->get_option("--shear-fade")->count() > 0 || cmd->get_option("--shear-recovery-density")->count() > 0;
    if (shape_given && cmd->get_option("--refine-shear-shape")->count() == 0) o->settings.refine_shear_shape = false;
    for (double L : o->settings.levels)
      if (!(L > 0 && L < 1)) throw std::invalid_argument("--levels: " + std::to_string(L) + " is not a solid fraction in (0, 1)");
    std::string command = "nanopress calibrate";
    for (const CLI::Option* opt : cmd->get_options()) {
      if (opt->count() == 0 || opt->get_lnames().empty() || opt->get_lnames().front() == "input") continue;
      command += " --" + opt->get_lnames().front();
      for (const std::string& v : opt->results()) command += " " + v;
    }
    run(*o, command);
  });
}

}  // namespace nanopress::cli
