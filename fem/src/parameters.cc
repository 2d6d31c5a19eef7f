// Declaration and reading of the scene parameters (the self-documenting .prm format).
#include "parameters.hpp"

#include <ostream>

#include "nanopress/fem/press.hpp"

namespace nanopress::fem {

using dealii::ParameterHandler;
namespace P = dealii::Patterns;

void declare_parameters(ParameterHandler& prm) {
  prm.enter_subsection("Scene");
  prm.declare_entry("Type", "die", P::Selection("die|isostatic|homogeneous"),
                    "die: powder column in a rigid die pressed by punches (axisymmetric r-z). "
                    "isostatic: pressure ramp on the outer boundary of a part. homogeneous: one "
                    "block driven along a DEM strain path kx;ky (the check of the point driver).");
  prm.declare_entry("Geometry", "axisymmetric", P::Selection("axisymmetric|3d"),
                    "axisymmetric: the mesh is the r-z half section (x = r, y = z); 3d: full 3D.");
  prm.declare_entry("Output directory", "press_output", P::Anything(), "Folder of all outputs.");
  prm.declare_entry("Output name", "scene", P::Anything(),
                    "Base name: <name>.csv (curves), <name>_wall.csv (die wall profile), "
                    "<name>_field.csv (final field), <name>.pvd/.pvtu/.vtu, <name>_newton.log.");
  prm.declare_entry("Write vtu", "true", P::Bool(), "Write .vtu/.pvtu/.pvd fields.");
  prm.declare_entry("Vtu every", "0", P::Integer(0),
                    "Write fields every n increments (0: only at the end of each phase).");
  prm.declare_entry("Write csv", "true", P::Bool(), "Write the CSV curves and fields.");
  prm.leave_subsection();

  prm.enter_subsection("Material");
  prm.declare_entry("Model", "elastic", P::Selection("elastic|cap|nanopowder"),
                    "elastic: isotropic linear elasticity (K, G). cap: volumetric-hardening check "
                    "model p <= p0 exp(eps_p/lambda). nanopowder: the paper's law from the model "
                    "file (constitutive library).");
  prm.declare_entry("Model file", "data/models/paper.json", P::Anything(),
                    "Model file of the nanopowder law (relative to the working directory).");
  prm.declare_entry("Local tolerance", "1e-11", P::Double(1e-15, 1e-3),
                    "nanopowder: tolerance of each point's local return on its scaled residuals and on "
                    "the yield function (the material's own default; docs/fem.md, 'Run time against "
                    "error', measures what looser ones give).");
  prm.declare_entry("Flow direction", "secant", P::Selection("secant|implicit"),
                    "nanopowder: the stress-path direction that sets t and omega = omega1 - "
                    "omega2 tau_p of a plastic step (docs/material.md, 'Flow direction'). "
                    "secant: the state's (p, tau), tau_p = tau/p: unique and smooth in the "
                    "increment, so the solution converges under increment refinement. implicit: "
                    "the step's own stress increment (the paper's literal definition; several "
                    "roots at soft states: each point's return continues the root of its "
                    "previous iterate, so the Newton converges, with a few cuts from the loose "
                    "fill; costlier per update than secant). A model file records the rule it was "
                    "fitted for (flow.tau_p_definition): data/models/calibrated_secant.json is "
                    "calibrated.json fitted for the secant rule.");
  prm.declare_entry("Initial density", "0.24", P::Double(0.05, 0.9),
                    "Relative density (solid fraction) of the fill, in [0.05, 0.9].");
  prm.declare_entry("Bulk modulus", "3.0", P::Double(0), "elastic, cap: K [GPa].");
  prm.declare_entry("Shear modulus", "2.0", P::Double(0), "elastic, cap: G [GPa].");
  prm.declare_entry("Cap p0", "0.02", P::Double(0), "cap: initial yield pressure [GPa].");
  prm.declare_entry("Cap lambda", "0.2", P::Double(0), "cap: hardening, p_c = p0 exp(eps_p/lambda).");
  prm.declare_entry("Cap max increment", "0.2", P::Double(0),
                    "cap: a local update with |d eps| above this is refused (the solver cuts).");
  prm.leave_subsection();

  prm.enter_subsection("Geometry");
  prm.declare_entry("Shape", "cylinder", P::Selection("cylinder|hollow|stepped|block|file"),
                    "cylinder (die: the powder column). hollow: tube (hole diameter). stepped: "
                    "two cylinders (step height, step diameter). block: unit cube octant "
                    "(homogeneous, isostatic checks). file: Gmsh mesh 'Mesh file'.");
  prm.declare_entry("Mesh file", "", P::Anything(),
                    "Gmsh .msh (shape = file). Symmetry planes are the coordinate planes x = 0, "
                    "y = 0, z = 0 (axis r = 0 in axisymmetric meshes); every other boundary face "
                    "is loaded.");
  prm.declare_entry("Height", "1.0", P::Double(0), "H: powder column / part height.");
  prm.declare_entry("Diameter", "1.0", P::Double(0), "D: die / part outer diameter.");
  prm.declare_entry("Hole diameter", "0.4", P::Double(0), "hollow: inner diameter.");
  prm.declare_entry("Step height", "0.5", P::Double(0), "stepped: height of the narrow part.");
  prm.declare_entry("Step diameter", "0.6", P::Double(0), "stepped: diameter of the narrow part.");
  prm.leave_subsection();

  prm.enter_subsection("Mesh");
  prm.declare_entry("Cells radial", "4", P::Integer(1), "Coarse cells across the radius.");
  prm.declare_entry("Cells axial", "4", P::Integer(1), "Coarse cells along the height.");
  prm.declare_entry("Refinement", "1", P::Integer(0), "Global refinements of the coarse mesh.");
  prm.declare_entry("Degree", "2", P::Integer(1, 4), "Polynomial degree of the displacement.");
  prm.leave_subsection();

  prm.enter_subsection("Loading");
  prm.declare_entry("Action", "single", P::Selection("single|double"),
                    "die: single action (top punch moves) or double action (both punches move).");
  prm.declare_entry("Control", "pressure", P::Selection("pressure|displacement"),
                    "die: load until the top punch pressure or the punch travel reaches its target.");
  prm.declare_entry("Target pressure", "5.0", P::Double(0),
                    "GPa. die: top punch pressure. isostatic: applied pressure. homogeneous: p_z.");
  prm.declare_entry("Target displacement", "0.5", P::Double(0, 0.99),
                    "die, control = displacement: total punch travel / initial height.");
  prm.declare_entry("Strain increment", "0.01", P::Double(1e-6, 0.5),
                    "Nominal strain of one increment: die: punch travel / current height (loading, "
                    "and the most an unloading increment travels); "
                    "isostatic: volumetric strain; homogeneous: |d eps_zz|.");
  prm.declare_entry("Target tolerance", "0.002", P::Double(0),
                    "Relative tolerance on hitting the load target (the last increment is resized).");
  prm.declare_entry("Unload", "true", P::Bool(), "Unload after the load phase.");
  prm.declare_entry("Unload increments", "5", P::Integer(1), "Increments of the unloading.");
  prm.declare_entry("Softening tolerance", "0.05", P::Double(0),
                    "isostatic unloading: an increment over which the material's softening factor g "
                    "(elastic.unloading of the nanopowder law, taken at the start of an increment) "
                    "changes by more than this, |ln g_new/g_old| at any point, is redone in a shorter "
                    "one (down to 1/64 of Unload increments' share); 0: off.");
  prm.declare_entry("Softening substeps", "16", P::Integer(1, 4096),
                    "homogeneous: a step that starts where the material softens (g < 1) is solved in "
                    "this many equal increments and recorded once, as nanopress point's "
                    "--softening-substeps does; 1: off.");
  prm.declare_entry("Eject", "true", P::Bool(),
                    "die: after unloading, release the top punch and free the part from the die wall "
                    "(quasi-static ejection; the springback follows), as Eject by says.");
  prm.declare_entry("Eject by", "push", P::Selection("push|opening"),
                    "die: push: the bottom punch pushes the part up through the closed die and out "
                    "over its top edge (Die height), against the wall friction: the bottom punch "
                    "force of the eject rows is the ejection force. opening: the die wall opens "
                    "radially until the part is free (the free springback, no ejection force).");
  prm.declare_entry("Eject increment", "0.0005", P::Double(0),
                    "die, Eject by = opening: largest wall opening per increment / radius; the ejection "
                    "starts at 1/16 of it and doubles per accepted increment (halved on a cut).");
  prm.declare_entry("Die height", "1", P::Double(1, 1000),
                    "die, Eject by = push: height of the die's top edge above the bottom punch's "
                    "starting face / Height (the fill column lies inside the die: at least 1).");
  prm.declare_entry("Die exit radius", "0.1", P::Double(1e-4, 10),
                    "die, Eject by = push: the die's top edge is rounded: above it the wall recedes "
                    "as (z - z_edge)^2 / (2 rho_e), rho_e = this / radius; a part leaving the die "
                    "springs back over that lip instead of at a corner of the wall.");
  prm.declare_entry("Push increment", "0.02", P::Double(1e-5, 1),
                    "die, Eject by = push: bottom punch travel per increment / the part's height "
                    "while the part passes the die's top edge; inside the die, where it only slides, "
                    "the travel doubles per easy increment up to the distance left to the edge. The "
                    "first push is 1/16 of it.");
  prm.declare_entry("Process", "0;0", P::Anything(),
                    "homogeneous: DEM strain path kx;ky, d eps_xx = kx d eps_zz, d eps_yy = ky d eps_zz.");
  prm.declare_entry("Pressure surfaces", "all", P::Selection("all|outer"),
                    "isostatic: the pressure acts on every non-symmetry face (all), or only on the "
                    "outer cylindrical face r = D/2 (outer; with Plane strain: the Lame check).");
  prm.declare_entry("Plane strain", "false", P::Bool(),
                    "isostatic: hold the top plane (u_z = 0) instead of loading it.");
  prm.leave_subsection();

  prm.enter_subsection("Friction");
  prm.declare_entry("Coefficient", "0.0", P::Double(0, 2),
                    "Coulomb coefficient at the die wall, in [0, 2] (0 allowed).");
  prm.declare_entry("Slip regularisation", "0.05", P::Double(0),
                    "Regularised stick-slip, t = -mu p_n v / sqrt(v^2 + d^2) with v the wall slip of "
                    "the increment: d as a fraction of the increment's punch travel (of the wall "
                    "opening while ejecting), so that the friction mobilised does not depend on the "
                    "increment size. Smaller is nearer Coulomb: the bottom punch force of the "
                    "default scene at 5 GPa is 1.0 % above its limit at 0.05, 0.45 % at 0.02 "
                    "(docs/fem.md).");
  prm.declare_entry("Penalty", "1e4", P::Double(0),
                    "Wall contact penalty, in units of bulk modulus / cell size.");
  prm.leave_subsection();

  prm.enter_subsection("Solver");
  prm.declare_entry("Linear solver", "direct", P::Selection("direct|gmres-amg"),
                    "direct: Trilinos Amesos KLU. gmres-amg: GMRES with Trilinos ML AMG "
                    "(non-symmetric smoothed aggregation, translation modes).");
  prm.declare_entry("Newton tolerance", "1e-5", P::Double(0),
                    "Converged when |R| <= tol * |internal forces incl. reactions|.");
  prm.declare_entry("Displacement tolerance", "1e-10", P::Double(0),
                    "... or when |du| <= tol * |increment| with |R| <= 1e3 tol * force level.");
  prm.declare_entry("Max Newton iterations", "20", P::Integer(1), "Per increment, before a cut.");
  prm.declare_entry("Line search", "true", P::Bool(), "Backtracking on |R| (halving, 5 trials).");
  prm.declare_entry("Max cuts", "8", P::Integer(0), "Increment halvings before the run stops.");
  prm.declare_entry("Linear tolerance", "1e-8", P::Double(0),
                    "gmres-amg: relative tolerance (a system that GMRES does not solve in 300 "
                    "iterations is solved with the direct solver, noted in the Newton log).");
  prm.declare_entry("Midpoint configuration", "true", P::Bool(),
                    "Integrate on the configuration at mid-increment, predicted from the "
                    "previous increment (second order in the increment); false: the "
                    "configuration at the start of the increment (step-18).");
  prm.declare_entry("Log", "true", P::Bool(), "Write the Newton log <name>_newton.log.");
  prm.declare_entry("Verbosity", "1", P::Integer(0, 3), "0 quiet, 1 increments, 2 Newton iterations.");
  prm.leave_subsection();

  prm.enter_subsection("Checkpoint");
  prm.declare_entry("Interval", "120", P::Double(0),
                    "Wall seconds between checkpoints (0: none by time). A checkpoint is written "
                    "at the end of an accepted increment when due, to <Output directory>/<Output "
                    "name>.checkpoint/ (one file per MPI rank and metadata.txt), and holds all "
                    "that the run needs to continue bit for bit: `nanopress press scene.prm "
                    "--resume` (same scene, same number of ranks). Also written when the run "
                    "stops with too many cuts (the last converged state). Removed when the run "
                    "completes. Interval = 0 and Every increments = 0: no checkpoints at all. "
                    "The entries of this subsection and Solver/Max cuts, Max Newton iterations "
                    "and Verbosity may differ between a run and its resume; any other change "
                    "(or another model or mesh file) makes the checkpoint refuse to resume.");
  prm.declare_entry("Every increments", "0", P::Integer(0),
                    "Also write a checkpoint every n accepted increments (0: not by count; "
                    "for tests).");
  prm.leave_subsection();
}

namespace {
// Every integer entry's pattern is bounded above by deal.II's default, INT_MAX: the narrowing
// from get_integer's long is exact.
int get_int(ParameterHandler& prm, const std::string& name) { return static_cast<int>(prm.get_integer(name)); }
}  // namespace

SceneParameters get_parameters(ParameterHandler& prm) {
  SceneParameters s;
  prm.enter_subsection("Scene");
  s.type = prm.get("Type");
  s.geometry = prm.get("Geometry");
  s.output_directory = prm.get("Output directory");
  s.output_name = prm.get("Output name");
  s.write_vtu = prm.get_bool("Write vtu");
  s.vtu_every = get_int(prm, "Vtu every");
  s.write_csv = prm.get_bool("Write csv");
  prm.leave_subsection();
  prm.enter_subsection("Material");
  s.model = prm.get("Model");
  s.model_file = prm.get("Model file");
  s.flow_direction = prm.get("Flow direction");
  s.local_tolerance = prm.get_double("Local tolerance");
  s.initial_density = prm.get_double("Initial density");
  s.bulk_modulus = prm.get_double("Bulk modulus");
  s.shear_modulus = prm.get_double("Shear modulus");
  s.cap_p0 = prm.get_double("Cap p0");
  s.cap_lambda = prm.get_double("Cap lambda");
  s.cap_max_increment = prm.get_double("Cap max increment");
  prm.leave_subsection();
  prm.enter_subsection("Geometry");
  s.shape = prm.get("Shape");
  s.mesh_file = prm.get("Mesh file");
  s.height = prm.get_double("Height");
  s.diameter = prm.get_double("Diameter");
  s.hole_diameter = prm.get_double("Hole diameter");
  s.step_height = prm.get_double("Step height");
  s.step_diameter = prm.get_double("Step diameter");
  prm.leave_subsection();
  prm.enter_subsection("Mesh");
  s.cells_radial = get_int(prm, "Cells radial");
  s.cells_axial = get_int(prm, "Cells axial");
  s.refinement = get_int(prm, "Refinement");
  s.degree = get_int(prm, "Degree");
  prm.leave_subsection();
  prm.enter_subsection("Loading");
  s.action = prm.get("Action");
  s.control = prm.get("Control");
  s.target_pressure = prm.get_double("Target pressure");
  s.target_displacement = prm.get_double("Target displacement");
  s.strain_increment = prm.get_double("Strain increment");
  s.target_tolerance = prm.get_double("Target tolerance");
  s.unload = prm.get_bool("Unload");
  s.unload_increments = get_int(prm, "Unload increments");
  s.softening_tolerance = prm.get_double("Softening tolerance");
  s.softening_substeps = get_int(prm, "Softening substeps");
  s.eject = prm.get_bool("Eject");
  s.eject_increment = prm.get_double("Eject increment");
  s.eject_by = prm.get("Eject by");
  s.die_height = prm.get_double("Die height");
  s.die_exit_radius = prm.get_double("Die exit radius");
  s.push_increment = prm.get_double("Push increment");
  s.process = prm.get("Process");
  s.pressure_surfaces = prm.get("Pressure surfaces");
  s.plane_strain = prm.get_bool("Plane strain");
  prm.leave_subsection();
  prm.enter_subsection("Friction");
  s.friction = prm.get_double("Coefficient");
  s.slip_regularisation = prm.get_double("Slip regularisation");
  s.penalty = prm.get_double("Penalty");
  prm.leave_subsection();
  prm.enter_subsection("Solver");
  s.linear_solver = prm.get("Linear solver");
  s.newton_tolerance = prm.get_double("Newton tolerance");
  s.displacement_tolerance = prm.get_double("Displacement tolerance");
  s.max_newton = get_int(prm, "Max Newton iterations");
  s.line_search = prm.get_bool("Line search");
  s.max_cuts = get_int(prm, "Max cuts");
  s.linear_tolerance = prm.get_double("Linear tolerance");
  s.midpoint = prm.get_bool("Midpoint configuration");
  s.log = prm.get_bool("Log");
  s.verbosity = get_int(prm, "Verbosity");
  prm.leave_subsection();
  prm.enter_subsection("Checkpoint");
  s.checkpoint_interval = prm.get_double("Interval");
  s.checkpoint_every = get_int(prm, "Every increments");
  prm.leave_subsection();
  return s;
}

void print_parameters(std::ostream& out) {
  ParameterHandler prm;
  declare_parameters(prm);
  prm.print_parameters(out, ParameterHandler::OutputStyle::PRM);
}

}  // namespace nanopress::fem
