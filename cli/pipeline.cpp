// `nanopress pipeline [FILE]`: DEM data set -> calibration -> point-driver check against the
// DEM -> pressing scenes -> report, each stage skipped while its inputs are unchanged.
#include <algorithm>
#include <chrono>
#include <fstream>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "nanopress/constitutive/calibration_data.hpp"
#include "nanopress/dem/parameter_file.hpp"
#include "nanopress/dem/process.hpp"
#include "nanopress/version.hpp"
#include "pipeline_stage.hpp"

namespace fs = std::filesystem;

namespace nanopress::cli {

namespace {

const char* const python = "/usr/bin/python3";

/// What a pipeline file sets (examples/pipeline.prm documents every key).
struct PipelineSpec {
  std::string source = "(built-in default)";
  std::string output_directory = "results";
  std::vector<std::string> stages = {"dem", "calibrate", "point", "press", "report"};
  // dem
  std::string data_directory = "data/dem";
  std::string campaign_file;
  int campaign_ranks = 1;
  // calibrate
  int bootstrap = 100;
  int bootstrap_seed = 1;
  /// Nelder-Mead evaluations of the joint refinement (`calibrate --refine`; 0: the sequential fit)
  int refine = -1;  ///< -1: calibrate's own default
  /// the flow rule the model is fitted for (`calibrate --flow-direction`): secant, the one the
  /// press stage's scenes integrate, so that the parts spring back as the calibration does (the
  /// point stage runs the model's own rule); implicit, the paper's, for a model the point driver
  /// compares under the paper's definition (docs/material.md, "Flow direction": fitted for
  /// itself, each rule meets the DEM alike; the scenes with an implicit-fitted model unload their
  /// homogeneous "0;0" 0.003 denser)
  std::string flow_direction = "secant";
  /// The paper's seven iso-lines with the top one at 0.626 instead of 0.627 (the committed data
  /// set's "1;1" ends at rho_plast = 0.6267, and p_a must cover every level), and 0.50, 0.53 below
  /// them, where the apex steepness is calibrated (docs/material.md); as
  /// scripts/regenerate_from_dem_data.sh.
  std::string levels = "0.50, 0.53, 0.55, 0.58, 0.60, 0.61, 0.617, 0.622, 0.626";
  // point
  std::vector<std::string> point_processes;  ///< empty: every averaged process of the data set
  std::string point_model = "calibrated";
  /// The averaged curves sit on a density grid, so the step is not the DEM's: the material is
  /// integrated to first order in it (docs/material.md), and 0.0005 keeps that error small.
  double point_strain_step = 0.0005;
  // press
  std::vector<std::string> scenes = {"examples/die_single_action.prm", "examples/die_double_action.prm",
                                     "examples/isostatic_cylinder.prm"};
  /// The model of this run's calibration: with the scenes' default secant flow direction
  /// (docs/material.md, "Flow direction") it presses the friction scenes too (with the paper's
  /// implicit one its return mapping failed at the die wall). `model = paper` presses with the
  /// paper's coefficients and our p_a table instead.
  std::string press_model = "calibrated";
  std::vector<std::string> press_overrides;
};

std::vector<std::string> split_list(const std::string& text, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, sep)) {
    const auto b = item.find_first_not_of(" \t");
    if (b == std::string::npos) continue;
    out.push_back(item.substr(b, item.find_last_not_of(" \t") - b + 1));
  }
  return out;
}

