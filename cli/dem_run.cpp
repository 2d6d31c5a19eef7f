// `nanopress dem run`: one realization of a compaction process, load to p_max and unload.
#include <omp.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "nanopress/dem/run_file.hpp"
#include "nanopress/version.hpp"

namespace nanopress::cli {

namespace {

using namespace nanopress::dem;

struct DemRunOptions {
  CompactionSettings settings;
  std::string process = "1:1";
  std::string law = "paper";
  std::string normal_law, tangential_law, bond_unloading = "hertz-slope";
  std::string preconditioner = "none";
  bool no_adhesion = false, no_tangential = false, no_twisting = false, no_rolling = false, no_bonds = false;
  std::string output = "run.h5";
  std::string csv;
  std::string input_file;
  bool resume = false;
  bool quiet = false;
  int threads = 0;
  double checkpoint_interval = 120.0;
  double progress_interval = 5.0;
};

bool file_exists(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0;
}

/// Rough completion estimate for the time-left display: loading counts 85 %, measured on the
/// log of p_z; unloading the rest, on p_z itself.
double progress_fraction(const CompactionRun& run) {
  const CurveRow& r = run.curve().back();
  const double pmax = run.settings().p_max;
  const double p0 = 1e-3;
  const double load = std::clamp(std::log1p(std::max(r.p_z, 0.0) / p0) / std::log1p(pmax / p0), 0.0, 1.0);
  if (r.phase == 0) return run.settings().unload ? 0.85 * load : load;
  return 0.85 + 0.15 * std::clamp(1.0 - r.p_z / pmax, 0.0, 1.0);
}

void apply_law_options(DemRunOptions& o) {
  Material& m = o.settings.material;
  if (o.law == "hertz-mindlin") {
    const Material base = m;
    m = hertz_mindlin_material();
    m.diameter = base.diameter;
    m.young = base.young;
    m.poisson = base.poisson;
    m.friction = base.friction;
  } else if (o.law != "paper") {
    throw std::invalid_argument("--law '" + o.law + "' unknown: allowed paper, hertz-mindlin");
  }
  if (!o.normal_law.empty()) m.normal_law = normal_law_from_string(o.normal_law);
  if (!o.tangential_law.empty()) m.tangential_law = tangential_law_from_string(o.tangential_law);
  m.bond_unloading = bond_unloading_from_string(o.bond_unloading);
  if (o.no_adhesion) m.adhesion = false;
  if (o.no_tangential) m.tangential = false;
  if (o.no_twisting) m.twisting = false;
  if (o.no_rolling) m.rolling = false;
  if (o.no_bonds) m.bonds = false;
  RelaxationSettings& r = o.settings.relaxation;
  if (o.preconditioner == "none") r.preconditioner = RelaxationSettings::Preconditioner::none;
  else if (o.preconditioner == "jacobi") r.preconditioner = RelaxationSettings::Preconditioner::jacobi;
  else throw std::invalid_argument("--fire-preconditioner '" + o.preconditioner + "' unknown: allowed none, jacobi");
}

/// Every check of the options that needs no work: process, laws, ranges of every setting.
void validate_options(DemRunOptions& o) {
  o.settings.process = Process::parse(o.process);
  apply_law_options(o);
  if (o.threads < 0) throw std::invalid_argument("--threads must be >= 0 (0: OpenMP default)");
  if (!(o.checkpoint_interval > 0)) throw std::invalid_argument("--checkpoint-interval must be > 0 s");
  if (!(o.progress_interval > 0)) throw std::invalid_argument("--progress-interval must be > 0 s");
  o.settings.validate();
}

/// The folder of an output file must exist and be writable before hours of work start.
void require_writable_folder(const char* option, const std::string& path) {
  const auto slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "." : slash == 0 ? "/" : path.substr(0, slash);
  struct stat st {};
  if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode))
    throw std::invalid_argument(std::string(option) + " '" + path + "': folder '" + dir + "' does not exist");
  if (::access(dir.c_str(), W_OK) != 0)
    throw std::invalid_argument(std::string(option) + " '" + path + "': folder '" + dir + "' is not writable");
}

