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
#include <sstream>
#include <stdexcept>

#include "nanopress/fem/press.hpp"
#include "parameters.hpp"
#include "solver.hpp"

namespace nanopress::fem {

namespace {

/// Temporary name in the same folder, then rename: a reader never sees a half-written table,
/// a killed run leaves at most `<file>.tmp<pid>`; a failed write is an error, not a short file.
void write_atomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp" + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) throw std::runtime_error("cannot write '" + path + "'");
    out << text;
    out.flush();
    if (!out) {
      out.close();
      std::remove(tmp.c_str());
      throw std::runtime_error("error while writing '" + path + "'");
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw std::runtime_error("cannot rename '" + tmp + "' to '" + path + "'");
  }
}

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
    write_atomically(base + ".csv", out.str());
  }
  auto field = [&](const std::string& name, const std::vector<FieldSample>& f) {
    std::ostringstream out;
    out << "x,y,z,density,density_plast,p,tau,weight\n" << std::setprecision(8);
    for (const auto& s : f)
      out << s.x[0] << ',' << s.x[1] << ',' << s.x[2] << ',' << s.density << ',' << s.density_plast
          << ',' << s.p << ',' << s.tau << ',' << s.weight << '\n';
    write_atomically(base + name, out.str());
  };
  field("_field.csv", r.final_field);
  field("_maxload_field.csv", r.max_load_field);
  if (!r.wall_profile.empty()) {
    std::ostringstream out;
    out << "step,z,wall_pressure,wall_shear\n" << std::setprecision(8);
    for (const auto& w : r.wall_profile) out << w.step << ',' << w.z << ',' << w.pressure << ',' << w.shear << '\n';
    write_atomically(base + "_wall.csv", out.str());
  }
}

SceneResult run_and_write(dealii::ParameterHandler& prm) {
  const SceneParameters p = get_parameters(prm);
  SceneResult r = run_scene(p, MPI_COMM_WORLD);
  if (p.write_csv && dealii::Utilities::MPI::this_mpi_process(MPI_COMM_WORLD) == 0) write_csv(r, p);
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

}  // namespace

SceneResult run_scene_file(const std::string& prm_file, const std::string& overrides) {
  if (!std::ifstream(prm_file)) throw std::runtime_error("scene file '" + prm_file + "' cannot be read");
  dealii::ParameterHandler prm;
  declare_parameters(prm);
  prm.parse_input(prm_file);
  if (!overrides.empty()) prm.parse_input_from_string(overrides);
  return run_and_write(prm);
}

SceneResult run_scene_text(const std::string& prm_text) {
  dealii::ParameterHandler prm;
  declare_parameters(prm);
  prm.parse_input_from_string(prm_text);
  return run_and_write(prm);
}

int run_press_command(int argc, char** argv, const std::string& prm_file,
                      const std::vector<std::string>& overrides, bool print_params) {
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
    const SceneResult r = run_scene_file(prm_file, text);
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
    }
  } catch (const std::exception& e) {
    if (root) std::cerr << "nanopress press: error: " << e.what() << '\n';
    return 1;
  }
  return 0;
}

}  // namespace nanopress::fem