int parse_int(const std::string& where, const std::string& key, const std::string& value, int lo, int hi) {
  std::size_t used = 0;
  int v = 0;
  try {
    v = std::stoi(value, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != value.size() || value.empty() || v < lo || v > hi)
    throw std::invalid_argument(where + "'" + key + "' = '" + value + "' must be an integer in [" + std::to_string(lo) +
                                ", " + std::to_string(hi) + "]");
  return v;
}

PipelineSpec read_pipeline_file(const std::string& path) {
  PipelineSpec s;
  s.source = path;
  const dem::ParameterFile file = dem::read_parameter_file(path);
  const std::map<std::string, std::set<std::string>> allowed = {
      {"", {"output directory", "stages"}},
      {"dem", {"data directory", "campaign file", "campaign ranks"}},
      {"calibrate", {"bootstrap", "bootstrap seed", "levels", "refine", "flow direction"}},
      {"point", {"processes", "model", "strain step"}},
      {"press", {"scenes", "model", "overrides"}},
  };
  const std::set<std::string> stage_names = {"dem", "calibrate", "point", "press", "report"};
  for (const dem::ParameterEntry& e : file.entries) {
    const std::string where = file.where(e);
    const auto sec = allowed.find(e.section);
    if (sec == allowed.end())
      throw std::invalid_argument(where + "unknown subsection '" + e.section + "' (allowed: dem, calibrate, point, press)");
    if (!sec->second.count(e.key)) {
      std::string list;
      for (const std::string& k : sec->second) list += (list.empty() ? "" : ", ") + k;
      throw std::invalid_argument(where + "unknown key '" + e.key + "'" +
                                  (e.section.empty() ? "" : " in subsection '" + e.section + "'") + " (allowed: " + list + ")");
    }
    const std::string id = e.section + "/" + e.key;
    if (id == "/output directory") {
      if (e.value.empty()) throw std::invalid_argument(where + "'output directory' must not be empty");
      s.output_directory = e.value;
    } else if (id == "/stages") {
      s.stages = split_list(e.value, ',');
      for (const std::string& st : s.stages)
        if (!stage_names.count(st))
          throw std::invalid_argument(where + "unknown stage '" + st + "' in 'stages' (allowed: dem, calibrate, point, press, report)");
    } else if (id == "dem/data directory") {
      s.data_directory = e.value;
    } else if (id == "dem/campaign file") {
      s.campaign_file = e.value;
    } else if (id == "dem/campaign ranks") {
      s.campaign_ranks = parse_int(where, e.key, e.value, 1, 1024);
    } else if (id == "calibrate/bootstrap") {
      s.bootstrap = parse_int(where, e.key, e.value, 0, 100000);
    } else if (id == "calibrate/bootstrap seed") {
      s.bootstrap_seed = parse_int(where, e.key, e.value, 0, 1 << 30);
    } else if (id == "calibrate/refine") {
      s.refine = e.value.empty() ? -1 : parse_int(where, e.key, e.value, 0, 100000);
    } else if (id == "calibrate/flow direction") {
      if (e.value != "implicit" && e.value != "secant")
        throw std::invalid_argument(where + "'flow direction' = '" + e.value + "' (allowed: implicit, secant)");
      s.flow_direction = e.value;
    } else if (id == "calibrate/levels") {
      s.levels = e.value;
    } else if (id == "point/processes") {
      s.point_processes = split_list(e.value, ',');
      for (const std::string& p : s.point_processes) {
        try {
          dem::Process::parse(p);
        } catch (const std::exception& ex) {
          throw std::invalid_argument(where + "'processes': " + ex.what());
        }
      }
    } else if (id == "point/strain step") {
      std::size_t used = 0;
      double v = std::nan("");
      try {
        v = std::stod(e.value, &used);
      } catch (const std::exception&) {
      }
      if (used != e.value.size() || !(v > 0 && v <= 0.05))
        throw std::invalid_argument(where + "'strain step' = '" + e.value + "' must be a number in (0, 0.05]");
      s.point_strain_step = v;
    } else if (id == "point/model" || id == "press/model") {
      (e.section == "point" ? s.point_model : s.press_model) = e.value;
    } else if (id == "press/scenes") {
      s.scenes = split_list(e.value, ',');
    } else if (id == "press/overrides") {
      s.press_overrides = split_list(e.value, ';');
      for (const std::string& o : s.press_overrides)
        if (o.find('/') == std::string::npos || o.find('=') == std::string::npos)
          throw std::invalid_argument(where + "'overrides' entry '" + o + "' must read Section/Entry=value");
    }
  }
  return s;
}

struct PipelineOptions {
  std::string file;
  std::string output;
  bool force = false;
  bool dry_run = false;
  bool quiet = false;
  bool verbose = false;
};

std::string now_text() {
  std::time_t t = std::time(nullptr);
  char buf[64];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S UTC", std::gmtime(&t));
  return buf;
}

/// Seconds each stage took the last time it ran here, for the "time left" estimate.
std::map<std::string, double> previous_durations(const std::string& summary_path) {
  std::map<std::string, double> out;
  if (!fs::exists(summary_path)) return out;
  try {
    std::ifstream in(summary_path);
    const nlohmann::json j = nlohmann::json::parse(in);
    for (const auto& [name, secs] : j.at("durations").items()) out[name] = secs.get<double>();
  } catch (const std::exception&) {
    // an unreadable summary only costs the estimate
  }
  return out;
}

std::string minutes_text(double seconds) {
  char buf[32];
  if (seconds < 90) std::snprintf(buf, sizeof buf, "%.0f s", seconds);
  else std::snprintf(buf, sizeof buf, "%.1f min", seconds / 60);
  return buf;
}

/// Averaged curves of the data set: `<tag>.csv` next to `runs/`.
std::vector<std::string> averaged_curves(const std::string& data) {
  std::vector<std::string> out;
  if (!fs::is_directory(data)) return out;
  for (const auto& e : fs::directory_iterator(data))
    // <tag>.csv with tag kx<..>_ky<..>; other CSV files (sessions.csv) are not curves
    if (e.is_regular_file() && e.path().extension() == ".csv" && e.path().stem().string().rfind("kx", 0) == 0 &&
        e.path().stem().string().find("_ky") != std::string::npos)
      out.push_back(e.path().string());
  std::sort(out.begin(), out.end());
  return out;
}

/// A number as the `--set` and option values of the stages write it.
std::string number_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.12g", v);
  return buf;
}

