// `nanopress point`: the material law at one point along a DEM process, a stress path or a
// mixed path; optional comparison with a DEM curve (docs/material.md).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "nanopress/constitutive/curve_compare.hpp"
#include "nanopress/constitutive/point_driver.hpp"
#include "nanopress/dem/curve_table.hpp"

namespace nanopress::cli {

namespace {

using namespace nanopress::constitutive;

struct PointOptions {
  std::string model = "data/models/paper.json";
  std::string flow_direction = "model";
  std::string process = "1:1";
  double stress_ratio = NAN;
  bool isostatic = false;
  double lateral = NAN;
  PointSettings settings;
  bool no_unload = false;
  std::string csv, compare, compare_out;
  std::string input_file;
  bool quiet = false;
};

// Plot of the comparison table; written next to the table and run with the system python.
const char* plot_script = R"PY(import csv, sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
rows = list(csv.DictReader(open(sys.argv[1])))
fig, axs = plt.subplots(1, 3, figsize=(13, 4))
for ax, qs in zip(axs, (["p_z"], ["p_x", "p_y"], ["tau"])):
    for q in qs:
        for src, style in (("dem", "o"), ("model", "-")):
            for ph in ("load", "unload"):
                pts = [(float(r["density"]), float(r[q])) for r in rows if r["source"] == src and r["phase"] == ph]
                if pts:
                    ax.plot(*zip(*pts), style, ms=2, label=f"{src} {q} {ph}")
    ax.set_xlabel("density"); ax.set_ylabel("GPa"); ax.legend(fontsize=6)
fig.tight_layout(); fig.savefig(sys.argv[2], dpi=120)
)PY";

void run(PointOptions& o, CLI::App* cmd) {
  const ModelParameters params = read_model_file(o.model);
  UpdateOptions update_options;
  // "model": the rule the model file was fitted for (flow.tau_p_definition)
  update_options.flow_direction =
      o.flow_direction != "model"      ? parse_flow_direction(o.flow_direction, "--flow-direction")
      : params.flow.fitted_for_secant ? FlowDirection::secant
                                       : FlowDirection::implicit;
  const NanopowderMaterial mat(params, update_options);
  PointSettings s = o.settings;
  CurveTable dem;
  if (!o.compare.empty()) {
    dem = read_curve_csv(o.compare);
    const PointSettings from = settings_from_curve(dem);
    // the DEM file sets what the command line does not
    if (cmd->count("--process") == 0) {
      s.process = from.process;
      o.process = from.process.name();
    }
    if (cmd->count("--pmax") == 0) s.p_max = from.p_max;
    if (cmd->count("--density0") == 0) s.density0 = from.density0;
    if (cmd->count("--strain-step") == 0) s.strain_step = from.strain_step;
    if (cmd->count("--no-unload") == 0) s.unload = from.unload;
  }
  s.process = PointProcess::parse(o.process);
  if (o.no_unload) s.unload = false;
  if (o.isostatic) o.stress_ratio = 1.0;
  if (std::isfinite(o.stress_ratio) && std::isfinite(o.lateral))
    throw std::invalid_argument("--stress-ratio/--isostatic and --lateral exclude each other");
  if (std::isfinite(o.stress_ratio)) {
    if (!(o.stress_ratio > 0)) throw std::invalid_argument("--stress-ratio must be > 0");
    s.control = PointControl::stress_ratio;
    s.stress_ratio = o.stress_ratio;
  } else if (std::isfinite(o.lateral)) {
    if (!(o.lateral >= 0)) throw std::invalid_argument("--lateral must be >= 0 GPa");
    s.control = PointControl::mixed;
    s.lateral_GPa = o.lateral;
  }
  if (const std::string w = mat.fill_warning(s.density0, "--density0 (model " + o.model + ")"); !w.empty())
    std::fprintf(stderr, "%s\n", w.c_str());
  std::string stop_note;
  const std::vector<PointRow> rows = run_point(mat, s, nullptr, &stop_note);
  if (!o.csv.empty()) write_point_csv(o.csv, rows);
  double rho_max = 0;
  long plastic = 0;
  for (const PointRow& r : rows) {
    rho_max = std::max(rho_max, r.density);
    plastic += r.plastic;
  }
  const char* control = s.control == PointControl::strain ? "strain process" :
                        s.control == PointControl::stress_ratio ? "stress ratio" : "mixed (lateral stress held)";
  if (!o.quiet) {
    std::printf("nanopress point: model %s, %s %s, p_max %g GPa, rho0 %g\n", o.model.c_str(), control,
                s.control == PointControl::strain ? s.process.name().c_str() : "", s.p_max, s.density0);
    if (stop_note.empty())
      std::printf("done: %zu steps (%ld plastic); rho at p_max %.4f, unloaded rho %.4f (drho_u %.2f density points)%s%s\n",
                  rows.size() - 1, plastic, rho_max, rows.back().density, 100 * (rho_max - rows.back().density),
                  o.csv.empty() ? "" : "; wrote ", o.csv.c_str());
    else
      std::printf("done: %zu steps (%ld plastic); largest rho %.4f, last rho %.4f%s%s\n", rows.size() - 1, plastic,
                  rho_max, rows.back().density, o.csv.empty() ? "" : "; wrote ", o.csv.c_str());
  }
  double pz_top = 0;
  for (const PointRow& r : rows) pz_top = std::max(pz_top, r.p_z);
  if (!stop_note.empty())
    std::printf("note: stopped at a %s; the rows up to it are written\n", stop_note.c_str());
  else if (pz_top < s.p_max)
    std::printf("note: stopped at --max-steps with p_z = %.4g GPa < p_max\n", pz_top);
  if (o.compare.empty()) return;
  const CurveComparison c = compare_curves(dem, rows);
  std::printf("comparison with %s (model - DEM, at equal density):\n", o.compare.c_str());
  std::printf("  %-6s %-6s %6s %10s %10s %s\n", "phase", "qty", "points", "rms_GPa", "max_GPa", "within 2 SEM");
  for (const QuantityError& e : c.errors) {
    char sem[64] = "n/a (no _sem column)";
    if (e.within_2sem >= 0) std::snprintf(sem, sizeof sem, "%.0f %%", 100 * e.within_2sem);
    // what the DEM's own exact mean would meet: the SEM of a few realizations is itself uncertain
    if (e.within_2sem >= 0 && e.within_2sem_exact_mean >= 0)
      std::snprintf(sem, sizeof sem, "%.0f %% (exact mean: %.0f %%)", 100 * e.within_2sem, 100 * e.within_2sem_exact_mean);
    std::printf("  %-6s %-6s %6zu %10.4g %10.4g %s\n", e.phase == 0 ? "load" : "unload", e.name.c_str(), e.points,
                e.rms, e.max_abs, sem);
  }
  if (!c.load_pz_bands.empty()) {
    const bool sem = dem.has("p_z_sem");  // a single run has no error bars to be within
    std::printf("  loading p_z by density band (%smean (model - DEM) / DEM where p_z >= 1 MPa):\n",
                sem ? "DEM rows within 2 SEM; " : "");
    for (const DensityBand& b : c.load_pz_bands) {
      char rel[32] = "-";
      if (std::isfinite(b.mean_relative)) std::snprintf(rel, sizeof rel, "%+.1f %%", 100 * b.mean_relative);
      if (sem) std::printf("    rho %.2f-%.2f: %3zu of %3zu within, %s\n", b.lo, b.hi, b.within_2sem, b.points, rel);
      else std::printf("    rho %.2f-%.2f: %3zu rows, %s\n", b.lo, b.hi, b.points, rel);
    }
  }
  std::printf("  loading density at equal p_z: rms %.4f, max %.4f\n", c.density_rms_load, c.density_max_load);
  for (const auto& [pz, d] : c.density_error_at_pz)
    if (std::isfinite(d)) std::printf("    p_z = %4g GPa: rho_model - rho_DEM = %+.4f\n", pz, d);
  std::printf("  unloaded density: DEM %.4f, model %.4f\n", c.unloaded_density_dem, c.unloaded_density_model);
  const std::string prefix = o.compare_out.empty() ? (o.csv.empty() ? "point_compare" : o.csv + ".compare") : o.compare_out;
  write_comparison_csv(prefix + ".csv", dem, rows);
  dem::write_text_file(prefix + "_plot.py", plot_script);
  const std::string probe = "/usr/bin/python3 -c 'import matplotlib' >/dev/null 2>&1";
  if (std::system(probe.c_str()) == 0) {
    const std::string cmdline = "/usr/bin/python3 '" + prefix + "_plot.py' '" + prefix + ".csv' '" + prefix + ".png'";
    if (std::system(cmdline.c_str()) == 0) std::printf("  plot: %s.png (table %s.csv)\n", prefix.c_str(), prefix.c_str());
    else std::printf("  plot failed; table %s.csv\n", prefix.c_str());
  } else {
    std::printf("  no matplotlib for /usr/bin/python3: plot skipped; table %s.csv\n", prefix.c_str());
  }
}

}  // namespace