void run_dem(DemRunOptions& o) {
  validate_options(o);  // every setting before any work
  if (o.output.empty()) throw std::invalid_argument("--output must name a file");
  require_writable_folder("--output", o.output);
  if (!o.csv.empty()) require_writable_folder("--csv", o.csv);
  if (o.threads > 0) omp_set_num_threads(o.threads);
  CompactionRun run(o.settings);
  const std::string checkpoint = o.output + ".checkpoint";

  auto say = [&](const std::string& s) {
    if (!o.quiet) std::cout << s << std::flush;
  };
  // A non-finite force stops the run; the state of that moment is kept for inspection.
  const auto keep_state_on_failure = [&](auto&& action) {
    try {
      action();
    } catch (const NonFiniteState& e) {
      const std::string dump = o.output + ".failed.h5";
      write_run_file(dump, run, nanopress::version);
      throw std::runtime_error(std::string(e.what()) + "; state written to '" + dump + "' for inspection");
    }
  };
  char line[512];
  if (o.resume && file_exists(checkpoint)) {
    read_run_file(checkpoint, run);
    std::snprintf(line, sizeof line, "resumed '%s' at step %ld (%s)\n", checkpoint.c_str(), run.state().step,
                  phase_name(run.curve().back().phase));
    say(line);
  } else {
    if (o.resume) say("no checkpoint '" + checkpoint + "': starting from the beginning\n");
    std::snprintf(line, sizeof line, "nanopress dem run: process %s, N = %zu, seed %llu, p_max = %g GPa, %d threads\n",
                  run.settings().process.name().c_str(), run.settings().particles,
                  static_cast<unsigned long long>(run.settings().seed), run.settings().p_max, omp_get_max_threads());
    say(line);
    keep_state_on_failure([&] { run.initialize(); });
    const StructureReport& s = run.state().initial_structure;
    std::snprintf(line, sizeof line,
                  "initial cluster: rho = %.4f, %zu clusters (largest %zu, spans %d dimensions), coordination %.3f, "
                  "fabric anisotropy %.3f, %ld aggregation moves, relaxed in %ld iterations (%.1f s)\n",
                  run.system().density(), s.clusters, s.largest_cluster, s.spanning_dimensions, s.coordination,
                  s.fabric_anisotropy, run.state().aggregation_moves, run.curve().back().iterations,
                  run.curve().back().seconds);
    say(line);
  }

  using clock = std::chrono::steady_clock;
  auto last_checkpoint = clock::now(), last_progress = clock::now();
  const auto start = clock::now();
  const double elapsed_before = run.state().elapsed_seconds;
  long steps_since = 0, iterations_since = 0;
  while (!run.finished()) {
    keep_state_on_failure([&] { run.advance(); });
    ++steps_since;
    iterations_since += run.curve().back().iterations;
    const auto now = clock::now();
    if (std::chrono::duration<double>(now - last_checkpoint).count() >= o.checkpoint_interval && !run.finished()) {
      write_run_file(checkpoint, run, nanopress::version);
      last_checkpoint = now;
    }
    const double since = std::chrono::duration<double>(now - last_progress).count();
    if (since >= o.progress_interval || run.finished()) {
      const CurveRow& r = run.curve().back();
      const double f = progress_fraction(run);
      const double spent = elapsed_before + std::chrono::duration<double>(now - start).count();
      const double left = f > 0.01 ? spent * (1.0 - f) / f : NAN;
      std::snprintf(line, sizeof line,
                    "step %6ld %-6s rho %.4f  p_z %8.4f GPa  p %8.4f  tau %7.4f  iter/step %6.0f  %5.2f steps/s  "
                    "%.2e particle-it/s  residual %.1e  ~%.0f s left\n",
                    r.step, phase_name(r.phase), r.density, r.p_z, r.p, r.tau,
                    double(iterations_since) / double(std::max(1L, steps_since)), double(steps_since) / since,
                    double(iterations_since) * double(run.settings().particles) / since, r.residual, left);
      say(line);
      last_progress = now;
      steps_since = iterations_since = 0;
    }
  }

  write_run_file(o.output, run, nanopress::version);
  if (!o.csv.empty()) write_curve_csv(o.csv, run.curve());
  std::remove(checkpoint.c_str());
  const CurveRow& last = run.curve().back();
  double rho_max = 0;
  for (const CurveRow& r : run.curve()) rho_max = std::max(rho_max, r.density);
  std::snprintf(line, sizeof line,
                "done: %ld steps in %.1f s; rho at p_max %.4f, unloaded rho %.4f (drho_u = %.2f density points, "
                "%.2f %% of rho_max); wrote %s%s%s\n",
                last.step, run.state().elapsed_seconds, rho_max, last.density, 100.0 * (rho_max - last.density),
                100.0 * (rho_max - last.density) / rho_max, o.output.c_str(), o.csv.empty() ? "" : " and ",
                o.csv.c_str());
  say(line);
}