/// The fill density of the data set: the lowest first-row `density` of its averaged curves (0 if
/// none can be read). The DEM poured its powder there; the calibrated p_a table starts just
/// above it, and below it p_a is an extrapolation (on a 400-particle set filled at 0.34, the
/// table's first slope put p_a(0.24) at 1e-13 GPa, where a die pressed from 0.24 cut at once).
double data_fill_density(const std::vector<std::string>& curves) {
  double fill = 0.0;
  for (const std::string& path : curves) {
    try {
      const constitutive::calibration::Table t = constitutive::calibration::read_csv(path);
      if (!t.has("density") || t.rows() == 0) continue;
      const double rho = t.at("density").front();
      if (rho > 0.0 && rho < 1.0 && (fill == 0.0 || rho < fill)) fill = rho;
    } catch (const std::invalid_argument&) {
      // a curve the calibration cannot read either: that stage reports it, with file and line
    }
  }
  return fill;
}

/// The mesh file of a scene, resolved like every other resource, so a scene runs from anywhere.
std::string scene_mesh_file(const std::string& scene) {
  const dem::ParameterFile f = dem::read_parameter_file(scene);
  for (const dem::ParameterEntry& e : f.entries)
    if (e.key == "Mesh file" && !e.value.empty()) return resource_path(e.value);
  return "";
}

class Pipeline {
 public:
  Pipeline(PipelineSpec spec, PipelineOptions options) : spec_(std::move(spec)), o_(std::move(options)) {
    if (!o_.output.empty()) spec_.output_directory = o_.output;
    verbosity_ = o_.quiet ? Verbosity::quiet : o_.verbose ? Verbosity::verbose : Verbosity::normal;
    out_ = spec_.output_directory;
    exe_ = self_executable();
    ContentHash h;
    h.add(nanopress::version).add_file(exe_);
    code_hash_ = h.hex();
  }