void add_point_command(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("point", "the continuum material at one point (MTest-like driver)");
  auto o = std::make_shared<PointOptions>();
  PointSettings& s = o->settings;
  cmd->option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  // handled by expand_input_files before parsing; listed for --help (bound to the options, not
  // to a local that would dangle once this function returns)
  cmd->add_option("--input", o->input_file, "read options from a TOML file (keys = long option names)");
  cmd->add_option("--model", o->model, "model file (JSON, docs/material.md)")->capture_default_str();
  cmd->add_option("--flow-direction", o->flow_direction,
                  "stress-path direction that sets t and omega: implicit (the step's own stress "
                  "increment, the paper's), secant (the state's p, tau; docs/material.md), or model: the one "
                  "the model file was fitted for (flow.tau_p_definition; implicit for the shipped models)")
      ->check(CLI::IsMember({"model", "implicit", "secant"}))
      ->capture_default_str();
  cmd->add_option("--process", o->process, "strain path kx:ky (d eps_xx = kx d eps_zz, d eps_yy = ky d eps_zz)")
      ->capture_default_str();
  cmd->add_option("--stress-ratio", o->stress_ratio, "stress control: p_x = p_y = ratio p_z, p_z in equal steps");
  cmd->add_flag("--isostatic", o->isostatic, "stress control with p_x = p_y = p_z");
  cmd->add_option("--lateral", o->lateral,
                  "mixed control (a triaxial test): isostatic consolidation to p = this [GPa] in --stress-steps steps, then eps_zz driven with p_x = p_y held");
  cmd->add_option("--pmax", s.p_max, "load until p_z reaches this [GPa]")->capture_default_str();
  cmd->add_option("--strain-step", s.strain_step, "|d eps_zz| per step (strain and mixed control)")->capture_default_str();
  cmd->add_option("--stress-steps", s.stress_steps, "steps to p_max under stress control (to the lateral stress under --lateral)")->capture_default_str();
  cmd->add_option("--density0", s.density0, "initial solid fraction rho0 (stress free)")->capture_default_str();
  cmd->add_flag("--no-unload", o->no_unload, "stop at p_max without unloading");
  cmd->add_flag("!--overshoot-ends", s.land_on_ends,
                "strain control: end each branch at the first full step past p_max / 0 instead of shortening the last "
                "step to pass them by a little");
  cmd->add_option("--softening-substeps", s.softening_substeps,
                  "strain control with elastic.unloading: material increments per step that starts inside the "
                  "surface (the softening factor is taken at the start of each; one row per step; 1: off)")
      ->capture_default_str()
      ->check(CLI::Range(1, 4096));
  cmd->add_option("--max-steps", s.max_steps, "safety stop on the number of steps")->capture_default_str();
  cmd->add_option("--csv", o->csv, "write the curve as CSV (DEM column names + density_plast, plastic, omega, iterations)");
  cmd->add_option("--compare", o->compare, "DEM curve CSV: run its process, p_max, rho0 and strain step (each unless given here) and print the errors");
  cmd->add_option("--compare-out", o->compare_out, "prefix of the comparison table and plot");
  cmd->add_flag("--quiet,-q", o->quiet, "no summary line");
  cmd->callback([o, cmd]() { run(*o, cmd); });
}

}  // namespace nanopress::cli
