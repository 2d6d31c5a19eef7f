#pragma once
// nanopress::fem public interface: run a pressing scene from a deal.II parameter file.
// This header includes no deal.II header, so the command line links the solver without
// deal.II's compile flags.
#include <array>
#include <iosfwd>
#include <string>
#include <vector>

namespace nanopress::fem {

/// One converged increment of a scene (one row of <name>.csv).
struct IncrementRecord {
  int step = 0;
  std::string phase;          ///< load, unload, eject (die); load, unload (isostatic, homogeneous)
  double load = 0;            ///< scene's load parameter: top punch travel, pressure, or eps_zz
  double top_displacement = 0, bottom_displacement = 0;  ///< punch travel (positive = into the powder)
  double top_force = 0, bottom_force = 0;  ///< axial forces of the punches on the powder (compression positive)
  double wall_force_z = 0;    ///< axial force of the die wall on the powder (friction)
  double wall_force_r = 0;    ///< radial force of the wall on the powder (total, compression positive)
  double punch_pressure = 0;  ///< top punch force / punch area
  double applied_pressure = 0;  ///< isostatic: the applied pressure
  double mean_density = 0;    ///< volume average of the material density field
  double geometric_density = 0;  ///< initial mass / current volume
  double min_density = 0, max_density = 0;
  double volume = 0, height = 0, radius = 0;  ///< current part volume, height and outer radius
  double mean_p = 0, mean_tau = 0;  ///< volume averages of p and tau
  std::array<double, 3> mean_p_dir{{0, 0, 0}};  ///< volume averages of -sigma_xx, -sigma_yy, -sigma_zz
  std::array<double, 3> mean_eps{{0, 0, 0}};    ///< homogeneous scene: cumulative eps_xx, eps_yy, eps_zz
  double plastic_fraction = 0;  ///< volume fraction of plastically loaded points
  int newton_iterations = 0;
  int cuts = 0;               ///< increment cuts before this increment converged
  double wall_time = 0;       ///< seconds since the start of the scene
};

/// A sample of the final fields (one per quadrature point of the locally owned cells,
/// gathered on rank 0 for the result).
struct FieldSample {
  std::array<double, 3> x{{0, 0, 0}};  ///< current position (r, z, 0) for axisymmetric scenes
  double density = 0, density_plast = 0, p = 0, tau = 0, weight = 0;
};

struct WallSample {
  int step = 0;
  double z = 0, pressure = 0, shear = 0;
};

struct SceneResult {
  std::vector<IncrementRecord> curve;
  std::vector<FieldSample> final_field;     ///< after the last increment
  std::vector<FieldSample> max_load_field;  ///< at the end of the load phase
  std::vector<WallSample> wall_profile;     ///< die wall pressure profile at every increment
  double run_time = 0;
  int total_newton_iterations = 0;
  int total_cuts = 0;
  int n_dofs = 0;
  int n_cells = 0;
  bool success = false;
  std::string message;
  std::string checkpoint;  ///< a run stopped by too many cuts: folder of its last converged state
};

/// Prints every parameter of a scene file with its documentation (deal.II PRM format).
void print_parameters(std::ostream& out);

/// Runs the scene of a parameter file. Extra `set` lines in `overrides` (PRM syntax,
/// "subsection A\n set b = c\n end") are applied after the file (used by the tests and the
/// benchmark script). MPI must be initialised (see run_press_command). Collective.
/// `resume`: continue from the scene's checkpoint (<output directory>/<output name>.checkpoint).
/// A run stopped by too many cuts writes its CSV and checkpoint, then throws (the message says
/// where they are).
SceneResult run_scene_file(const std::string& prm_file, const std::string& overrides = "",
                           bool resume = false);
/// As run_scene_file, from PRM text.
SceneResult run_scene_text(const std::string& prm_text, bool resume = false);

/// The `nanopress press` command: initialises MPI (if not yet), runs, writes outputs.
/// Returns the process exit code.
int run_press_command(int argc, char** argv, const std::string& prm_file,
                      const std::vector<std::string>& overrides, bool print_params,
                      bool resume = false);

}  // namespace nanopress::fem