  void run() {
    if (!o_.dry_run) fs::create_directories(out_);
    const std::string summary = out_ + "/pipeline.json";
    const auto previous = previous_durations(summary);
    const auto t0 = std::chrono::steady_clock::now();
    // Stages are built one at a time: each hash needs the results of the stages before it.
    std::vector<std::string> order;
    for (const char* name : {"dem", "calibrate", "point", "press", "report"})
      if (enabled(name)) order.push_back(name);
    if (!o_.dry_run) say("nanopress pipeline: " + spec_.source + " -> " + out_ + "/ (stages: " + join(order) + ")");
    for (std::size_t i = 0; i < order.size(); ++i) {
      const std::string& name = order[i];
      double left = 0;
      bool known = true;
      for (std::size_t k = i; k < order.size(); ++k) {
        const auto it = previous.find(order[k]);
        if (it == previous.end()) known = false;
        else left += it->second;
      }
      for (Stage& st : make_stage(name)) {
        const bool fresh = !o_.force && stage_up_to_date(st);
        if (o_.dry_run) {
          std::printf("%-32s %s\n", st.name.c_str(), fresh ? "up to date" : "would run");
          results_.push_back({st.name, st.hash, false, 0.0});
          continue;
        }
        say("[" + std::to_string(i + 1) + "/" + std::to_string(order.size()) + "] " + st.name +
            (fresh ? ": inputs unchanged, skipped" : ": running" + (known && left > 0 ? " (pipeline: about " + minutes_text(left) + " left, from the last run)" : std::string())));
        const StageResult r = run_stage(st, o_.force);
        if (r.ran) say("    " + st.name + " done in " + minutes_text(r.seconds));
        results_.push_back(r);
        write_summary(summary, previous);
      }
    }
    if (o_.dry_run) return;
    const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    say("pipeline done in " + minutes_text(total) + (enabled("report") ? "; report: " + out_ + "/report/index.html" : ""));
    if (o_.quiet && enabled("report")) std::printf("%s/report/index.html\n", out_.c_str());
  }

 private:
  bool enabled(const std::string& name) const {
    return std::find(spec_.stages.begin(), spec_.stages.end(), name) != spec_.stages.end();
  }
  static std::string join(const std::vector<std::string>& v) {
    std::string s;
    for (const std::string& x : v) s += (s.empty() ? "" : ", ") + x;
    return s;
  }
  void say(const std::string& line) const {
    if (verbosity_ != Verbosity::quiet) std::cout << line << std::endl;
  }
  std::string hash_of(const std::string& stage) const {
    for (const StageResult& r : results_)
      if (r.name == stage) return r.hash;
    return "";
  }
  std::string data_directory() const {
    return spec_.campaign_file.empty() ? resource_path(spec_.data_directory) : campaign_output_;
  }
  /// "calibrated" (this run's calibration), "paper" (the shipped file) or a path.
  std::string model_path(const std::string& which) const {
    if (which == "calibrated") {
      if (!enabled("calibrate"))
        throw std::invalid_argument(spec_.source + ": model = calibrated needs the calibrate stage (or set model = paper or a file)");
      return out_ + "/calibrate/model.json";
    }
    if (which == "paper") return resource_path("data/models/paper.json");
    if (!fs::exists(resource_path(which))) throw std::invalid_argument(spec_.source + ": model file '" + which + "' not found");
    return resource_path(which);
  }
  std::string model_hash(const std::string& which) const {
    return which == "calibrated" ? hash_of("calibrate") : ContentHash().add_file(model_path(which)).hex();
  }

  std::vector<Stage> make_stage(const std::string& name) {
    if (name == "dem") return {dem_stage()};
    if (name == "calibrate") return {calibrate_stage()};
    if (name == "point") return {point_stage()};
    if (name == "press") return press_stages();
    return {report_stage()};
  }

