// `nanopress dem campaign FILE`: processes x realizations of `dem run`, shared between MPI ranks
// (and machines, through lock files in the work directory), then averaged into the data set.
#include <mpi.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <iostream>
#include <map>
#include <memory>
#include <set>
#include <sstream>

#include "commands.hpp"
#include "nanopress/dem/campaign.hpp"
#include "nanopress/dem/curve.hpp"
#include "nanopress/dem/curve_average.hpp"
#include "nanopress/dem/hdf5_io.hpp"
#include "nanopress/dem/process.hpp"
#include "nanopress/version.hpp"

namespace nanopress::cli {

namespace {

using namespace nanopress::dem;

struct CampaignOptions {
  std::string file;
  bool dry_run = false;
  bool average_only = false;
  bool verbose = false;
  bool retry_failed = false;
};

/// Options the campaign sets itself for every run.
const std::set<std::string> campaign_owned = {"process", "seed", "output", "o", "csv", "resume", "threads",
                                              "input", "quiet", "q", "help", "h"};

/// Turns `subsection dem run` into command-line arguments, refusing unknown or campaign-owned
/// keys with the file, line and the allowed names.
std::vector<std::string> run_arguments(const CampaignSpec& spec) {
  CLI::App scratch;
  add_dem_commands(scratch);
  CLI::App* run = scratch.get_subcommand("dem")->get_subcommand("run");
  std::map<std::string, const CLI::Option*> known;
  for (const CLI::Option* opt : run->get_options()) {
    for (const std::string& name : opt->get_lnames())
      if (!campaign_owned.count(name)) known[name] = opt;
  }
  std::vector<std::string> args;
  for (const ParameterEntry& e : spec.run_options) {
    std::string key = e.key;
    for (char& c : key)
      if (c == ' ' || c == '_') c = '-';
    const std::string where = spec.source + ":" + std::to_string(e.line) + ": ";
    if (campaign_owned.count(key))
      throw std::invalid_argument(where + "'" + e.key + "' is set by the campaign for each run; remove it");
    const auto it = known.find(key);
    if (it == known.end()) {
      std::string allowed;
      for (const auto& k : known) allowed += (allowed.empty() ? "" : ", ") + k.first;
      throw std::invalid_argument(where + "unknown key '" + e.key + "' in 'subsection dem run' (allowed: " + allowed +
                                  ")");
    }
    if (it->second->get_expected_min() == 0) {  // a flag
      if (e.value == "true") args.push_back("--" + key);
      else if (e.value != "false")
        throw std::invalid_argument(where + "'" + e.key + "' = '" + e.value + "' must be true or false");
    } else {
      args.push_back("--" + key);
      args.push_back(e.value);
    }
  }
  return args;
}

std::string now_text() {
  std::time_t t = std::time(nullptr);
  char buf[64];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S UTC", std::gmtime(&t));
  return buf;
}

int count_done(const CampaignSpec& spec, const std::vector<CampaignTask>& tasks) {
  int n = 0;
  for (const CampaignTask& t : tasks) n += path_exists(campaign_paths(spec, t).curve);
  return n;
}

/// Runs one realization in this process through the `dem run` command itself, so a campaign
/// run is exactly what a user would get by hand.
void run_task(const CampaignSpec& spec, const CampaignTask& t, const std::vector<std::string>& extra, bool verbose) {
  const CampaignPaths paths = campaign_paths(spec, t);
  std::vector<std::string> args = {"nanopress", "dem", "run", "--process", t.process, "--seed",
                                   std::to_string(t.seed), "--output", paths.run_file, "--csv", paths.work_csv,
                                   "--resume", "--threads", std::to_string(spec.threads_per_run)};
  if (!verbose) args.push_back("--quiet");
  args.insert(args.end(), extra.begin(), extra.end());
  CLI::App app;
  add_dem_commands(app);
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  app.parse(int(argv.size()), argv.data());
  // the curve under runs/ marks the run as done: write it last, atomically
  write_text_file(paths.curve, read_text_file(paths.work_csv));
}

std::string sessions_path(const CampaignSpec& spec) { return spec.output_directory + "/sessions.csv"; }

void append_session(const CampaignSpec& spec, int ranks, int runs, double wall_seconds) {
  const std::string path = sessions_path(spec);
  std::string text = path_exists(path) ? read_text_file(path) : "finished_utc,host,ranks,threads_per_run,runs_completed,wall_seconds\n";
  char host[256] = "unknown";
  gethostname(host, sizeof host - 1);
  char line[512];
  std::snprintf(line, sizeof line, "%s,%s,%d,%d,%d,%.0f\n", now_text().c_str(), host, ranks, spec.threads_per_run, runs,
                wall_seconds);
  write_text_file(path, text + line);
}

void write_data_set(const CampaignSpec& spec, const std::vector<CampaignTask>& tasks, const std::string& file_text) {
  AverageSettings avg;
  avg.density_spacing = spec.density_spacing;
  avg.pressure_spacing = spec.pressure_spacing;
  for (const ParameterEntry& e : spec.run_options)
    if (e.key == "pmax") avg.p_max = std::stod(e.value);

  std::map<std::string, std::string> units;
  for (const CurveColumn& c : curve_columns()) units[c.name] = c.unit;

  const std::string h5_path = spec.output_directory + "/dem.h5";
  const std::string h5_tmp = h5_path + ".tmp";
  std::ostringstream table, per_run;
  per_run << "| process | seed | steps | rho(p_max) | rho unloaded | drho_u [density points] | run time [s] |\n"
          << "|---|---|---|---|---|---|---|\n";
  double total_seconds = 0;
  {
    h5::Object file = h5::create_file(h5_tmp);
    h5::attribute(file, "nanopress_version", nanopress::version);
    h5::attribute(file, "campaign_file", file_text);
    h5::attribute(file, "created", now_text());
    for (const std::string& name : spec.processes) {
      std::vector<CurveTable> runs;
      for (const CampaignTask& t : tasks) {
        if (t.process != name) continue;
        runs.push_back(read_curve_table(campaign_paths(spec, t).curve));
        const CurveTable& c = runs.back();
        const auto& rho = c.at("density");
        double rho_max = 0, secs = 0;
        for (double v : rho) rho_max = std::max(rho_max, v);
        // trimmed data sets (tests/data) may carry no timing column
        if (c.columns.count("seconds")) for (double v : c.at("seconds")) secs += v;
        else secs = std::nan("");
        if (std::isfinite(secs)) total_seconds += secs;
        char line[256];
        std::snprintf(line, sizeof line, "| %s | %llu | %zu | %.4f | %.4f | %.2f | %.0f |\n", name.c_str(),
                      static_cast<unsigned long long>(t.seed), c.rows() - 1, rho_max, rho.back(),
                      100.0 * (rho_max - rho.back()), secs);
        per_run << line;
      }
      const CurveTable mean = average_curves(runs, avg);
      const Process p = Process::parse(name);
      write_text_file(spec.output_directory + "/" + p.file_tag() + ".csv", averaged_csv(mean));
      h5::Object g = h5::create_group(file, p.file_tag());
      h5::attribute(g, "process", name);
      h5::attribute(g, "kappa_x", p.kappa_x);
      h5::attribute(g, "kappa_y", p.kappa_y);
      h5::attribute(g, "gamma_over_eps", p.gamma_over_eps());
      h5::attribute(g, "I3", p.third_invariant());
      h5::attribute(g, "realizations", double(runs.size()));
      std::string unit_list;
      for (const std::string& col : mean.names) {
        h5::write(g, col, mean.columns.at(col));
        std::string base = col.size() > 4 && col.compare(col.size() - 4, 4, "_sem") == 0 ? col.substr(0, col.size() - 4) : col;
        if (units.count(base)) unit_list += col + ": " + units[base] + "; ";
      }
      h5::attribute(g, "units", unit_list);
      const auto& dens = mean.at("density");
      const auto& dens_sem = mean.at("density_sem");
      const auto& ph = mean.at("phase");
      std::size_t i_pmax = 0;
      for (std::size_t i = 0; i < ph.size(); ++i)
        if (ph[i] == 0.0) i_pmax = i;
      char line[256];
      std::snprintf(line, sizeof line, "| %s | %zu | %.4f ± %.4f | %.4f ± %.4f | %.2f |\n", name.c_str(), runs.size(),
                    dens[i_pmax], dens_sem[i_pmax], dens.back(), dens_sem.back(), 100.0 * (dens[i_pmax] - dens.back()));
      table << line;
    }
  }
  if (std::rename(h5_tmp.c_str(), h5_path.c_str()) != 0) throw std::runtime_error("cannot write '" + h5_path + "'");

  std::ostringstream readme;
  readme << "# DEM campaign data set\n\n"
         << "Written by `nanopress dem campaign` (nanopress " << nanopress::version << ") on " << now_text()
         << " from `" << spec.source << "`. Do not edit by hand: rerun the campaign (completed runs are kept\n"
         << "under `runs/` and skipped, so rerunning only averages again).\n\n"
         << "- `<process>.csv`: averages over the realizations, one file per process (`kx0_ky0.5` = \"0:0.5\"). "
         << "Loading rows on a density grid (spacing " << spec.density_spacing
         << "), then one row at p_z = p_max, then unloading rows on a p_z grid (spacing " << spec.pressure_spacing
         << " GPa). Each quantity has a `<name>_sem` column (standard error of the mean over `realizations`). "
         << "Units and signs as the DEM curves (docs/dem.md): stresses in GPa, compression positive; strains "
         << "logarithmic, compression negative; `dp_*_ela` are the elastic-probe increments of one strain step.\n"
         << "- `dem.h5`: the same, one group per process with attributes (process, kappa_x, kappa_y, gamma_over_eps, I3, "
         << "realizations, units), and the campaign file as a root attribute.\n"
         << "- `runs/<process>_seed<k>.csv.gz`: every realization's full curve (the `dem run` CSV).\n\n"
         << "## Command\n\n```\nnanopress dem campaign " << spec.source << "\n```\n\n"
         << "Total run time of all runs: " << std::lround(total_seconds) << " s of run time (sum over runs";
  if (spec.threads_per_run > 0) readme << ", " << spec.threads_per_run << " thread(s) each";
  readme << ")";
  if (path_exists(sessions_path(spec))) {
    std::istringstream lines(read_text_file(sessions_path(spec)));
    std::string line;
    std::getline(lines, line);  // header; wall_seconds is the last column
    double wall = 0;
    int count = 0;
    while (std::getline(lines, line))
      if (!line.empty()) {
        wall += std::stod(line.substr(line.rfind(',') + 1));
        ++count;
      }
    readme << "; wall time " << std::lround(wall) << " s over " << count
           << " campaign session(s) (`sessions.csv`: date, host, ranks, runs completed, wall time of each)";
  }
  readme << ".\n\n## Averages at p_max and after unloading\n\n"
         << "| process | realizations | rho(p_max) | rho unloaded | drho_u [density points] |\n|---|---|---|---|---|\n"
         << table.str() << "\n## Runs\n\n" << per_run.str() << "\n## Campaign file\n\n```\n" << file_text << "```\n";
  write_text_file(spec.output_directory + "/README.md", readme.str());
}

void run_campaign(const CampaignOptions& o) {
  int initialized = 0;
  MPI_Initialized(&initialized);
  if (!initialized) MPI_Init(nullptr, nullptr);
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  int failures = 0;
  try {
    const CampaignSpec spec = read_campaign_file(o.file);
    const std::vector<std::string> extra = run_arguments(spec);
    {  // the values of 'subsection dem run' too, once, before any run starts (or is marked failed)
      std::vector<std::string> probe = {"--process", spec.processes.front()};
      probe.insert(probe.end(), extra.begin(), extra.end());
      try {
        check_dem_run_arguments(probe);
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(o.file + ": subsection dem run: " + e.what());
      }
    }
    const std::vector<CampaignTask> tasks = campaign_tasks(spec);
    const std::string file_text = read_text_file(o.file);
    if (o.dry_run) {
      if (rank == 0) {
        for (const CampaignTask& t : tasks) {
          const CampaignPaths p = campaign_paths(spec, t);
          const char* state = path_exists(p.curve) ? "done" : path_exists(p.failed) ? "failed" : path_exists(p.lock) ? "locked"
                              : path_exists(p.run_file + ".checkpoint") ? "checkpoint" : "to do";
          std::printf("%-28s %-10s %s\n", t.tag.c_str(), state, p.curve.c_str());
        }
        std::printf("%d of %zu runs done\n", count_done(spec, tasks), tasks.size());
      }
    } else {
      make_directories(spec.output_directory + "/runs");
      make_directories(spec.work_directory);
      if (o.retry_failed && rank == 0)
        for (const CampaignTask& t : tasks) {
          const CampaignPaths p = campaign_paths(spec, t);
          std::remove(p.failed.c_str());
        }
      MPI_Barrier(MPI_COMM_WORLD);
      const auto start = std::chrono::steady_clock::now();
      int done_here = 0;
      if (!o.average_only) {
        for (const CampaignTask& t : tasks) {
          const CampaignPaths paths = campaign_paths(spec, t);
          if (path_exists(paths.curve) || path_exists(paths.failed) || !try_lock(paths.lock)) continue;
          if (path_exists(paths.curve)) {  // finished by another rank between the two checks
            unlock(paths.lock);
            continue;
          }
          const auto t0 = std::chrono::steady_clock::now();
          std::printf("[rank %d/%d] %s: start %s\n", rank, size, now_text().c_str(), t.tag.c_str());
          std::fflush(stdout);
          try {
            run_task(spec, t, extra, o.verbose);
            ++done_here;
          } catch (const std::exception& e) {
            ++failures;
            std::fprintf(stderr, "[rank %d] run %s failed: %s\n", rank, t.tag.c_str(), e.what());
            // no other rank retries it in this session; --retry-failed clears the marker
            write_text_file(paths.failed, std::string(e.what()) + "\n");
          }
          unlock(paths.lock);
          const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          const double since = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
          const int done = count_done(spec, tasks);
          char left[64] = "?";
          if (done_here > 0)
            std::snprintf(left, sizeof left, "%.0f", since / done_here * double(int(tasks.size()) - done) / size / 60.0);
          std::printf("[rank %d/%d] done %s in %.0f s; campaign %d of %zu runs, ~%s min left\n", rank, size,
                      t.tag.c_str(), secs, done, tasks.size(), left);
          std::fflush(stdout);
        }
      }
      int done_everywhere = 0;
      MPI_Reduce(&done_here, &done_everywhere, 1, MPI_INT, MPI_SUM, 0, MPI_COMM_WORLD);
      if (rank == 0) {
        const int done = count_done(spec, tasks);
        const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        // every session that ran something leaves a line, so the data set says how long it took
        // in all, across sittings and machines
        if (done_everywhere > 0) append_session(spec, size, done_everywhere, wall);
        if (done == int(tasks.size())) {
          write_data_set(spec, tasks, file_text);
          std::printf("campaign complete: %zu runs; averaged curves, dem.h5 and README.md in %s/\n", tasks.size(),
                      spec.output_directory.c_str());
        } else {
          std::printf("campaign: %d of %zu runs done (others are running elsewhere or failed); averaging waits for "
                      "all of them\n", done, tasks.size());
        }
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "nanopress: error: %s\n", e.what());
    failures = 1;
    int local = failures, any = 0;
    MPI_Allreduce(&local, &any, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
    if (!initialized) MPI_Finalize();
    std::exit(1);
  }
  int any = 0;
  MPI_Allreduce(&failures, &any, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  if (!initialized) MPI_Finalize();
  if (any) throw std::runtime_error("some campaign runs failed (see above; <work>/<run>.failed keeps the reason); rerun with --retry-failed after fixing the cause");
}

}  // namespace

void add_dem_campaign_command(CLI::App* dem) {
  CLI::App* c = dem->add_subcommand(
      "campaign", "processes x realizations of `dem run` across MPI ranks, resumable, then averaged (data/dem/)");
  auto o = std::make_shared<CampaignOptions>();
  c->add_option("file", o->file, "campaign parameter file (examples/campaign_paper.prm)")->required();
  c->add_flag("--dry-run", o->dry_run, "list the runs and their state (done, locked, checkpoint, to do)");
  c->add_flag("--average-only", o->average_only, "do not run anything; average the completed runs");
  c->add_flag("--verbose,-v", o->verbose, "show each run's progress lines");
  c->add_flag("--retry-failed", o->retry_failed, "run again the runs that failed in an earlier session");
  c->callback([o]() { run_campaign(*o); });
}

}  // namespace nanopress::cli
