#pragma once
// Scene parameters (deal.II ParameterHandler). Private to fem/.
#include <deal.II/base/parameter_handler.h>

#include <cstdint>
#include <string>

namespace nanopress::fem {

struct SceneParameters {
  // Scene
  std::string type = "die";            // die | isostatic | homogeneous
  std::string geometry = "axisymmetric";  // axisymmetric | 3d
  std::string output_directory = "press_output";
  std::string output_name = "scene";
  bool write_vtu = true;
  int vtu_every = 0;
  bool write_csv = true;
  // Material
  std::string model = "elastic";       // elastic | cap | nanopowder
  std::string model_file = "data/models/paper.json";
  std::string flow_direction = "implicit";  ///< nanopowder: implicit | secant
  double local_tolerance = 1e-11;           ///< nanopowder: the local return's tolerance
  double initial_density = 0.24;
  double bulk_modulus = 3.0, shear_modulus = 2.0;
  double cap_p0 = 0.02, cap_lambda = 0.2, cap_max_increment = 0.2;
  // Geometry
  std::string shape = "cylinder";      // cylinder | hollow | stepped | block | file
  std::string mesh_file;
  double height = 1.0, diameter = 1.0, hole_diameter = 0.4, step_height = 0.5, step_diameter = 0.6;
  // Mesh
  int cells_radial = 4, cells_axial = 4, refinement = 1, degree = 2;
  // Loading
  std::string action = "single";       // single | double
  std::string control = "pressure";    // pressure | displacement
  double target_pressure = 5.0;        // GPa: punch (die), applied (isostatic), p_z (homogeneous)
  double target_displacement = 0.5;    // die: punch travel / initial height
  double strain_increment = 0.01;      // nominal |d eps| of one increment
  double target_tolerance = 0.002;     // relative: how close the load phase ends to its target
  bool unload = true;
  int unload_increments = 5;
  double softening_tolerance = 0.05;  ///< isostatic unloading: largest |ln g_new / g_old| of an increment
  int softening_substeps = 16;        ///< homogeneous: increments per step that starts softened
  bool eject = true;
  double eject_increment = 0.0005;     // die wall opening per increment / radius
  std::string eject_by = "push";       // die: push (out over the top edge) | opening (the wall opens)
  double die_height = 1.0;             // push: the die's top edge above the bottom punch's start / Height
  double die_exit_radius = 0.1;        // push: the edge's rounding / radius
  double push_increment = 0.02;        // push: bottom punch travel per increment at the edge / part height
  std::string process = "0;0";
  std::string pressure_surfaces = "all";  // isostatic: all | outer
  bool plane_strain = false;           // isostatic: top plane held (u_z = 0)         // homogeneous: kx;ky
  // Friction
  double friction = 0.0;
  double slip_regularisation = 0.05;   // / the increment's punch travel
  double penalty = 1e4;                // wall penalty / (bulk modulus / cell size)
  // Solver
  std::string linear_solver = "direct";  // direct | gmres-amg
  double newton_tolerance = 1e-5;      // residual / force level
  double displacement_tolerance = 1e-10;
  int max_newton = 20;
  bool line_search = true;
  int max_cuts = 8;
  double linear_tolerance = 1e-10;
  bool midpoint = true;                // mid-increment configuration (predicted)
  bool log = true;
  int verbosity = 1;
  // Checkpoint
  double checkpoint_interval = 120;    // wall seconds between checkpoints (0: not by time)
  int checkpoint_every = 0;            // also every n increments (0: not by count)
  // Set by the command, not read from the scene file
  bool resume = false;                 // --resume: continue from the scene's checkpoint
  std::uint64_t scene_hash = 0;        // identity of the scene in its checkpoints (press.cc)

  bool checkpoints_on() const { return checkpoint_interval > 0 || checkpoint_every > 0; }
  std::string checkpoint_folder() const { return output_directory + "/" + output_name + ".checkpoint"; }
};

void declare_parameters(dealii::ParameterHandler& prm);
SceneParameters get_parameters(dealii::ParameterHandler& prm);

}  // namespace nanopress::fem