  Stage dem_stage() {
    if (!spec_.campaign_file.empty()) {
      const std::string file = resource_path(spec_.campaign_file);
      const dem::ParameterFile f = dem::read_parameter_file(file);
      campaign_output_ = "data/dem";
      for (const dem::ParameterEntry& e : f.entries)
        if (e.section.empty() && e.key == "output directory") campaign_output_ = e.value;
      // The campaign skips its completed runs itself, so running it is cheap once done.
      std::vector<std::string> argv = {exe_, "dem", "campaign", file};
      if (spec_.campaign_ranks > 1)
        argv = {"/usr/bin/mpirun", "--allow-run-as-root", "--bind-to", "none", "-np", std::to_string(spec_.campaign_ranks), exe_, "dem", "campaign", file};
      if (!o_.dry_run) run_logged(argv, out_ + "/campaign.log", verbosity_);
    }
    const std::string data = data_directory();
    const std::vector<std::string> curves = averaged_curves(data);
    if (curves.empty())
      throw std::invalid_argument("DEM data set '" + data + "' has no averaged curves (<process>.csv); run `nanopress dem campaign` first or set 'data directory'");
    ContentHash h;
    h.add("dem").add(code_hash_).add_file(resource_path("scripts/dem_validation.py"));
    h.add_tree(data);
    Stage st{"dem", out_ + "/dem", h.hex(), {out_ + "/dem/summary.json"}, {}};
    st.work = [this, data, curves](const std::string& log) {
      nlohmann::json summary;
      summary["data_directory"] = data;
      for (const std::string& c : curves) summary["averaged_curves"].push_back(fs::path(c).filename().string());
      if (fs::exists(data + "/README.md")) summary["data_readme"] = data + "/README.md";
      // its table goes to the log and the report, not the terminal
      run_logged({python, resource_path("scripts/dem_validation.py"), "--data", data, "--figures", out_ + "/dem"}, log,
                 verbosity_ == Verbosity::verbose ? Verbosity::verbose : Verbosity::quiet);
      write_file_atomically(out_ + "/dem/summary.json", summary.dump(2) + "\n");
    };
    return st;
  }

  Stage calibrate_stage() {
    const std::string data = data_directory();
    ContentHash h;
    h.add("calibrate").add(code_hash_).add(hash_of("dem")).add_tree(data).add_file(resource_path("scripts/calibration_figures.py"));
    h.add(std::to_string(spec_.bootstrap)).add(std::to_string(spec_.bootstrap_seed)).add(spec_.levels);
    h.add(std::to_string(spec_.refine)).add(spec_.flow_direction);
    const std::string dir = out_ + "/calibrate";
    Stage st{"calibrate", dir, h.hex(), {dir + "/model.json", dir + "/calibration.md"}, {}};
    st.work = [this, data, dir](const std::string& log) {
      std::vector<std::string> argv = {exe_, "calibrate", "--data", data, "--out", dir + "/model.json", "--report",
                                       dir + "/calibration.md", "--figures", dir + "/figures", "--bootstrap",
                                       std::to_string(spec_.bootstrap), "--seed", std::to_string(spec_.bootstrap_seed)};
      if (spec_.refine >= 0) argv.insert(argv.end(), {"--refine", std::to_string(spec_.refine)});
      argv.insert(argv.end(), {"--flow-direction", spec_.flow_direction});
      if (!spec_.levels.empty()) {
        argv.push_back("--levels");
        for (const std::string& l : split_list(spec_.levels, ',')) argv.push_back(l);
      }
      run_logged(argv, log, verbosity_);
      run_logged({python, resource_path("scripts/calibration_figures.py"), dir + "/figures"}, log, verbosity_);
    };
    return st;
  }

