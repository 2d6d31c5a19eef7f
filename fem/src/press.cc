// Scene files, MPI start-up and the CSV outputs of `nanopress press`.
#include <deal.II/base/mpi.h>
#include <deal.II/base/parameter_handler.h>
#include <deal.II/base/utilities.h>

#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <memory>
#include <iomanip>
#include <iostream>
#include <set>
#include <sstream>
#include <stdexcept>

#include "checkpoint.hpp"
#include "nanopress/fem/press.hpp"
#include "parameters.hpp"
#include "nanopress/common/atomic_write.hpp"
#include "solver.hpp"

namespace nanopress::fem {

namespace {

using nanopress::common::write_file_atomically;

void write_csv(const SceneResult& r, const SceneParameters& p) {
  const std::string base = p.output_directory + "/" + p.output_name;
  {
    std::ostringstream out;
    out << "step,phase,load,top_displacement,bottom_displacement,top_force,bottom_force,"
           "wall_force_z,wall_force_r,punch_pressure,applied_pressure,density,geometric_density,"
           "min_density,max_density,volume,height,radius,p_x,p_y,p_z,p,tau,eps_xx,eps_yy,eps_zz,"
           "plastic_fraction,newton_iterations,cuts,wall_time\n";
    out << std::setprecision(10);
    for (const auto& c : r.curve)
      out << c.step << ',' << c.phase << ',' << c.load << ',' << c.top_displacement << ','
          << c.bottom_displacement << ',' << c.top_force << ',' << c.bottom_force << ','
          << c.wall_force_z << ',' << c.wall_force_r << ',' << c.punch_pressure << ','
          << c.applied_pressure << ',' << c.mean_density << ',' << c.geometric_density << ','
          << c.min_density << ',' << c.max_density << ',' << c.volume << ',' << c.height << ','
          << c.radius << ',' << c.mean_p_dir[0] << ',' << c.mean_p_dir[1] << ',' << c.mean_p_dir[2]
          << ',' << c.mean_p << ',' << c.mean_tau << ',' << c.mean_eps[0] << ',' << c.mean_eps[1]
          << ',' << c.mean_eps[2] << ',' << c.plastic_fraction << ',' << c.newton_iterations << ','
          << c.cuts << ',' << c.wall_time << '\n';
    write_file_atomically(base + ".csv", out.str());
  }
  auto field = [&](const std::string& name, const std::vector<FieldSample>& f) {
    std::ostringstream out;
    out << "x,y,z,density,density_plast,p,tau,weight\n" << std::setprecision(8);
    for (const auto& s : f)
      out << s.x[0] << ',' << s.x[1] << ',' << s.x[2] << ',' << s.density << ',' << s.density_plast
          << ',' << s.p << ',' << s.tau << ',' << s.weight << '\n';
    write_file_atomically(base + name, out.str());
  };
  field("_field.csv", r.final_field);
  field("_maxload_field.csv", r.max_load_field);
  if (!r.wall_profile.empty()) {
    std::ostringstream out;
    out << "step,z,wall_pressure,wall_shear\n" << std::setprecision(8);
    for (const auto& w : r.wall_profile) out << w.step << ',' << w.z << ',' << w.pressure << ',' << w.shear << '\n';
    write_file_atomically(base + "_wall.csv", out.str());
  }
}

/// The identity of a scene in its checkpoints: every parameter value after the --set overrides
/// (deal.II's own listing, so that comments and layout of the file do not count) except the
/// entries that may change between a run and its resume (below), and the content of the files
/// that the scene reads (model, mesh).
std::uint64_t scene_hash(const dealii::ParameterHandler& prm, const SceneParameters& p) {
  // how often to checkpoint, how hard to try before stopping, how much to print: a run stopped
  // by too many cuts can be resumed with a larger Max cuts
  static const std::set<std::pair<std::string, std::string>> resumable = {
      {"Checkpoint", "Interval"}, {"Checkpoint", "Every increments"}, {"Solver", "Max cuts"},
      {"Solver", "Max Newton iterations"}, {"Solver", "Verbosity"}};
  std::ostringstream listing;
  prm.print_parameters(listing, dealii::ParameterHandler::ShortPRM);
  std::istringstream in(listing.str());
  std::string identity, section;
  for (std::string line; std::getline(in, line);) {
    const auto b = line.find_first_not_of(" \t");
    if (b == std::string::npos) continue;
    line = line.substr(b);
    if (line.rfind("subsection ", 0) == 0) section = line.substr(11);  // the scene's sections are flat
    else if (line == "end") section.clear();
    else if (line.rfind("set ", 0) == 0) {
      const auto eq = line.find('=');
      std::string key = line.substr(4, eq == std::string::npos ? std::string::npos : eq - 4);
      key.erase(key.find_last_not_of(" \t") + 1);
      if (resumable.count({section, key})) continue;
    }
    identity += line + '\n';
  }
  std::uint64_t h = fnv1a(identity);
  auto add_file = [&](const std::string& what, const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    std::ostringstream content;
    content << f.rdbuf();
    h = fnv1a(what + '\n' + content.str(), h);
  };
  if (p.model == "nanopowder") add_file("model file", p.model_file);
  if (p.shape == "file") add_file("mesh file", p.mesh_file);
  return h;
}

SceneResult run_and_write(dealii::ParameterHandler& prm, bool resume) {
  SceneParameters p = get_parameters(prm);
  p.resume = resume;
  p.scene_hash = scene_hash(prm, p);
  SceneResult r = run_scene(p, MPI_COMM_WORLD);
  const bool root = dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD) == 0;
  bool ok = true;
  std::string message;
  if (p.write_csv && root) try {
      write_csv(r, p);
    } catch (const std::exception& e) {
      ok = false;
      message = e.what();
    }
  throw_if_any_failed(ok, message, MPI_COMM_WORLD);  // the ranks stay together
  if (!r.success) {  // too many cuts: say where the increments done and the state are
    std::ostringstream m;
    m << r.message << ". ";
    if (p.write_csv)
      m << "The " << r.curve.size() << " converged increment(s) are in '" << p.output_directory << "/"
        << p.output_name << ".csv'";
    else
      m << "(Write csv = false: no CSV)";
    if (!r.checkpoint.empty())
      m << "; the last converged state is saved in '" << r.checkpoint
        << "': continue with --resume (Solver/Max cuts and Max Newton iterations may be raised for it)";
    throw std::runtime_error(m.str());
  }
  // only now that every output is written may the checkpoint go: a kill before this resumes
  if (p.checkpoints_on() || p.resume)
    CheckpointStore(p.checkpoint_folder(), p.scene_hash, MPI_COMM_WORLD).remove();
  return r;
}

/// "Loading/Target pressure=2" -> PRM text
std::string override_text(const std::string& o) {
  const auto eq = o.find('=');
  if (eq == std::string::npos) throw std::runtime_error("--set '" + o + "': expected Section/Entry=value");
  std::string path = o.substr(0, eq), value = o.substr(eq + 1);
  std::vector<std::string> parts;
  std::stringstream ss(path);
  for (std::string s; std::getline(ss, s, '/');) parts.push_back(s);
  std::string text;
  for (size_t i = 0; i + 1 < parts.size(); ++i) text += "subsection " + parts[i] + "\n";
  text += "set " + parts.back() + " = " + value + "\n";
  for (size_t i = 0; i + 1 < parts.size(); ++i) text += "end\n";
  return text;
}

/// deal.II's parser reports a bad entry with its whole exception text and a stack trace; the
/// user needs its "Additional information" (file, line, entry, value, allowed pattern).
[[noreturn]] void rethrow_short(const std::exception& e, const std::string& where) {
  std::string m = e.what();
  const auto a = m.find("Additional information:");
  if (a != std::string::npos) {
    const auto b = m.find("Stacktrace:", a);
    m = m.substr(a + 23, b == std::string::npos ? std::string::npos : b - a - 23);
  }
  std::string out;
  bool space = false;
  for (char c : m) {
    const bool ws = c == ' ' || c == '\n' || c == '\t' || c == '\r' || c == '-';
    if (ws && c != '-') {
      space = !out.empty();
      continue;
    }
    if (c == '-' && (out.empty() || out.back() == '-')) continue;  // the dashed rulers
    if (space) out += ' ';
    space = false;
    out += c;
  }
  throw std::runtime_error(where + ": " + out);
}

void parse_checked(dealii::ParameterHandler& prm, const std::string& file, const std::string& overrides) {
  try {
    if (!file.empty()) prm.parse_input(file);
  } catch (const std::exception& e) {
    rethrow_short(e, "scene file '" + file + "'");
  }
  try {
    if (!overrides.empty()) prm.parse_input_from_string(overrides);
  } catch (const std::exception& e) {
    rethrow_short(e, file.empty() ? std::string("scene text") : "--set on scene file '" + file + "'");
  }
}

}  // namespace