std::shared_ptr<DemRunOptions> add_run_options(CLI::App* run);

}  // namespace

void add_dem_commands(CLI::App& app) {
  CLI::App* dem = app.add_subcommand("dem", "granular dynamics of the nanopowder (section 2 of the paper)");
  dem->require_subcommand(1);
  add_dem_campaign_command(dem);
  CLI::App* run = dem->add_subcommand("run", "one realization: build the initial cluster, load to p_max, unload");
  auto o = add_run_options(run);
  run->callback([o]() { run_dem(*o); });
}

void check_dem_run_arguments(const std::vector<std::string>& options) {
  CLI::App app;
  CLI::App* run = app.add_subcommand("run");
  auto o = add_run_options(run);
  std::vector<std::string> args = {"nanopress", "run"};
  args.insert(args.end(), options.begin(), options.end());
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  try {
    app.parse(int(argv.size()), argv.data());
  } catch (const CLI::ParseError& e) {
    throw std::invalid_argument(e.what());
  }
  validate_options(*o);
}

namespace {

std::shared_ptr<DemRunOptions> add_run_options(CLI::App* run) {
  auto o = std::make_shared<DemRunOptions>();
  CompactionSettings& s = o->settings;
  Material& m = s.material;
  RelaxationSettings& r = s.relaxation;
  // an option given twice (input file, then command line) takes the last value
  run->option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  // handled by expand_input_files before parsing; listed for --help (bound to the options, not
  // to a local that would dangle once this function returns)
  run->add_option("--input", o->input_file, "read options from a TOML file (keys = long option names)");

  run->add_option("--process", o->process, "strain path kx:ky (d eps_xx = kx d eps_zz, d eps_yy = ky d eps_zz)")
      ->capture_default_str();
  // (unsigned: without the check "-5" would wrap around to 2^64 - 5)
  run->add_option("--particles", s.particles, "number of particles N")->capture_default_str()->check(non_negative_integer());
  run->add_option("--seed", s.seed, "seed of the initial structure")->capture_default_str()->check(non_negative_integer());
  run->add_option("--pmax", s.p_max, "load until p_z reaches this [GPa]")->capture_default_str();
  run->add_option("--density0", s.initial_density, "initial solid fraction rho0")->capture_default_str();
  run->add_option("--strain-step", s.strain_step, "|d eps_zz| per step")->capture_default_str();
  run->add_option("--dense-step-factor", s.dense_step_factor,
                  "steps from a density >= --dense-density are this many times --strain-step (1: one step throughout)")
      ->capture_default_str()->check(CLI::Range(1.0, 10.0));
  run->add_option("--dilute-step-factor", s.dilute_step_factor,
                  "steps from a density < --dilute-density are this many times --strain-step (1: off)")
      ->capture_default_str()->check(CLI::Range(1.0, 10.0));
  run->add_option("--dilute-density", s.dilute_density, "density below which --dilute-step-factor applies")
      ->capture_default_str()->check(CLI::Range(0.01, 1.0));
  run->add_option("--dense-density", s.dense_density, "density above which --dense-step-factor applies")
      ->capture_default_str()->check(CLI::Range(0.01, 1.0));
  run->add_flag("!--no-unload", s.unload, "stop at p_max without unloading");
  run->add_flag("!--overshoot-ends", s.land_on_ends,
                "end each branch at the first full step past p_max / 0 (the paper's protocol) instead of shortening "
                "the last step to pass them by a little");
  run->add_option("--max-steps", s.max_steps, "safety stop on the number of strain steps")->capture_default_str();
  run->add_option("--output,-o", o->output, "HDF5 run file")->capture_default_str();
  run->add_option("--csv", o->csv, "also write the curve as CSV");
  run->add_flag("--resume", o->resume, "continue from <output>.checkpoint if it exists");
  run->add_option("--checkpoint-interval", o->checkpoint_interval, "seconds between checkpoints")->capture_default_str();
  run->add_option("--threads", o->threads, "OpenMP threads (0: OMP_NUM_THREADS or all cores)")->capture_default_str();
  run->add_flag("--quiet,-q", o->quiet, "no progress output");
  run->add_option("--progress-interval", o->progress_interval, "seconds between progress lines")->capture_default_str();

  run->add_option("--law", o->law, "paper (Eqs. 3-7 + bonds) or hertz-mindlin (plain Hertz, Mindlin, Coulomb)")
      ->capture_default_str();
  run->add_option("--normal-law", o->normal_law, "paper | paper-textbook | hertz (overrides --law)");
  run->add_option("--tangential-law", o->tangential_law, "paper | mindlin (overrides --law)");
  run->add_option("--bond-unloading", o->bond_unloading, "to-zero | hertz-slope | reversible (docs/dem.md)")->capture_default_str();
  run->add_flag("--no-adhesion", o->no_adhesion, "switch off the Hamaker attraction (3)");
  run->add_flag("--no-tangential", o->no_tangential, "switch off the tangential force (5)");
  run->add_flag("--no-twisting", o->no_twisting, "switch off the twisting moment (6)");
  run->add_flag("--no-rolling", o->no_rolling, "switch off the rolling moment (7)");
  run->add_flag("--no-bonds", o->no_bonds, "switch off strong bonds");
  run->add_option("--diameter", m.diameter, "particle diameter d_g [nm]")->capture_default_str();
  run->add_option("--young", m.young, "Young's modulus E [GPa]")->capture_default_str();
  run->add_option("--poisson", m.poisson, "Poisson's ratio nu")->capture_default_str();
  run->add_option("--friction", m.friction, "friction coefficient mu")->capture_default_str();
  run->add_option("--shear-strength", m.shear_strength, "critical shear stress sigma_b [GPa]")->capture_default_str();
  run->add_option("--bond-compression", m.bond_compression, "Delta r_ch [nm]")->capture_default_str();
  run->add_option("--hamaker-epsilon", m.epsilon, "energy parameter epsilon [aJ]")->capture_default_str();
  run->add_option("--adhesion-cutoff", m.adhesion_cutoff, "attraction cutoff [nm]")->capture_default_str();
  run->add_option("--adhesion-switch", m.adhesion_switch_width, "width of the smooth switch-off [nm]")->capture_default_str();

  run->add_option("--force-tolerance", r.force_tolerance, "equilibrium: mean |F_i| / mean contact f_e")->capture_default_str();
  run->add_option("--torque-tolerance", r.torque_tolerance, "equilibrium: mean |T_i| / (mean f_e R)")->capture_default_str();
  run->add_option("--max-iterations", r.max_iterations, "FIRE iterations per step at most")->capture_default_str();
  run->add_option("--fire-dt-max", r.dt_max, "FIRE largest time step [sqrt(m/k_max)]")->capture_default_str();
  run->add_option("--fire-dt-start", r.dt_start, "FIRE first time step [sqrt(m/k_max)]")->capture_default_str();
  run->add_option("--fire-alpha-start", r.alpha_start, "FIRE mixing after an uphill step")->capture_default_str();
  run->add_option("--fire-n-delay", r.n_delay, "FIRE downhill steps before the time step grows")->capture_default_str();
  run->add_option("--initial-fire-dt-max", s.initial_dt_max, "FIRE largest time step for the initial cluster")
      ->capture_default_str();
  run->add_option("--rotational-inertia", r.rotational_inertia, "I / (m R^2) (mass scaling)")->capture_default_str();
  run->add_option("--fire-preconditioner", o->preconditioner,
                  "none (equal masses) | jacobi (mass = local stiffness; time unit 1, see docs/dem.md)")
      ->capture_default_str();
  run->add_option("--fire-preconditioner-interval", r.preconditioner_interval,
                  "iterations between refreshes of the Jacobi masses")->capture_default_str();
  run->add_option("--skin", s.skin, "Verlet skin [nm]")->capture_default_str();
  run->add_option("--aggregation-step", s.aggregation_step, "random-walk step of the aggregation [d_g]")->capture_default_str();

  return o;
}

}  // namespace

}  // namespace nanopress::cli