  Stage point_stage() {
    const std::string data = data_directory();
    std::vector<std::string> curves;
    if (spec_.point_processes.empty()) {
      curves = averaged_curves(data);
    } else {
      for (const std::string& p : spec_.point_processes) {
        const std::string c = data + "/" + dem::Process::parse(p).file_tag() + ".csv";
        if (!fs::exists(c)) throw std::invalid_argument(spec_.source + ": [point] process '" + p + "' has no averaged curve '" + c + "'");
        curves.push_back(c);
      }
    }
    const std::string model = model_path(spec_.point_model);
    ContentHash h;
    h.add("point").add(code_hash_).add(model_hash(spec_.point_model)).add(std::to_string(spec_.point_strain_step));
    for (const std::string& c : curves) h.add_file(c);
    const std::string dir = out_ + "/point";
    std::vector<std::string> outputs;
    for (const std::string& c : curves) outputs.push_back(dir + "/" + fs::path(c).stem().string() + ".csv");
    Stage st{"point", dir, h.hex(), outputs, {}};
    st.work = [this, curves, model, dir](const std::string& log) {
      const auto t0 = std::chrono::steady_clock::now();
      const std::string step = number_text(spec_.point_strain_step);
      for (std::size_t i = 0; i < curves.size(); ++i) {
        const std::string tag = fs::path(curves[i]).stem().string();
        // each comparison's output is its own table (<tag>.txt, read by the report); log.txt lists them
        run_logged({exe_, "point", "--model", model, "--compare", curves[i], "--compare-out", dir + "/" + tag, "--strain-step", step},
                   dir + "/" + tag + ".txt", Verbosity::quiet);
        std::ofstream(log, std::ios::app) << tag << ": " << dir << "/" << tag << ".txt\n";
        const double spent = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        say("    point " + std::to_string(i + 1) + "/" + std::to_string(curves.size()) + " " + tag + " (about " +
            minutes_text(spent / double(i + 1) * double(curves.size() - i - 1)) + " left in this stage)");
      }
    };
    return st;
  }

  std::vector<Stage> press_stages() {
    std::vector<Stage> out;
    const std::string model = model_path(spec_.press_model);
    const double fill = data_fill_density(averaged_curves(data_directory()));
    for (const std::string& scene_name : spec_.scenes) {
      const std::string scene = resource_path(scene_name);
      if (!fs::exists(scene)) throw std::invalid_argument(spec_.source + ": [press] scene file '" + scene_name + "' not found");
      const std::string stem = fs::path(scene).stem().string();
      const std::string dir = out_ + "/press/" + stem;
      // the scene's own Model entry could name the elastic check material: this stage presses the powder
      std::vector<std::string> sets = {"Material/Model=nanopowder", "Material/Model file=" + model, "Scene/Output directory=" + dir, "Scene/Output name=" + stem};
      // pressed from the powder the DEM poured (the scene's fill is the model's business only
      // within the calibrated range); `overrides` below can still set another
      if (fill > 0.0) sets.push_back("Material/Initial density=" + number_text(fill));
      const std::string mesh = scene_mesh_file(scene);
      if (!mesh.empty()) sets.push_back("Geometry/Mesh file=" + mesh);
      sets.insert(sets.end(), spec_.press_overrides.begin(), spec_.press_overrides.end());
      ContentHash h;
      h.add("press").add(code_hash_).add(model_hash(spec_.press_model)).add_file(scene).add_file(resource_path("scripts/plot_press.py"));
      if (!mesh.empty()) h.add_file(mesh);
      for (const std::string& s : sets) h.add(s);
      Stage st{"press/" + stem, dir, h.hex(), {dir + "/" + stem + ".csv"}, {}};
      st.work = [this, scene, sets, dir, stem](const std::string& log) {
        std::vector<std::string> argv = {exe_, "press", scene};
        for (const std::string& s : sets) {
          argv.push_back("--set");
          argv.push_back(s);
        }
        run_logged(argv, log, verbosity_);
        run_logged({python, resource_path("scripts/plot_press.py"), dir + "/" + stem}, log, verbosity_);
      };
      out.push_back(std::move(st));
    }
    return out;
  }