SceneResult run_scene_file(const std::string& prm_file, const std::string& overrides, bool resume) {
  if (!std::ifstream(prm_file)) throw std::runtime_error("scene file '" + prm_file + "' cannot be read");
  dealii::ParameterHandler prm;
  declare_parameters(prm);
  parse_checked(prm, prm_file, overrides);
  return run_and_write(prm, resume);
}

SceneResult run_scene_text(const std::string& prm_text, bool resume) {
  dealii::ParameterHandler prm;
  declare_parameters(prm);
  parse_checked(prm, "", prm_text);
  return run_and_write(prm, resume);
}

int run_press_command(int argc, char** argv, const std::string& prm_file,
                      const std::vector<std::string>& overrides, bool print_params, bool resume) {
  if (print_params) {
    print_parameters(std::cout);
    return 0;
  }
  int initialised = 0;
  MPI_Initialized(&initialised);
  std::unique_ptr<dealii::Utilities::MPI::MPI_InitFinalize> mpi;
  if (!initialised) mpi = std::make_unique<dealii::Utilities::MPI::MPI_InitFinalize>(argc, argv, 1);
  const bool root = dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD) == 0;
  try {
    std::string text;
    for (const auto& o : overrides) text += override_text(o);
    const SceneResult r = run_scene_file(prm_file, text, resume);
    if (root) {
      const auto& last = r.curve.back();
      std::cout << "nanopress press: done in " << std::setprecision(4) << r.run_time << " s, "
                << r.curve.size() << " increments, " << r.total_newton_iterations
                << " Newton iterations, " << r.total_cuts << " cuts; final mean density "
                << last.mean_density << '\n';
      // the end of the load phase and the springback after it
      const IncrementRecord* peak = nullptr;
      for (const auto& c : r.curve)
        if (c.phase == "load") peak = &c;
      if (peak && peak != &last) {
        std::cout << "  at maximum load: mean density " << peak->mean_density << " [" << peak->min_density
                  << ", " << peak->max_density << "]";
        if (peak->top_force != 0)
          std::cout << ", top punch " << peak->punch_pressure << " GPa, bottom punch "
                    << peak->bottom_force / peak->top_force * peak->punch_pressure << " GPa";
        std::cout << "\n  springback: height " << std::showpos << 100 * (last.height / peak->height - 1)
                  << " %, radius " << 100 * (last.radius / peak->radius - 1) << " %, volume "
                  << 100 * (last.volume / peak->volume - 1) << " %" << std::noshowpos
                  << "; mean density " << peak->mean_density << " -> " << last.mean_density << '\n';
      }
      // pushed out (Eject by = push): the bottom punch moved during the ejection, and its force was
      // the ejection force
      std::size_t k0 = 0;
      while (k0 < r.curve.size() && r.curve[k0].phase != "eject") ++k0;
      if (peak && k0 > 0 && k0 < r.curve.size() && last.bottom_displacement > r.curve[k0 - 1].bottom_displacement) {
        const IncrementRecord* strongest = &r.curve[k0];
        for (std::size_t k = k0; k < r.curve.size(); ++k)
          if (r.curve[k].bottom_force > strongest->bottom_force) strongest = &r.curve[k];
        const double area = 3.14159265358979323846 * peak->radius * peak->radius;  // the die's bore
        std::cout << "  ejection (push-out): largest force " << strongest->bottom_force << " ("
                  << strongest->bottom_force / area << " GPa on the punch face) at bottom punch travel "
                  << strongest->bottom_displacement << "; out of the die at travel " << last.bottom_displacement << '\n';
      }
    }
  } catch (const std::exception& e) {
    if (root) std::cerr << "nanopress press: error: " << e.what() << '\n';
    return 1;
  }
  return 0;
}

}  // namespace nanopress::fem