  Stage report_stage() {
    ContentHash h;
    h.add("report").add(code_hash_).add_file(resource_path("scripts/pipeline_report.py"));
    for (const StageResult& r : results_) h.add(r.name).add(r.hash);
    const std::string dir = out_ + "/report";
    Stage st{"report", dir, h.hex(), {dir + "/index.html", dir + "/report.md"}, {}};
    st.work = [this](const std::string& log) {
      write_summary(out_ + "/pipeline.json", previous_durations(out_ + "/pipeline.json"));
      run_logged({python, resource_path("scripts/pipeline_report.py"), out_}, log, verbosity_);
    };
    return st;
  }

  void write_summary(const std::string& path, const std::map<std::string, double>& previous) const {
    nlohmann::json j;
    j["version"] = nanopress::version;
    j["command"] = "nanopress pipeline" + (o_.file.empty() ? std::string() : " " + o_.file);
    j["pipeline_file"] = spec_.source;
    j["written"] = now_text();
    j["code_hash"] = code_hash_;
    nlohmann::json& s = j["settings"];
    s["output directory"] = spec_.output_directory;
    s["data directory"] = data_directory();
    s["campaign file"] = spec_.campaign_file;
    s["bootstrap"] = spec_.bootstrap;
    s["point model"] = spec_.point_model;
    s["press model"] = spec_.press_model;
    s["scenes"] = spec_.scenes;
    s["press overrides"] = spec_.press_overrides;
    j["stages"] = nlohmann::json::array();
    // Run time of each top-level stage the last time it really ran (press sums its scenes), for
    // the next run's "time left".
    std::map<std::string, double> ran_seconds;
    std::set<std::string> skipped;
    for (const StageResult& r : results_) {
      j["stages"].push_back({{"name", r.name}, {"status", r.ran ? "ran" : "skipped"}, {"seconds", r.seconds}, {"hash", r.hash}});
      const std::string top = r.name.substr(0, r.name.find('/'));
      if (r.ran) ran_seconds[top] += r.seconds;
      else skipped.insert(top);
    }
    nlohmann::json& durations = j["durations"];
    for (const auto& [name, secs] : previous) durations[name] = secs;
    for (const auto& [name, secs] : ran_seconds)
      durations[name] = skipped.count(name) && previous.count(name) ? std::max(secs, previous.at(name)) : secs;
    write_file_atomically(path, j.dump(2) + "\n");
  }

  PipelineSpec spec_;
  PipelineOptions o_;
  Verbosity verbosity_ = Verbosity::normal;
  std::string out_, exe_, code_hash_, campaign_output_;
  std::vector<StageResult> results_;
};

}  // namespace

void add_pipeline_command(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "pipeline", "DEM data set -> calibration -> point check -> pressing scenes -> report (stages skip while unchanged)");
  auto o = std::make_shared<PipelineOptions>();
  cmd->add_option("file", o->file, "pipeline file (deal.II-style .prm, examples/pipeline.prm); none: the built-in default");
  cmd->add_option("-o,--output", o->output, "output directory (overrides the file's 'output directory'; default results)");
  cmd->add_flag("--force", o->force, "rerun every stage even if its inputs are unchanged");
  cmd->add_flag("--dry-run", o->dry_run, "check the file and list which stages would run, run nothing");
  cmd->add_flag("-q,--quiet", o->quiet, "print nothing but errors and the report path");
  cmd->add_flag("-v,--verbose", o->verbose, "also print the commands each stage runs");
  cmd->callback([o]() {
    const PipelineSpec spec = o->file.empty() ? PipelineSpec{} : read_pipeline_file(o->file);
    Pipeline(spec, *o).run();
  });
}

}  // namespace nanopress::cli
