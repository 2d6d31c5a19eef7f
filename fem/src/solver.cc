// The pressing solver: quasi-static updated Lagrangian, axisymmetric (dim = 2, r-z) or 3D,
// Newton with the consistent tangent, line search, increment cutting, die wall contact with
// regularised Coulomb friction, follower pressure, parallel (p4est + Trilinos).
#include <deal.II/base/conditional_ostream.h>
#include <deal.II/base/function.h>
#include <deal.II/base/mpi.h>
#include <deal.II/base/quadrature_lib.h>
#include <deal.II/base/quadrature_point_data.h>
#include <deal.II/base/tensor.h>
#include <deal.II/base/timer.h>
#include <deal.II/base/utilities.h>
#include <deal.II/distributed/tria.h>
#include <deal.II/dofs/dof_handler.h>
#include <deal.II/dofs/dof_tools.h>
#include <deal.II/fe/fe_q.h>
#include <deal.II/fe/fe_system.h>
#include <deal.II/fe/fe_values.h>
#include <deal.II/fe/mapping_q_eulerian.h>
#include <deal.II/grid/grid_generator.h>
#include <deal.II/grid/grid_in.h>
#include <deal.II/grid/grid_tools.h>
#include <deal.II/lac/affine_constraints.h>
#include <deal.II/lac/dynamic_sparsity_pattern.h>
#include <deal.II/lac/solver_control.h>
#include <deal.II/lac/solver_gmres.h>
#include <deal.II/lac/sparsity_tools.h>
#include <deal.II/lac/trilinos_precondition.h>
#include <deal.II/lac/trilinos_solver.h>
#include <deal.II/lac/trilinos_sparse_matrix.h>
#include <deal.II/lac/trilinos_vector.h>
#include <deal.II/numerics/data_out.h>
#include <deal.II/numerics/vector_tools.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "nanopress/common/branch_landing.hpp"
#include "checkpoint.hpp"
#include "nanopress/fem/material.hpp"
#include "solver.hpp"

namespace nanopress::fem {

using namespace dealii;
using Vec = TrilinosWrappers::MPI::Vector;

// What a checkpoint holds of the result and of a material point (checkpoint.hpp: Archive).
// In this namespace, not the anonymous one, so that the Archive finds them for these types.
static void io(Archive& a, IncrementRecord& r) {
  a & r.step & r.phase & r.load & r.top_displacement & r.bottom_displacement & r.top_force &
      r.bottom_force & r.wall_force_z & r.wall_force_r & r.punch_pressure & r.applied_pressure &
      r.mean_density & r.geometric_density & r.min_density & r.max_density & r.volume & r.height &
      r.radius & r.mean_p & r.mean_tau & r.mean_p_dir & r.mean_eps & r.plastic_fraction &
      r.newton_iterations & r.cuts & r.wall_time;
}
static void io(Archive& a, FieldSample& f) { a & f.x & f.density & f.density_plast & f.p & f.tau & f.weight; }
static void io(Archive& a, WallSample& w) { a & w.step & w.z & w.pressure & w.shear; }
static void io(Archive& a, MaterialState& m) {
  for (unsigned i = 0; i < 3; ++i)
    for (unsigned j = i; j < 3; ++j) a & m.stress[i][j];
  a & m.density & m.density_plast & m.plastic & m.internal;
}

namespace {

constexpr double kPi = 3.14159265358979323846;

// The end of a progress line: the last increment's wall time and, where the phase's progress is
// known (fraction in (0, 1), measured from the phase's first increment, which ended at
// phase_start_time), the time its rest takes at the rate since. A pressed powder's
// pressure grows about exponentially with the strain (the increments are equal in strain): the
// callers measure a pressure-controlled load's progress in ln p, from the first increment's.
std::string progress_tail(double wall_time, double& last_wall_time, double phase_start_time, double fraction) {
  std::ostringstream out;
  const double per_increment = wall_time - last_wall_time;
  out << "  " << std::setprecision(per_increment < 100.0 ? 2 : 4) << per_increment << " s/inc";
  last_wall_time = wall_time;
  if (fraction > 0.01 && fraction < 1.0)
    out << std::setprecision(0) << std::fixed << ", ~" << (wall_time - phase_start_time) * (1.0 - fraction) / fraction << " s left";
  return out.str();
}

// ln(p / p_first) / ln(p_target / p_first), 0 where it is not defined yet
double log_pressure_fraction(double p, double p_first, double p_target) {
  if (!(p > 0.0 && p_first > 0.0 && p_target > p_first)) return 0.0;
  return std::clamp(std::log(p / p_first) / std::log(p_target / p_first), 0.0, 1.0);
}

// Boundary ids. Die (axisymmetric): 0 axis, 1 die wall, 2 bottom punch, 3 top punch.
// Parts: 10/11/12 symmetry planes x = 0 (axis r = 0), y = 0 (z = 0 in r-z), z = 0 (3D); 1 loaded.
constexpr types::boundary_id kAxis = 0, kWall = 1, kBottom = 2, kTop = 3;
constexpr types::boundary_id kSymX = 10, kSymY = 11, kSymZ = 12, kLoaded = 1, kTopPlane = 13;

struct QPData {
  MaterialState old_state, new_state;
  LocalResult last;  ///< of the last evaluation (a rejected line-search trial included)
  /// The local root of the last *accepted* iterate of increment attempt `start_attempt`
  /// (PressSolver::attempt), the start of this point's return at the next evaluations of that
  /// attempt: a rejected trial whose return swapped roots must not pass the swap on.
  LocalRoot start;
  unsigned long start_attempt = 0;
};

/// What the boundary does during one increment.
struct IncrementLoad {
  double top = 0, bottom = 0;      // die: punch displacement increments (positive = into powder)
  bool top_active = true;          // die: top punch in contact (u_z prescribed)
  double wall_gap = 0;             // die: wall opening (total, absolute)
  bool die_edge_active = false;    // die, pushed out: the wall ends at die_edge (its rounded lip above)
  double die_edge = 0;             // z of the die's top edge (the bottom punch starts at z = 0)
  double pressure = 0;             // isostatic: total applied pressure at the end of the increment
  Tensor<1, 3> strain;             // homogeneous: diagonal strain increment
};

void io(Archive& a, IncrementLoad& l) {
  a & l.top & l.bottom & l.top_active & l.wall_gap & l.die_edge_active & l.die_edge & l.pressure;
  for (unsigned d = 0; d < 3; ++d) a & l.strain[d];
}

// The loop state of the load programs: every variable that one accepted increment hands to
// the next (increment sizes, cut counters, the running phase). It lives in the solver, not in
// local variables of run_die() etc., so that a checkpoint saves it and a resumed run re-enters
// the loop of the running phase with exactly these values: the continuation is bit for bit.
struct DieProgram {
  enum Phase : int { kLoad, kUnload, kEject, kDone };
  Phase phase = kLoad;
  IncrementLoad load;  // top_active and wall_gap persist from one increment to the next
  int cuts = 0;        // successive cuts of the increment being tried
  double last_d = 0;   // last accepted increment of this phase (0: none, no prediction)
  // load: increment factor (halved by a cut, grows back), resizing onto the target, last pressure
  double factor = 1, resize = 1, p_prev = 0;
  // unload: top force at the end of loading, secant stiffness, top force, next punch increment
  double F_max = 0, k = 0, F = 0, d = 0;
  int n_done = 0;
  // eject: wall opening per increment, tries so far
  double dg = 0;
  int n = 0;
};
void io(Archive& a, DieProgram& s) {
  a & s.phase & s.load & s.cuts & s.last_d & s.factor & s.resize & s.p_prev & s.F_max & s.k & s.F &
      s.d & s.n_done & s.dg & s.n;
}

struct IsostaticProgram {
  enum Phase : int { kLoad, kUnload, kDone };
  Phase phase = kLoad;
  IncrementLoad load;  // its pressure: the applied pressure of the increment
  int cuts = 0;
  double p_acc = 0;                  // applied pressure reached
  double dp = 0, last_dp = 0;        // load: pressure increment, last accepted one
  double p_max = 0, frac = 0;        // unload: pressure at the end of loading, step / p_max
};
void io(Archive& a, IsostaticProgram& s) {
  a & s.phase & s.load & s.cuts & s.p_acc & s.dp & s.last_dp & s.p_max & s.frac;
}

/// How far the die wall has receded from r = R at height z: 0 inside the die, (z - z_edge)^2 /
/// (2 rho_e) above its top edge (a lip of radius rho_e, to second order), and d/dz of that. A part
/// pushed out springs back over the lip; at a sharp corner the contact force of a wall point would
/// jump to 0 as it passes the edge, and the Newton would meet that kink at every face point.
struct WallLip {
  bool active = false;
  double edge = 0, radius = 1;
  void at(double z, double& offset, double& slope) const {
    const double a = active ? z - edge : 0.0;
    offset = a > 0 ? 0.5 * a * a / radius : 0.0;
    slope = a > 0 ? a / radius : 0.0;
  }
};

struct HomogeneousProgram {
  int phase = 0;  // 0 load, 1 unload, then done
  IncrementLoad load;
  int cuts = 0;
  double f = 1;            // increment factor (halved by a cut)
  Tensor<1, 3> eps_cum;    // cumulative strain
};
void io(Archive& a, HomogeneousProgram& s) {
  a & s.phase & s.load & s.cuts & s.f;
  for (unsigned d = 0; d < 3; ++d) a & s.eps_cum[d];
}

/// More than `Max cuts` successive cuts: the run stops, with the last converged state saved.
struct TooManyCuts : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct AssemblyInfo {
  bool ok = true;
  double residual_norm = 0, force_level = 0;
  double top_force = 0, bottom_force = 0, wall_r = 0, wall_z = 0;
  double stiffness = 0;
  std::string message;
};

std::pair<double, double> parse_process(const std::string& s) {
  const auto pos = s.find_first_of(";:");
  if (pos == std::string::npos) throw std::runtime_error("Process '" + s + "': expected kx;ky");
  return {std::stod(s.substr(0, pos)), std::stod(s.substr(pos + 1))};
}

template <int dim>
class PressSolver {
 public:
  PressSolver(const SceneParameters& p, const Material& m, MPI_Comm c);
  SceneResult run();

 private:
  /// the timer's sections: summary on the console (Verbosity >= 1) and lines in the Newton log
  void report_timing();
  /// the iterate just evaluated is accepted: its local roots become the starts of the next
  /// evaluations of this increment attempt (QPData::start)
  void accept_local_roots();
  static constexpr bool axi = (dim == 2);
  // setup
  void make_grid();
  void setup_system();
  // per increment
  void make_constraints(const IncrementLoad& load);
  AssemblyInfo assemble(const Vec& du, const IncrementLoad& load, bool matrix,
                        const AffineConstraints<double>& constraints);
  bool solve_increment(const IncrementLoad& load, double prediction_scale, int& iterations,
                       std::string& message, AssemblyInfo& info);
  bool newton(const IncrementLoad& load, bool predict, int& iterations, std::string& message,
              AssemblyInfo& info);
  void die_lift(const IncrementLoad& load, Vec& out) const;
  void solve_linear(Vec& x, const Vec& b);
  void accept_increment();
  /// the largest |ln g_new / g_old| over the points of the increment just solved (g: the
  /// material's unloading_factor), over all ranks
  double softening_change() const;
  /// whether the material softens (unloading_factor < 1) at any point of the converged state
  bool any_point_softened() const;
  IncrementRecord measure(const std::string& phase, double load_value, const AssemblyInfo& info,
                          const IncrementLoad& load, int iterations, int cuts);
  std::vector<FieldSample> sample_field();
  void write_output(const std::string& phase);
  // scenes
  void run_die();
  void run_isostatic();
  void run_homogeneous();
  bool do_increment(const IncrementLoad& load, double prediction_scale, AssemblyInfo& info,
                    int& iterations);
  void count_cut(int& cuts, const char* phase);
  // checkpoints
  void io_state(Archive& a);
  void increment_done();
  void write_checkpoint();
  int restore_checkpoint();
  // kinematics: the 3D displacement gradient (with the hoop term in r-z)
  Tensor<2, 3> shape_grad3(const FEValues<dim>& fv, unsigned i, unsigned q, double r) const;
  Tensor<2, 3> grad3(const Tensor<1, dim>& v, const Tensor<2, dim>& g, double r) const;
  double radius_weight(const Point<dim>& x) const { return axi ? 2 * kPi * x[0] : 1.0; }
  double current_height() const;
  double volumetric_increment();
  double slip_regularisation_length(const IncrementLoad& load) const;
  /// the die wall's lip above its top edge while the part is pushed out (inactive otherwise)
  WallLip wall_lip(const IncrementLoad& load) const {
    return {load.die_edge_active, load.die_edge, prm.die_exit_radius * R0};
  }

  const SceneParameters& prm;
  const Material& material;
  MPI_Comm comm;
  ConditionalOStream pcout;
  /// where the run time goes (summary at the end with Verbosity >= 1, and in the Newton log):
  /// the local returns are inside "assemble", the Trilinos solve in "linear solve". Rank 0's
  /// own wall times: built without the communicator, so that its sections add no barriers.
  TimerOutput timer;
  std::chrono::steady_clock::time_point timer_start = std::chrono::steady_clock::now();
  parallel::distributed::Triangulation<dim> tria;
  FESystem<dim> fe;
  DoFHandler<dim> dof_handler;
  QGauss<dim> quadrature;
  QGauss<dim - 1> face_quadrature;
  IndexSet owned, relevant, top_z_dofs, bottom_z_dofs;
  AffineConstraints<double> constraints_inhom, constraints_hom;
  TrilinosWrappers::SparseMatrix K;
  Vec residual, du, du_prev, u_total, u_geom;             // owned
  Vec du_ghost, u_total_ghost, u_geom_ghost, du_prev_ghost;  // ghosted
  std::unique_ptr<MappingQEulerian<dim, Vec>> mapping_geom, mapping_current;
  CellDataStorage<typename Triangulation<dim>::cell_iterator, QPData> history;
  // scene state
  double R0 = 0, H0 = 0, V0 = 0, mass0 = 0;
  double top_travel = 0, bottom_travel = 0;
  double stiffness_scale = 1, cell_size = 1, max_force_level = 0;
  bool have_prev = false;
  int step = 0;
  unsigned long attempt = 0;  ///< increments tried, cuts included (QPData::start_attempt)
  SceneResult result;
  std::vector<std::pair<double, std::string>> pvd;
  std::ofstream newton_log;
  std::chrono::steady_clock::time_point t_start;
  // the running load program (only that of the scene's type is used)
  DieProgram die;
  IsostaticProgram iso;
  HomogeneousProgram homog;
  CheckpointStore checkpoints;
  std::chrono::steady_clock::time_point last_checkpoint;
};

template <int dim>
PressSolver<dim>::PressSolver(const SceneParameters& p, const Material& m, MPI_Comm c)
    : prm(p),
      material(m),
      comm(c),
      pcout(std::cout, Utilities::MPI::this_mpi_process(c) == 0 && p.verbosity > 0),
      timer(pcout, TimerOutput::never, TimerOutput::wall_times),
      tria(c),
      fe(FE_Q<dim>(p.degree), dim),
      dof_handler(tria),
      quadrature(p.degree + 1),
      face_quadrature(p.degree + 1),
      checkpoints(p.checkpoint_folder(), p.scene_hash, c) {
  // isostatic: the first pressure increment is a small fraction of the target, then the
  // increments are sized by the volumetric strain
  iso.dp = std::min(p.target_pressure, 1e-3 * p.target_pressure);
}

template <int dim>
Tensor<2, 3> PressSolver<dim>::shape_grad3(const FEValues<dim>& fv, unsigned i, unsigned q,
                                          double r) const {
  Tensor<2, 3> G;
  const unsigned c = fe.system_to_component_index(i).first;
  const Tensor<1, dim> g = fv.shape_grad(i, q);
  if constexpr (dim == 3) {
    for (unsigned d = 0; d < 3; ++d) G[c][d] = g[d];
  } else {
    const unsigned m = (c == 0) ? 0 : 2;  // r -> x, z -> z; theta -> y
    G[m][0] = g[0];
    G[m][2] = g[1];
    if (c == 0) G[1][1] = fv.shape_value(i, q) / r;
  }
  return G;
}

template <int dim>
Tensor<2, 3> PressSolver<dim>::grad3(const Tensor<1, dim>& v, const Tensor<2, dim>& g,
                                    double r) const {
  Tensor<2, 3> G;
  if constexpr (dim == 3) {
    (void)v;
    (void)r;
    for (unsigned a = 0; a < 3; ++a)
      for (unsigned b = 0; b < 3; ++b) G[a][b] = g[a][b];
  } else {
    G[0][0] = g[0][0];
    G[0][2] = g[0][1];
    G[2][0] = g[1][0];
    G[2][2] = g[1][1];
    G[1][1] = v[0] / r;
  }
  return G;
}

template <int dim>
void PressSolver<dim>::make_grid() {
  const double R = prm.diameter / 2, H = prm.height;
  R0 = R;
  H0 = H;
  auto classify = [&](double tol) {
    double zmax = -1e300;
    for (const auto& cell : tria.active_cell_iterators())
      for (const auto v : cell->vertex_indices()) zmax = std::max(zmax, cell->vertex(v)[dim - 1]);
    for (const auto& cell : tria.active_cell_iterators())
      for (const auto f : cell->face_indices())
        if (cell->face(f)->at_boundary()) {
          const Point<dim> c = cell->face(f)->center();
          types::boundary_id id = kLoaded;
          if (std::abs(c[0]) < tol) id = kSymX;
          else if (std::abs(c[1]) < tol) id = kSymY;
          else if (dim == 3 && std::abs(c[dim - 1]) < tol) id = kSymZ;
          else if (std::abs(c[dim - 1] - zmax) < tol) id = kTopPlane;
          cell->face(f)->set_boundary_id(id);
        }
  };
  if (prm.type == "die") {
    if (!axi) throw std::runtime_error("die pressing is axisymmetric: set Geometry = axisymmetric");
    if (prm.shape != "cylinder") throw std::runtime_error("die pressing: Shape = cylinder");
    GridGenerator::subdivided_hyper_rectangle(
        tria, std::vector<unsigned>{unsigned(prm.cells_radial), unsigned(prm.cells_axial)},
        Point<dim>(), Point<dim>(R, H), true);  // ids 0 axis, 1 wall, 2 bottom, 3 top
  } else if (prm.shape == "file") {
    GridIn<dim> gi;
    gi.attach_triangulation(tria);
    std::ifstream in(prm.mesh_file);
    if (!in) throw std::runtime_error("Mesh file '" + prm.mesh_file + "' cannot be read");
    gi.read_msh(in);
    classify(1e-8 * GridTools::diameter(tria));
  } else if (prm.shape == "block") {
    std::vector<unsigned> n(dim, unsigned(prm.cells_radial));
    Point<dim> p2;
    for (unsigned d = 0; d < dim; ++d) p2[d] = (d == dim - 1) ? H / (axi ? 1 : 2) : R;
    GridGenerator::subdivided_hyper_rectangle(tria, n, Point<dim>(), p2, false);
    classify(1e-10);
  } else if (axi && (prm.shape == "cylinder" || prm.shape == "hollow")) {
    // half section: z in [0, H/2] with the symmetry plane z = 0
    const double ri = prm.shape == "hollow" ? prm.hole_diameter / 2 : 0.0;
    GridGenerator::subdivided_hyper_rectangle(
        tria, std::vector<unsigned>{unsigned(prm.cells_radial), unsigned(prm.cells_axial)},
        Point<dim>(ri, 0), Point<dim>(R, H / 2), false);
    classify(1e-10);
  } else if (axi && prm.shape == "stepped") {
    // half section: wide part z in [0, H/2 - hs/2], narrow part (step diameter) above it
    const double rs = prm.step_diameter / 2, zs = H / 2 - prm.step_height / 2;
    if (rs >= R || zs <= 0) throw std::runtime_error("stepped: need step diameter < D, step height < H");
    const unsigned n_in = std::max(1u, unsigned(std::lround(prm.cells_radial * rs / R)));
    const unsigned n_out = std::max(1u, unsigned(prm.cells_radial) - n_in);
    const unsigned nz1 = std::max(1u, unsigned(std::lround(prm.cells_axial * zs / (H / 2))));
    const unsigned nz2 = std::max(1u, unsigned(prm.cells_axial) - nz1);
    std::vector<double> sr1(n_in, rs / n_in), sr2(n_out, (R - rs) / n_out);
    std::vector<double> srw = sr1;
    srw.insert(srw.end(), sr2.begin(), sr2.end());
    Triangulation<dim> a, b;
    GridGenerator::subdivided_hyper_rectangle(a, {srw, std::vector<double>(nz1, zs / nz1)},
                                              Point<dim>(0, 0), Point<dim>(R, zs));
    GridGenerator::subdivided_hyper_rectangle(b, {sr1, std::vector<double>(nz2, (H / 2 - zs) / nz2)},
                                              Point<dim>(0, zs), Point<dim>(rs, H / 2));
    Triangulation<dim> merged;
    GridGenerator::merge_triangulations(a, b, merged);
    tria.copy_triangulation(merged);
    classify(1e-10);
  } else {
    throw std::runtime_error("Shape '" + prm.shape + "' is not available for " + prm.geometry +
                             " " + prm.type + " scenes (3D parts: Shape = file or block)");
  }
  tria.refine_global(unsigned(prm.refinement));
  double hmin = GridTools::minimal_cell_diameter(tria);
  cell_size = hmin / std::sqrt(double(dim)) / prm.degree;
}

template <int dim>
void PressSolver<dim>::setup_system() {
  TimerOutput::Scope scope(timer, "setup");
  dof_handler.distribute_dofs(fe);
  owned = dof_handler.locally_owned_dofs();
  DoFTools::extract_locally_relevant_dofs(dof_handler, relevant);
  const FEValuesExtractors::Scalar uz(dim - 1);
  top_z_dofs = DoFTools::extract_boundary_dofs(dof_handler, fe.component_mask(uz), {kTop});
  bottom_z_dofs = DoFTools::extract_boundary_dofs(dof_handler, fe.component_mask(uz), {kBottom});
  // the full coupling pattern: valid for every constraint set of every phase
  DynamicSparsityPattern dsp(relevant);
  DoFTools::make_sparsity_pattern(dof_handler, dsp);
  SparsityTools::distribute_sparsity_pattern(dsp, owned, comm, relevant);
  K.reinit(owned, owned, dsp, comm);
  for (Vec* v : {&residual, &du, &du_prev, &u_total, &u_geom}) v->reinit(owned, comm);
  for (Vec* v : {&du_ghost, &u_total_ghost, &u_geom_ghost, &du_prev_ghost}) v->reinit(owned, relevant, comm);
  mapping_geom = std::make_unique<MappingQEulerian<dim, Vec>>(prm.degree, dof_handler, u_geom_ghost);
  mapping_current = std::make_unique<MappingQEulerian<dim, Vec>>(prm.degree, dof_handler, u_total_ghost);
  // history
  const MaterialState s0 = material.initial_state(prm.initial_density);
  for (const auto& cell : tria.active_cell_iterators())
    if (cell->is_locally_owned()) {
      history.initialize(cell, quadrature.size());
      for (auto& d : history.get_data(cell)) d->old_state = d->new_state = s0;
    }
  // initial stiffness scale: the tangent of a zero increment
  MaterialState tmp;
  SymmetricTensor<4, 3> C;
  material.update(s0, SymmetricTensor<2, 3>(), tmp, &C);
  stiffness_scale = std::max(1e-12, C[0][0][0][0]);
  // initial volume, mass
  FEValues<dim> fv(*mapping_current, fe, quadrature, update_quadrature_points | update_JxW_values);
  double V = 0;
  for (const auto& cell : dof_handler.active_cell_iterators())
    if (cell->is_locally_owned()) {
      fv.reinit(cell);
      for (unsigned q = 0; q < quadrature.size(); ++q) V += fv.JxW(q) * radius_weight(fv.quadrature_point(q));
    }
  V0 = Utilities::MPI::sum(V, comm);
  mass0 = V0 * prm.initial_density;
  result.n_dofs = int(dof_handler.n_dofs());
  result.n_cells = int(tria.n_global_active_cells());
}

// A function of the position: displacement increment slope * x (homogeneous) or a constant.
template <int dim>
class AffineIncrement : public Function<dim> {
 public:
  AffineIncrement(const Tensor<1, 3>& strain) : Function<dim>(dim), e(strain) {}
  double value(const Point<dim>& p, unsigned c) const override {
    const unsigned m = (dim == 2 && c == 1) ? 2 : c;
    return e[m] * p[c];
  }
  Tensor<1, 3> e;
};

template <int dim>
void PressSolver<dim>::make_constraints(const IncrementLoad& load) {
  constraints_inhom.clear();
  constraints_inhom.reinit(relevant);
  DoFTools::make_hanging_node_constraints(dof_handler, constraints_inhom);
  const Mapping<dim>& map = *mapping_geom;
  auto fix = [&](types::boundary_id id, unsigned comp, double value) {
    VectorTools::interpolate_boundary_values(map, dof_handler, id,
                                             Functions::ConstantFunction<dim>(value, dim),
                                             constraints_inhom,
                                             fe.component_mask(FEValuesExtractors::Scalar(comp)));
  };
  if (prm.type == "die") {
    fix(kAxis, 0, 0.0);
    fix(kBottom, dim - 1, load.bottom);
    if (load.top_active) fix(kTop, dim - 1, -load.top);
  } else if (prm.type == "isostatic") {
    fix(kSymX, 0, 0.0);
    fix(kSymY, 1, 0.0);
    if (dim == 3) fix(kSymZ, dim - 1, 0.0);
    if (prm.plane_strain) fix(kTopPlane, dim - 1, 0.0);
  } else {  // homogeneous: affine displacement increment on the whole boundary
    AffineIncrement<dim> f(load.strain);
    for (types::boundary_id id : {kSymX, kSymY, kSymZ, kLoaded, kTopPlane})
      VectorTools::interpolate_boundary_values(map, dof_handler, id, f, constraints_inhom);
  }
  constraints_inhom.close();
  constraints_hom.clear();
  constraints_hom.reinit(relevant);
  constraints_hom.merge(constraints_inhom, AffineConstraints<double>::left_object_wins);
  for (const auto& line : constraints_hom.get_lines()) constraints_hom.set_inhomogeneity(line.index, 0.0);
  constraints_hom.close();
}

template <int dim>
AssemblyInfo PressSolver<dim>::assemble(const Vec& du_owned, const IncrementLoad& load, bool matrix,
                                        const AffineConstraints<double>& constraints) {
  TimerOutput::Scope scope(timer, "assemble (with the local returns)");
  AssemblyInfo info;
  du_ghost = du_owned;
  if (matrix) K = 0;
  residual = 0;
  const unsigned n = fe.n_dofs_per_cell(), nq = quadrature.size(), nfq = face_quadrature.size();
  FEValues<dim> fv(*mapping_geom, fe, quadrature,
                   update_values | update_gradients | update_quadrature_points | update_JxW_values);
  FEFaceValues<dim> ffv(*mapping_geom, fe, face_quadrature,
                        update_values | update_quadrature_points | update_normal_vectors |
                            update_JxW_values);
  const FEValuesExtractors::Vector disp(0);
  FullMatrix<double> cm(n, n);
  Vector<double> cr(n);
  std::vector<types::global_dof_index> dofs(n);
  std::vector<Tensor<1, dim>> vals(nq), fvals(nfq), ftot(nfq), fgeom(nfq);
  std::vector<Tensor<2, dim>> grads(nq);
  std::vector<SymmetricTensor<2, 3>> eps(n), Ceps(n);
  SymmetricTensor<4, 3> C;
  const WallLip lip = wall_lip(load);
  double force2 = 0, top = 0, bottom = 0, wall_r = 0, wall_z = 0, stiff = 0;
  bool ok = true;
  std::string msg;
  const double kappa = prm.penalty * stiffness_scale / cell_size;
  const double slip_d = slip_regularisation_length(load);
  for (const auto& cell : dof_handler.active_cell_iterators()) {
    if (!cell->is_locally_owned()) continue;
    fv.reinit(cell);
    cm = 0;
    cr = 0;
    fv[disp].get_function_values(du_ghost, vals);
    fv[disp].get_function_gradients(du_ghost, grads);
    auto qpd = history.get_data(cell);
    for (unsigned q = 0; q < nq; ++q) {
      const Point<dim>& x = fv.quadrature_point(q);
      const double r = axi ? x[0] : 1.0;
      const double w = fv.JxW(q) * radius_weight(x);
      const SymmetricTensor<2, 3> deps = symmetrize(grad3(vals[q], grads[q], r));
      QPData& d = *qpd[q];
      // From the root of this point's last accepted iterate in this attempt: the implicit
      // rule's local roots then do not swap under the global corrections (material.hpp,
      // ReturnStart).
      const LocalRoot* start = d.start_attempt == attempt && d.start.valid ? &d.start : nullptr;
      d.last = material.update(d.old_state, deps, d.new_state, matrix ? &C : nullptr, start);
      if (!d.last.ok) {
        if (ok) msg = d.last.message;
        ok = false;
        continue;
      }
      if (matrix) stiff = std::max(stiff, C[0][0][0][0]);
      const SymmetricTensor<2, 3>& sig = d.new_state.stress;
      for (unsigned i = 0; i < n; ++i) eps[i] = symmetrize(shape_grad3(fv, i, q, r));
      if (matrix)
        for (unsigned j = 0; j < n; ++j) Ceps[j] = C * eps[j];
      for (unsigned i = 0; i < n; ++i) {
        cr(i) -= (eps[i] * sig) * w;
        if (matrix)
          for (unsigned j = 0; j < n; ++j) cm(i, j) += (eps[i] * Ceps[j]) * w;
      }
    }
    for (unsigned i = 0; i < n; ++i) force2 += cr(i) * cr(i);
    // boundary loads
    for (const auto f : cell->face_indices()) {
      if (!cell->face(f)->at_boundary()) continue;
      const auto id = cell->face(f)->boundary_id();
      bool pressure_face = prm.type == "isostatic" && load.pressure != 0 &&
                           (id == kLoaded || (id == kTopPlane && !prm.plane_strain));
      if (pressure_face && prm.pressure_surfaces == "outer") {
        const Point<dim> c = cell->face(f)->center();  // reference configuration
        const double rc = dim == 3 ? std::hypot(c[0], c[1]) : c[0];
        pressure_face = rc >= R0 * (1 - 1e-8);
      }
      const bool wall_face = prm.type == "die" && id == kWall;
      if (!pressure_face && !wall_face) continue;
      ffv.reinit(cell, f);
      if (wall_face) {
        ffv[disp].get_function_values(du_ghost, fvals);
        ffv[disp].get_function_values(u_total_ghost, ftot);
        if (lip.active) ffv[disp].get_function_values(u_geom_ghost, fgeom);
      }
      for (unsigned q = 0; q < nfq; ++q) {
        const Point<dim>& x = ffv.quadrature_point(q);
        const double w = ffv.JxW(q) * radius_weight(x);
        Tensor<1, dim> t;                 // traction on the powder
        Tensor<2, dim> dt;                // d t / d du
        if (pressure_face) {
          t = -load.pressure * ffv.normal_vector(q);
        } else {
          // penetration at the end of the increment from displacements only (the wall faces
          // sit at r = R0 in the reference mesh): no round-off of the positions in the penalty.
          // Pushed out, the lip above the die's edge recedes with the point's height at the end of
          // the increment (reference z = the increment's geometry less its displacement).
          double lip_offset = 0, lip_slope = 0;
          if (lip.active) lip.at(x[dim - 1] - fgeom[q][dim - 1] + ftot[q][dim - 1] + fvals[q][dim - 1], lip_offset, lip_slope);
          const double pen = ftot[q][0] + fvals[q][0] - load.wall_gap - lip_offset;
          if (pen >= 0) {  // in contact (pen = 0: touching, active for the tangent)
            const double tn = kappa * pen;
            const double v = fvals[q][dim - 1];
            const double root = std::sqrt(v * v + slip_d * slip_d);
            const double s = slip_d > 0 ? v / root : (v > 0 ? 1.0 : (v < 0 ? -1.0 : 0.0));
            const double ds = slip_d > 0 ? slip_d * slip_d / (root * root * root) : 0.0;
            t[0] = -tn;
            t[dim - 1] = -prm.friction * tn * s;
            dt[0][0] = -kappa;
            dt[0][dim - 1] = kappa * lip_slope;  // d pen / d du_z = -lip_slope
            dt[dim - 1][0] = -prm.friction * kappa * s;
            dt[dim - 1][dim - 1] = -prm.friction * tn * ds + prm.friction * kappa * s * lip_slope;
            wall_r += tn * w;
            wall_z += t[dim - 1] * w;
          }
        }
        for (unsigned i = 0; i < n; ++i) {
          const unsigned ci = fe.system_to_component_index(i).first;
          const double phi_i = ffv.shape_value(i, q);
          cr(i) += phi_i * t[ci] * w;
          if (matrix && wall_face)
            for (unsigned j = 0; j < n; ++j) {
              const unsigned cj = fe.system_to_component_index(j).first;
              cm(i, j) -= phi_i * dt[ci][cj] * ffv.shape_value(j, q) * w;
            }
        }
      }
    }
    cell->get_dof_indices(dofs);
    for (unsigned i = 0; i < n; ++i) {
      if (top_z_dofs.is_element(dofs[i])) top += cr(i);
      if (bottom_z_dofs.is_element(dofs[i])) bottom -= cr(i);
    }
    if (matrix)
      constraints.distribute_local_to_global(cm, cr, dofs, K, residual);
    else
      constraints.distribute_local_to_global(cr, dofs, residual);
  }
  if (matrix) K.compress(VectorOperation::add);
  residual.compress(VectorOperation::add);
  info.ok = Utilities::MPI::min(ok ? 1 : 0, comm) == 1;
  if (!info.ok) {  // the message of the lowest failing rank
    const unsigned me = Utilities::MPI::this_mpi_process(comm);
    const unsigned who = Utilities::MPI::min(ok ? 1000000u : me, comm);
    info.message = Utilities::MPI::broadcast(comm, msg, who);
  }
  info.residual_norm = residual.l2_norm();
  info.force_level = std::sqrt(Utilities::MPI::sum(force2, comm));
  info.top_force = Utilities::MPI::sum(top, comm);
  info.bottom_force = Utilities::MPI::sum(bottom, comm);
  info.wall_r = Utilities::MPI::sum(wall_r, comm);
  info.wall_z = Utilities::MPI::sum(wall_z, comm);
  info.stiffness = Utilities::MPI::max(stiff, comm);
  return info;
}

template <int dim>
void PressSolver<dim>::solve_linear(Vec& x, const Vec& b) {
  TimerOutput::Scope scope(timer, "linear solve");
  x = 0;
  auto direct = [&]() {
    SolverControl sc(1, 0);
    TrilinosWrappers::SolverDirect::AdditionalData data(false, "Amesos_Klu");
    TrilinosWrappers::SolverDirect solver(sc, data);
    solver.solve(K, x, b);
  };
  if (prm.linear_solver == "direct") {
    direct();
  } else try {
    TrilinosWrappers::PreconditionAMG amg;
    TrilinosWrappers::PreconditionAMG::AdditionalData data;
    data.elliptic = true;
    data.higher_order_elements = prm.degree > 1;
    data.smoother_sweeps = 2;
    data.aggregation_threshold = 0.02;
    DoFTools::extract_constant_modes(dof_handler, ComponentMask(dim, true), data.constant_modes);
    amg.initialize(K, data);
    SolverControl sc(300, std::max(1e-300, prm.linear_tolerance * b.l2_norm()));
    SolverGMRES<Vec> gmres(sc, SolverGMRES<Vec>::AdditionalData(150, true));
    gmres.solve(K, x, b, amg);
  } catch (const SolverControl::NoConvergence& e) {
    // an ill-conditioned tangent (very soft powder against the stiff wall penalty): this one
    // system with the direct solver instead
    newton_log << "  GMRES + AMG: no convergence in " << e.last_step << " iterations (residual "
               << e.last_residual << "), this solve with the direct solver\n";
    x = 0;
    direct();
  }
}

template <int dim>
bool PressSolver<dim>::solve_increment(const IncrementLoad& load, double prediction_scale,
                                       int& iterations, std::string& message, AssemblyInfo& info) {
  ++attempt;  // a new increment, or a cut one again: no local root of before is a start
  // geometry of the increment: the configuration at mid-increment predicted from the previous
  // increment (or the start configuration)
  const bool predict = have_prev && prediction_scale != 0;
  u_geom = u_total;
  if (prm.midpoint && predict) u_geom.add(0.5 * prediction_scale, du_prev);
  u_geom_ghost = u_geom;
  make_constraints(load);
  if (prm.midpoint && !predict) {
    // no prediction (first increment of a phase): solve on the start configuration, then
    // again on the mid configuration of that solution
    int it1 = 0;
    if (!newton(load, false, it1, message, info)) return false;
    u_geom = u_total;
    u_geom.add(0.5, du);
    u_geom_ghost = u_geom;
    make_constraints(load);
    const bool ok = newton(load, true, iterations, message, info);
    iterations += it1;
    return ok;
  }
  if (predict) {
    du = du_prev;
    du *= prediction_scale;
  }
  return newton(load, predict, iterations, message, info);
}

// The frictionless (homogeneous) increment of the die: u_z linear between the punches' increments,
// u_r = 0, on the configuration of the increment. The first increments from the loose fill start
// from it. The tangent predictor gives nearly the same field (the elastic solution of a die is
// homogeneous) with the same residual, the friction that the homogeneous field leaves unbalanced
// (|R|/F = 0.48 whatever the increment: the fill sits at the apex of a vanishing surface, so the
// response is homogeneous of degree one in the increment and cutting cannot help), but its small
// Poisson u_r puts the wall in contact. From the lift (u_r = 0 exactly) the Newton on the
// steep-cap model of docs/material.md "Robustness" 3 went through step 1 where it had stopped.
template <int dim>
void PressSolver<dim>::die_lift(const IncrementLoad& load, Vec& out) const {
  const double z_bottom = bottom_travel, h = current_height();
  const double du_bottom = load.bottom, du_top = -load.top;
  class Lift : public Function<dim> {
   public:
    Lift(double z_bottom, double height, double u_bottom, double u_top)
        : Function<dim>(dim), zb(z_bottom), hh(height), ub(u_bottom), ut(u_top) {}
    double value(const Point<dim>& x, unsigned c) const override {
      return c == dim - 1 ? ub + (ut - ub) * (x[dim - 1] - zb) / hh : 0.0;
    }
    double zb, hh, ub, ut;
  } lift(z_bottom, h, du_bottom, du_top);
  VectorTools::interpolate(*mapping_geom, dof_handler, lift, out);
}

template <int dim>
bool PressSolver<dim>::newton(const IncrementLoad& load, bool predict, int& iterations,
                              std::string& message, AssemblyInfo& info) {
  std::ostringstream log;
  auto log_line = [&](int it, const AssemblyInfo& a, double dnorm, double alpha) {
    log << "  step " << step + 1 << " it " << it << " |R| " << std::scientific << std::setprecision(3)
        << a.residual_norm << " |R|/F " << a.residual_norm / std::max(a.force_level, 1e-300)
        << " |du| " << dnorm << " alpha " << std::defaultfloat << alpha << '\n';
    if (prm.verbosity > 1) pcout << log.str().substr(log.str().rfind("  step"));
  };
  iterations = 0;
  Vec delta(owned, comm), trial(owned, comm);
  bool started = false;
  if (predict) {  // du holds the initial guess
    constraints_inhom.distribute(du);
    info = assemble(du, load, true, constraints_hom);
    started = info.ok;
    if (started) accept_local_roots();
    else log << "  predictor refused by the material: " << info.message << '\n';
  }
  if (!started && !have_prev && prm.type == "die" && load.top_active) {
    die_lift(load, du);
    constraints_inhom.distribute(du);
    info = assemble(du, load, true, constraints_hom);
    started = info.ok;
    if (started) accept_local_roots();
    else log << "  die lift refused by the material: " << info.message << '\n';
  }
  if (!started) {
    // tangent predictor: linearised step from du = 0 with the prescribed boundary increments
    du = 0;
    info = assemble(du, load, true, constraints_inhom);
    if (!info.ok) {
      message = "material refused the zero increment: " + info.message;
      newton_log << log.str();
      return false;
    }
    solve_linear(delta, residual);
    constraints_inhom.distribute(delta);
    du = delta;
    ++iterations;
    info = assemble(du, load, true, constraints_hom);
    if (!info.ok) {
      message = "material refused the tangent predictor: " + info.message;
      newton_log << log.str();
      return false;
    }
    accept_local_roots();
  }
  log_line(iterations, info, du.l2_norm(), 1.0);
  const double tol = prm.newton_tolerance;
  // force level: this increment's internal forces, but not below 1 % of the largest seen in
  // the scene (an unloaded part has no force level of its own)
  auto level = [&](const AssemblyInfo& a) {
    return std::max({a.force_level, 1e-2 * max_force_level, 1e-300});
  };
  for (; iterations <= prm.max_newton; ++iterations) {
    const double fl = level(info);
    if (info.residual_norm <= tol * fl) {
      newton_log << log.str();
      max_force_level = std::max(max_force_level, info.force_level);
      return true;
    }
    if (iterations == prm.max_newton) break;
    solve_linear(delta, residual);
    constraints_hom.distribute(delta);
    const double dnorm = delta.l2_norm();
    double alpha = 1.0;
    AssemblyInfo ti;
    const double r0 = info.residual_norm;
    for (int ls = 0; ls < 6; ++ls) {
      trial = du;
      trial.add(alpha, delta);
      ti = assemble(trial, load, true, constraints_hom);
      const bool decrease = ti.ok && ti.residual_norm < (1 - 1e-4 * alpha) * r0;
      if (ti.ok && (decrease || !prm.line_search || ls == 5)) break;
      if (!prm.line_search && !ti.ok) break;
      alpha *= 0.5;
    }
    if (!ti.ok) {
      message = "line search: material refused every trial: " + ti.message;
      newton_log << log.str();
      return false;
    }
    du = trial;
    info = ti;
    accept_local_roots();
    log_line(iterations + 1, info, alpha * dnorm, alpha);
    if (!std::isfinite(info.residual_norm)) break;
    // small correction with a near-converged residual: accept
    if (alpha * dnorm <= prm.displacement_tolerance * std::max(du.l2_norm(), 1e-300) &&
        info.residual_norm <= 1e3 * tol * level(info)) {
      ++iterations;
      newton_log << log.str();
      max_force_level = std::max(max_force_level, info.force_level);
      return true;
    }
  }
  message = "Newton did not converge in " + std::to_string(prm.max_newton) + " iterations";
  newton_log << log.str();
  return false;
}

template <int dim>
double PressSolver<dim>::softening_change() const {
  double change = 0.0;
  for (const auto& cell : dof_handler.active_cell_iterators()) {
    if (!cell->is_locally_owned()) continue;
    for (const auto& d : history.get_data(cell)) {
      const double g_old = material.unloading_factor(d->old_state), g_new = material.unloading_factor(d->new_state);
      if (g_old < 1.0 || g_new < 1.0) change = std::max(change, std::fabs(std::log(g_new / g_old)));
    }
  }
  return Utilities::MPI::max(change, comm);
}

template <int dim>
bool PressSolver<dim>::any_point_softened() const {
  int softened = 0;
  for (const auto& cell : dof_handler.active_cell_iterators()) {
    if (!cell->is_locally_owned() || softened) continue;
    for (const auto& d : history.get_data(cell))
      if (material.unloading_factor(d->old_state) < 1.0) softened = 1;
  }
  return Utilities::MPI::max(softened, comm) > 0;
}

template <int dim>
void PressSolver<dim>::accept_increment() {
  TimerOutput::Scope scope(timer, "accept (stress rotation, mesh motion)");
  // stress rotation (Hughes-Winget) with the spin of the increment, then old <- new
  du_ghost = du;
  FEValues<dim> fv(*mapping_geom, fe, quadrature, update_values | update_gradients | update_quadrature_points);
  const FEValuesExtractors::Vector disp(0);
  std::vector<Tensor<1, dim>> vals(quadrature.size());
  std::vector<Tensor<2, dim>> grads(quadrature.size());
  const Tensor<2, 3> I = unit_symmetric_tensor<3>();
  for (const auto& cell : dof_handler.active_cell_iterators()) {
    if (!cell->is_locally_owned()) continue;
    fv.reinit(cell);
    fv[disp].get_function_values(du_ghost, vals);
    fv[disp].get_function_gradients(du_ghost, grads);
    auto qpd = history.get_data(cell);
    for (unsigned q = 0; q < quadrature.size(); ++q) {
      const double r = axi ? fv.quadrature_point(q)[0] : 1.0;
      const Tensor<2, 3> G = grad3(vals[q], grads[q], r);
      const Tensor<2, 3> W = 0.5 * (G - transpose(G));
      MaterialState& s = qpd[q]->new_state;
      if (W.norm() > 1e-14) {
        const Tensor<2, 3> Rot = invert(I - 0.5 * W) * (I + 0.5 * W);
        s.stress = symmetrize(Tensor<2, 3>(Rot * Tensor<2, 3>(s.stress) * transpose(Rot)));
      }
      qpd[q]->old_state = s;
    }
  }
  u_total += du;
  u_total_ghost = u_total;
  du_prev = du;
  have_prev = true;
}

template <int dim>
double PressSolver<dim>::volumetric_increment() {
  du_ghost = du;
  FEValues<dim> fv(*mapping_geom, fe, quadrature,
                   update_values | update_gradients | update_quadrature_points | update_JxW_values);
  const FEValuesExtractors::Vector disp(0);
  std::vector<Tensor<1, dim>> vals(quadrature.size());
  std::vector<Tensor<2, dim>> grads(quadrature.size());
  double e = 0, V = 0;
  for (const auto& cell : dof_handler.active_cell_iterators()) {
    if (!cell->is_locally_owned()) continue;
    fv.reinit(cell);
    fv[disp].get_function_values(du_ghost, vals);
    fv[disp].get_function_gradients(du_ghost, grads);
    for (unsigned q = 0; q < quadrature.size(); ++q) {
      const Point<dim>& x = fv.quadrature_point(q);
      const double w = fv.JxW(q) * radius_weight(x);
      e += trace(grad3(vals[q], grads[q], axi ? x[0] : 1.0)) * w;
      V += w;
    }
  }
  return Utilities::MPI::sum(e, comm) / Utilities::MPI::sum(V, comm);
}

// delta of the regularised friction, proportional to the increment's punch travel (to the wall
// opening's while ejecting): the friction that a wall point mobilises then depends on its slip
// relative to the punch, a rate-independent law, and not on the size of the increment. With
// delta a fixed fraction of D (up to session 9) a small increment mobilised less friction: the
// increments that land the load on its target are small, and over the last four of the default
// scene the bottom punch pressure rose from 4.60 to 4.66 GPa at a top pressure of 5.
template <int dim>
double PressSolver<dim>::slip_regularisation_length(const IncrementLoad& load) const {
  const double travel = std::max(std::abs(load.top), std::abs(load.bottom));
  return prm.slip_regularisation * (travel > 0 ? travel : prm.eject_increment * R0);
}

template <int dim>
double PressSolver<dim>::current_height() const {
  return H0 - top_travel - bottom_travel;
}

template <int dim>
std::vector<FieldSample> PressSolver<dim>::sample_field() {
  FEValues<dim> fv(*mapping_current, fe, quadrature, update_quadrature_points | update_JxW_values);
  std::vector<double> flat;
  for (const auto& cell : dof_handler.active_cell_iterators()) {
    if (!cell->is_locally_owned()) continue;
    fv.reinit(cell);
    auto qpd = history.get_data(cell);
    for (unsigned q = 0; q < quadrature.size(); ++q) {
      const Point<dim>& x = fv.quadrature_point(q);
      const MaterialState& s = qpd[q]->old_state;
      for (unsigned d = 0; d < 3; ++d) flat.push_back(d < dim ? x[d] : 0.0);
      flat.push_back(s.density);
      flat.push_back(s.density_plast);
      flat.push_back(-trace(s.stress) / 3);
      flat.push_back(deviator(s.stress).norm());
      flat.push_back(fv.JxW(q) * radius_weight(x));
    }
  }
  std::vector<std::vector<double>> all = Utilities::MPI::gather(comm, flat, 0);
  std::vector<FieldSample> out;
  for (const auto& v : all)
    for (size_t k = 0; k + 8 <= v.size(); k += 8) {
      FieldSample f;
      f.x = {{v[k], v[k + 1], v[k + 2]}};
      f.density = v[k + 3];
      f.density_plast = v[k + 4];
      f.p = v[k + 5];
      f.tau = v[k + 6];
      f.weight = v[k + 7];
      out.push_back(f);
    }
  return out;
}

template <int dim>
IncrementRecord PressSolver<dim>::measure(const std::string& phase, double load_value,
                                          const AssemblyInfo& info, const IncrementLoad& load,
                                          int iterations, int cuts) {
  IncrementRecord rec;
  rec.step = step;
  rec.phase = phase;
  rec.load = load_value;
  rec.top_displacement = top_travel;
  rec.bottom_displacement = bottom_travel;
  rec.top_force = info.top_force;
  rec.bottom_force = info.bottom_force;
  rec.wall_force_z = info.wall_z;
  rec.wall_force_r = info.wall_r;
  rec.punch_pressure = info.top_force / (kPi * R0 * R0);
  rec.applied_pressure = load.pressure;
  rec.newton_iterations = iterations;
  rec.cuts = cuts;
  FEValues<dim> fv(*mapping_current, fe, quadrature, update_quadrature_points | update_JxW_values);
  double V = 0, rho = 0, rmin = 1e300, rmax = -1e300, pm = 0, tm = 0, pl = 0;
  double pd[3] = {0, 0, 0};
  double xmax[3] = {-1e300, -1e300, -1e300}, xmin[3] = {1e300, 1e300, 1e300};
  for (const auto& cell : dof_handler.active_cell_iterators()) {
    if (!cell->is_locally_owned()) continue;
    fv.reinit(cell);
    for (const auto& v : mapping_current->get_vertices(cell))
      for (unsigned d = 0; d < dim; ++d) {
        xmax[d] = std::max(xmax[d], v[d]);
        xmin[d] = std::min(xmin[d], v[d]);
      }
    auto qpd = history.get_data(cell);
    for (unsigned q = 0; q < quadrature.size(); ++q) {
      const double w = fv.JxW(q) * radius_weight(fv.quadrature_point(q));
      const MaterialState& s = qpd[q]->old_state;
      V += w;
      rho += s.density * w;
      rmin = std::min(rmin, s.density);
      rmax = std::max(rmax, s.density);
      pm += -trace(s.stress) / 3 * w;
      tm += deviator(s.stress).norm() * w;
      pl += (s.plastic ? 1.0 : 0.0) * w;
      for (unsigned d = 0; d < 3; ++d) pd[d] -= s.stress[d][d] * w;
    }
  }
  V = Utilities::MPI::sum(V, comm);
  rec.volume = V;
  rec.mean_density = Utilities::MPI::sum(rho, comm) / V;
  rec.geometric_density = mass0 / V;
  rec.min_density = Utilities::MPI::min(rmin, comm);
  rec.max_density = Utilities::MPI::max(rmax, comm);
  rec.mean_p = Utilities::MPI::sum(pm, comm) / V;
  rec.mean_tau = Utilities::MPI::sum(tm, comm) / V;
  rec.plastic_fraction = Utilities::MPI::sum(pl, comm) / V;
  for (unsigned d = 0; d < 3; ++d) rec.mean_p_dir[d] = Utilities::MPI::sum(pd[d], comm) / V;
  for (unsigned d = 0; d < dim; ++d) {
    xmax[d] = Utilities::MPI::max(xmax[d], comm);
    xmin[d] = -Utilities::MPI::max(-xmin[d], comm);
  }
  rec.height = xmax[dim - 1] - xmin[dim - 1];
  rec.radius = xmax[0];
  rec.wall_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  // die wall profile (pressure and friction stress along the wall)
  if (prm.type == "die") {
    FEFaceValues<dim> ffv(*mapping_current, fe, face_quadrature, update_values | update_quadrature_points);
    const double kappa = prm.penalty * stiffness_scale / cell_size;
    const double slip_d = slip_regularisation_length(load);
    const FEValuesExtractors::Vector disp(0);
    std::vector<Tensor<1, dim>> dv(face_quadrature.size()), ut(face_quadrature.size());
    du_ghost = du;
    const WallLip lip = wall_lip(load);
    std::vector<double> flat;
    for (const auto& cell : dof_handler.active_cell_iterators()) {
      if (!cell->is_locally_owned()) continue;
      for (const auto f : cell->face_indices())
        if (cell->face(f)->at_boundary() && cell->face(f)->boundary_id() == kWall) {
          ffv.reinit(cell, f);
          ffv[disp].get_function_values(du_ghost, dv);
          ffv[disp].get_function_values(u_total_ghost, ut);
          for (unsigned q = 0; q < face_quadrature.size(); ++q) {
            const Point<dim>& x = ffv.quadrature_point(q);
            double lip_offset = 0, lip_slope = 0;
            lip.at(x[dim - 1], lip_offset, lip_slope);  // the current configuration: x is the end position
            const double pen = ut[q][0] - load.wall_gap - lip_offset;
            const double tn = pen > 0 ? kappa * pen : 0.0;
            const double v = dv[q][dim - 1];
            const double s = slip_d > 0 ? v / std::sqrt(v * v + slip_d * slip_d) : 0.0;
            flat.push_back(x[dim - 1]);
            flat.push_back(tn);
            flat.push_back(-prm.friction * tn * s);
          }
        }
    }
    auto all = Utilities::MPI::gather(comm, flat, 0);
    for (const auto& v : all)
      for (size_t k = 0; k + 3 <= v.size(); k += 3) result.wall_profile.push_back({step, v[k], v[k + 1], v[k + 2]});
  }
  return rec;
}

template <int dim>
void PressSolver<dim>::write_output(const std::string& phase) {
  TimerOutput::Scope scope(timer, "output (vtu, pvd)");
  if (!prm.write_vtu) return;
  DataOut<dim> data_out;
  data_out.attach_dof_handler(dof_handler);
  std::vector<std::string> names(dim, "displacement");
  std::vector<DataComponentInterpretation::DataComponentInterpretation> interp(
      dim, DataComponentInterpretation::component_is_part_of_vector);
  data_out.add_data_vector(u_total_ghost, names, DataOut<dim>::type_dof_data, interp);
  const unsigned nc = tria.n_active_cells();
  Vector<float> rho(nc), rhop(nc), p(nc), tau(nc), plastic(nc), rank(nc);
  for (const auto& cell : tria.active_cell_iterators()) {
    if (!cell->is_locally_owned()) continue;
    const unsigned k = cell->active_cell_index();
    auto qpd = history.get_data(cell);
    const double per_point = 1.0 / double(qpd.size());  // cell means over its quadrature points
    for (const auto& d : qpd) {
      rho[k] += float(d->old_state.density * per_point);
      rhop[k] += float(d->old_state.density_plast * per_point);
      p[k] += float(-trace(d->old_state.stress) / 3 * per_point);
      tau[k] += float(deviator(d->old_state.stress).norm() * per_point);
      plastic[k] += float((d->old_state.plastic ? 1.0 : 0.0) * per_point);
    }
    rank[k] = float(tria.locally_owned_subdomain());
  }
  data_out.add_data_vector(rho, "density");
  data_out.add_data_vector(rhop, "density_plast");
  data_out.add_data_vector(p, "p");
  data_out.add_data_vector(tau, "tau");
  data_out.add_data_vector(plastic, "plastic");
  data_out.add_data_vector(rank, "rank");
  data_out.build_patches(*mapping_current, unsigned(prm.degree), DataOut<dim>::curved_inner_cells);
  const std::string dir = prm.output_directory + "/";
  const std::string pvtu = data_out.write_vtu_with_pvtu_record(dir, prm.output_name, unsigned(step), comm, 4);
  pvd.emplace_back(double(step), pvtu);
  if (Utilities::MPI::this_mpi_process(comm) == 0) {
    std::ofstream out(dir + prm.output_name + ".pvd");
    DataOutBase::write_pvd_record(out, pvd);
  }
  (void)phase;
}

template <int dim>
bool PressSolver<dim>::do_increment(const IncrementLoad& load, double prediction_scale,
                                    AssemblyInfo& info, int& iterations) {
  std::string msg;
  const bool ok = solve_increment(load, prediction_scale, iterations, msg, info);
  if (!ok) {
    newton_log << "  step " << step + 1 << " cut: " << msg << '\n';
    if (prm.verbosity > 1) pcout << "    cut: " << msg << '\n';
  }
  return ok;
}

template <int dim>
void PressSolver<dim>::count_cut(int& cuts, const char* phase) {
  ++cuts;
  ++result.total_cuts;
  if (cuts > prm.max_cuts)
    throw TooManyCuts(std::string(phase) + ": too many cuts at step " + std::to_string(step + 1));
}

// ---------------------------------------------------------------- die pressing
// The loops below keep their state in `die` (DieProgram) and end every accepted increment with
// increment_done() (a checkpoint when due), after the state for the next increment is set and,
// at the end of a phase, the next phase is started: a checkpoint always continues cleanly.
template <int dim>
void PressSolver<dim>::run_die() {
  DieProgram& s = die;
  const double area = kPi * R0 * R0;
  const bool dbl = prm.action == "double";
  const bool pushed_out = prm.eject_by == "push";
  const double x = prm.strain_increment;
  // the rate and the load's time left on every line (the load's progress in ln p under pressure
  // control, in travel under travel control; the other phases' lengths are not known ahead)
  double last_wall = result.curve.empty() ? 0.0 : result.curve.back().wall_time;
  const bool by_pressure_control = prm.control == "pressure";
  auto log_inc = [&](const IncrementRecord& r) {
    double fraction = 0.0;
    if (r.phase == "load" && !result.curve.empty()) {
      const IncrementRecord& first = result.curve.front();
      fraction = by_pressure_control
                     ? log_pressure_fraction(r.punch_pressure, first.punch_pressure, prm.target_pressure)
                     : (r.top_displacement + r.bottom_displacement) / (prm.target_displacement * H0);
    }
    pcout << std::setw(4) << r.step << " " << std::setw(6) << r.phase << " travel "
          << std::setprecision(5) << (r.top_displacement + r.bottom_displacement) / H0
          << " P_top " << r.punch_pressure << " P_bot " << r.bottom_force / area << " rho "
          << r.mean_density << " [" << r.min_density << ", " << r.max_density << "] it "
          << r.newton_iterations << (r.cuts ? " cuts " + std::to_string(r.cuts) : std::string())
          << progress_tail(r.wall_time, last_wall, result.curve.front().wall_time, fraction)
          << std::endl;  // flushed: a run redirected to a file and killed keeps its progress
  };
  auto record = [&](const std::string& phase, const AssemblyInfo& info, int it) {
    ++step;
    IncrementRecord r = measure(phase, top_travel + bottom_travel, info, s.load, it, s.cuts);
    result.curve.push_back(r);
    result.total_newton_iterations += it;
    log_inc(r);
    if (prm.vtu_every > 0 && step % prm.vtu_every == 0) write_output(phase);
    return r;
  };
  // one increment of the phase's size `size` (predicted from the last accepted one, s.last_d);
  // a failed one halves `size` and counts a cut
  auto try_increment = [&](double& size, const char* phase, AssemblyInfo& info, int& it) {
    const double scale = s.last_d != 0 ? size / s.last_d : 0;
    if (do_increment(s.load, scale, info, it)) return true;
    size *= 0.5;
    count_cut(s.cuts, phase);
    return false;
  };
  // ends the running phase (its outputs) and starts the next one that the scene has
  auto next_phase = [&]() {
    if (s.phase == DieProgram::kLoad) {
      result.max_load_field = sample_field();
      write_output("load");
      s.F_max = result.curve.back().top_force;
      s.phase = DieProgram::kUnload;
      if (prm.unload) {
        s.k = 0;  // unloading stiffness dF/dd (secant)
        s.F = s.F_max;
        s.d = -0.02 * x * current_height();  // first probe: small
        s.n_done = 0;
        s.last_d = 0;
        return;
      }
    }
    if (s.phase == DieProgram::kUnload) {
      write_output("unload");
      s.phase = DieProgram::kEject;
      if (prm.unload && prm.eject) {
        s.load.top_active = false;
        s.load.top = 0;
        s.load.bottom = 0;
        // the first opening (push) small, then x2 per increment up to `Eject increment` (below):
        // the first one releases the top punch as well and takes the radial springback's first
        // reverse yielding, where a full opening failed 6 times on a calibrated model with
        // reference = loading (an elastic predictor from the closed die)
        if (pushed_out) {
          s.load.die_edge_active = true;
          s.load.die_edge = prm.die_height * H0;
          s.dg = prm.push_increment * current_height() / 16;
        } else {
          s.dg = prm.eject_increment * R0 / 16;
        }
        s.last_d = 0;
        s.n = 0;
        return;
      }
    }
    s.phase = DieProgram::kDone;
  };
  // --- load: punch travel increments sized by the strain of the current height
  const bool by_pressure = prm.control == "pressure";
  const double target_travel = prm.target_displacement * H0;
  while (s.phase == DieProgram::kLoad) {
    const double h = current_height();
    // strain x on mid-height; s.resize: secant resizing of the last increment onto the target
    double d = x * s.factor * s.resize * h / (1 + 0.5 * x * s.factor * s.resize);
    if (!by_pressure) d = std::min(d, target_travel - (top_travel + bottom_travel));
    s.load.top = dbl ? d / 2 : d;
    s.load.bottom = dbl ? d / 2 : 0;
    AssemblyInfo info;
    int it = 0;
    const double scale = s.last_d != 0 ? d / s.last_d : 0;
    if (!do_increment(s.load, scale, info, it)) {
      s.factor *= 0.5;
      count_cut(s.cuts, "die load");
      continue;
    }
    const double P = info.top_force / area;
    // An increment shrunk to nothing that still lands above the target: the pressure jumps by
    // the geometry's lag (the forces of an increment are taken on its start's mesh, which the
    // last increment's wall penetration has moved since; 3e-5 relative on one cell of the
    // calibrated model at 2 GPa with the default Friction/Penalty 1e4; with 1e5 the same scene
    // lands within 1e-6 of the target), more than a tight Target tolerance. Accept it as landed.
    const bool landed_on_lag = s.resize < 1e-6;
    if (by_pressure && !landed_on_lag && P > prm.target_pressure * (1 + prm.target_tolerance)) {
      // overshoot: resize this increment by secant interpolation and redo it
      const double frac = (prm.target_pressure - s.p_prev) / (P - s.p_prev);
      s.resize *= std::clamp(frac, 0.05, 0.95);
      continue;
    }
    top_travel += s.load.top;
    bottom_travel += s.load.bottom;
    accept_increment();
    s.last_d = d;
    record("load", info, it);
    s.p_prev = P;
    s.cuts = 0;
    s.factor = std::min(1.0, s.factor * 2);
    bool done = false;
    if (by_pressure) {
      done = P >= prm.target_pressure * (1 - prm.target_tolerance) || landed_on_lag;
      if (!done && s.resize < 1.0) s.resize = std::min(1.0, s.resize * 2);
      // next increment would overshoot a lot: resize by a linear estimate
      if (!done && result.curve.size() >= 2) {
        const auto& a = result.curve[result.curve.size() - 2];
        const double slope = (P - a.punch_pressure) / std::max(1e-300, d);
        const double dnext = x * s.factor * h;
        if (slope > 0 && P + slope * dnext > prm.target_pressure * (1 + prm.target_tolerance))
          s.resize = std::clamp((prm.target_pressure - P) / (slope * dnext), 0.05, 1.0);
      }
    } else {
      done = top_travel + bottom_travel >= target_travel * (1 - 1e-12);
    }
    if (done) next_phase();
    increment_done();
  }
  // --- unload: punches retract until the top punch force vanishes
  while (s.phase == DieProgram::kUnload) {
    s.load.top = dbl ? s.d / 2 : s.d;
    s.load.bottom = dbl ? s.d / 2 : 0;
    AssemblyInfo info;
    int it = 0;
    if (!try_increment(s.d, "die unload", info, it)) continue;
    const double Fn = info.top_force;
    if (Fn < -prm.target_tolerance * s.F_max) {  // punch would pull: interpolate back
      const double frac = s.F / std::max(1e-300, s.F - Fn);
      s.d *= std::clamp(frac, 0.05, 0.95);
      continue;
    }
    top_travel += s.load.top;
    bottom_travel += s.load.bottom;
    accept_increment();
    s.last_d = s.d;
    s.k = (Fn - s.F) / s.d;
    s.F = Fn;
    ++s.n_done;
    record("unload", info, it);
    s.cuts = 0;
    if (s.F <= prm.target_tolerance * s.F_max) {
      next_phase();
    } else {
      const int left = std::max(1, prm.unload_increments - s.n_done);
      const double dF = s.F / left;
      s.d = s.k > 0 ? -dF / s.k : s.d;
      // and no longer than a loading increment's travel: the unloading yields in reverse and
      // softens, and its error is first order in the travel of an increment. With the force
      // steps alone the default scene's springback density was 1 % off the limit (calibrated
      // model, 5 unload increments: 0.6183 against 0.6122; docs/fem.md)
      const double longest = x * current_height();
      if (std::abs(s.d) > longest) s.d = std::copysign(longest, s.d);
    }
    increment_done();
  }
  // --- ejection by push-out: the top punch released, the bottom punch pushes the part up through
  // the closed die and over its rounded top edge until no point touches the wall
  while (s.phase == DieProgram::kEject && pushed_out) {
    if (s.n >= 2000) {  // tries, cut ones included
      next_phase();
      break;
    }
    ++s.n;
    s.load.bottom = s.dg;
    AssemblyInfo info;
    int it = 0;
    if (!try_increment(s.dg, "die ejection (push)", info, it)) continue;
    bottom_travel += s.load.bottom;
    accept_increment();
    s.last_d = s.dg;
    const IncrementRecord r = record("eject", info, it);
    s.cuts = 0;
    // Inside the die the part only slides (its stresses are those of the first pushes): the
    // travel doubles per easy increment, but lands the part's top on the edge; over the edge,
    // where each point springs back as it passes the lip, `Push increment` x the part's height.
    const double edge = s.load.die_edge, top_z = bottom_travel + r.height;
    const double near = prm.push_increment * r.height;
    const double grown = it <= prm.max_newton / 3 ? 2.0 * s.dg : s.dg;
    s.dg = std::min(grown, std::max(near, edge - top_z));
    if (bottom_travel >= edge && r.wall_force_r <= 1e-12 * std::max(1.0, s.F_max)) next_phase();
    increment_done();
  }
  // --- ejection by opening: top punch released, the die wall opens until the part is free
  while (s.phase == DieProgram::kEject) {
    if (s.n >= 2000) {  // tries, cut ones included
      next_phase();
      break;
    }
    ++s.n;
    const double opened = s.dg;
    s.load.wall_gap += opened;
    AssemblyInfo info;
    int it = 0;
    // the predictor extrapolates the last accepted opening, scaled to this one (a cut halves it)
    if (!try_increment(s.dg, "die ejection", info, it)) {
      s.load.wall_gap -= opened;
      continue;
    }
    accept_increment();
    s.last_d = s.dg;
    const IncrementRecord r = record("eject", info, it);
    s.cuts = 0;
    // grow back after a cut: without it one hard first opening left the rest of the ejection at
    // 1/64 of the opening (calibrated model with reference = loading: 334 increments instead of
    // 6; the single-action scene 13.9 s against 5.4 s). Only after an easy increment: where the part
    // comes free of the wall the Newton takes 12-20 iterations at any opening, and doubling after
    // each of those cut 9 times on the refinement-3 mesh instead of 3.
    if (it <= prm.max_newton / 3) s.dg = std::min(prm.eject_increment * R0, 2.0 * s.dg);
    if (r.wall_force_r <= 1e-12 * std::max(1.0, s.F_max)) next_phase();
    increment_done();
  }
  write_output("final");
}

// ---------------------------------------------------------------- isostatic pressing
// Loop state in `iso` (IsostaticProgram), as for the die.
template <int dim>
void PressSolver<dim>::run_isostatic() {
  IsostaticProgram& s = iso;
  const double target = prm.target_pressure;
  double last_wall = result.curve.empty() ? 0.0 : result.curve.back().wall_time;
  auto record = [&](const std::string& phase, const AssemblyInfo& info, int it) {
    ++step;
    IncrementRecord r = measure(phase, s.load.pressure, info, s.load, it, s.cuts);
    result.curve.push_back(r);
    result.total_newton_iterations += it;
    const double fraction = phase == "load" ? log_pressure_fraction(s.load.pressure, result.curve.front().applied_pressure, target)
                                            : 0.0;
    pcout << std::setw(4) << r.step << " " << std::setw(6) << phase << " p " << std::setprecision(5)
          << s.load.pressure << " rho " << r.mean_density << " [" << r.min_density << ", "
          << r.max_density << "] V/V0 " << r.volume / V0 << " it " << it
          << progress_tail(r.wall_time, last_wall, result.curve.front().wall_time, fraction)
          << std::endl;  // (flushed, as the die's)
    if (prm.vtu_every > 0 && step % prm.vtu_every == 0) write_output(phase);
    return r;
  };
  auto loaded = [&]() { return s.p_acc >= target * (1 - 1e-12); };
  auto unloaded = [&]() { return s.p_acc <= 1e-14 * s.p_max; };
  auto next_phase = [&]() {
    if (s.phase == IsostaticProgram::kLoad) {
      result.max_load_field = sample_field();
      write_output("load");
      s.phase = IsostaticProgram::kDone;
      if (prm.unload) {
        s.phase = IsostaticProgram::kUnload;
        s.p_max = s.p_acc;
        s.frac = 1.0 / prm.unload_increments;
        s.last_dp = 0;
        if (unloaded()) s.phase = IsostaticProgram::kDone;
      }
    } else {
      s.phase = IsostaticProgram::kDone;
    }
  };
  if (s.phase == IsostaticProgram::kLoad && loaded()) next_phase();  // a target of 0
  while (s.phase == IsostaticProgram::kLoad) {
    s.dp = std::min(s.dp, target - s.p_acc);
    s.load.pressure = s.p_acc + s.dp;
    AssemblyInfo info;
    int it = 0;
    if (!do_increment(s.load, s.last_dp != 0 ? s.dp / s.last_dp : 0, info, it)) {
      s.dp *= 0.5;
      count_cut(s.cuts, "isostatic load");
      continue;
    }
    // volumetric strain of the increment (trace of the strain increment, volume average)
    const double dev = std::abs(volumetric_increment());
    if (dev > 2 * prm.strain_increment) {  // far too large a step: redo it smaller
      s.dp *= std::max(0.05, prm.strain_increment / dev);
      continue;
    }
    accept_increment();
    s.p_acc = s.load.pressure;
    s.last_dp = s.dp;
    record("load", info, it);
    s.cuts = 0;
    // next pressure increment: volumetric strain increment ~ strain increment
    if (dev > 0) s.dp *= std::clamp(prm.strain_increment / dev, 0.5, 2.0);
    if (loaded()) next_phase();
    increment_done();
  }
  // The softened moduli are taken at the start of an increment (first order), and near p = 0 the
  // factor falls steeply (g0 + (1 - g0) s^m): increments over which it changes by more than the
  // tolerance are redone shorter, and the share grows back (x2 at most) where it changes little.
  // Measured (examples/isostatic_cylinder.prm, calibrated model, 4 unload increments): final
  // mean density 0.5554 without, against 0.5533 with 256 equal increments (docs/fem.md).
  const double nominal = 1.0 / prm.unload_increments, shortest = nominal / 64.0;
  while (s.phase == IsostaticProgram::kUnload) {
    const double dpu = std::min(s.p_acc, s.frac * s.p_max);
    s.load.pressure = s.p_acc - dpu;
    AssemblyInfo info;
    int it = 0;
    if (!do_increment(s.load, 0, info, it)) {
      s.frac *= 0.5;
      count_cut(s.cuts, "isostatic unload");
      continue;
    }
    if (prm.softening_tolerance > 0.0) {
      const double change = softening_change();
      if (change > prm.softening_tolerance && s.frac > shortest) {
        s.frac = std::max(shortest, s.frac * std::max(0.1, 0.9 * prm.softening_tolerance / change));
        continue;  // redone from the same start: nothing was accepted
      }
      s.frac = std::min(nominal, s.frac * (change > 0.0 ? std::clamp(0.9 * prm.softening_tolerance / change, 0.5, 2.0) : 2.0));
    }
    accept_increment();
    s.p_acc = s.load.pressure;
    record("unload", info, it);
    s.cuts = 0;
    if (unloaded()) next_phase();
    increment_done();
  }
  write_output("final");
}

// ---------------------------------------------------------------- homogeneous block
// Loop state in `homog` (HomogeneousProgram), as for the die.
template <int dim>
void PressSolver<dim>::run_homogeneous() {
  HomogeneousProgram& s = homog;
  const auto [kx, ky] = parse_process(prm.process);
  const double x = prm.strain_increment;
  Tensor<1, 3> e_load;
  e_load[0] = -kx * x;
  e_load[1] = -ky * x;
  e_load[2] = -x;
  if (axi && std::abs(kx - ky) > 1e-14)
    throw std::runtime_error("homogeneous axisymmetric scene: kx must equal ky");
  auto record = [&](const std::string& phase, const AssemblyInfo& info, int it) {
    ++step;
    IncrementRecord r = measure(phase, s.eps_cum[2], info, s.load, it, s.cuts);
    for (unsigned d = 0; d < 3; ++d) r.mean_eps[d] = s.eps_cum[d];
    result.curve.push_back(r);
    result.total_newton_iterations += it;
    if (prm.verbosity > 1)
      pcout << std::setw(4) << r.step << " " << phase << " eps_zz " << s.eps_cum[2] << " p_z "
            << r.mean_p_dir[2] << " rho " << r.mean_density << " it " << it << std::endl;
  };
  // like the point driver: load until p_z >= p_max, then the opposite increments until p_z <= 0,
  // the last step of each branch shortened to land just past its end (the point driver's
  // default, common/branch_landing.hpp), so that the two agree step for step to the end and
  // the unloaded state is not up to a step past p_z = 0 (it was: 0.089 GPa of tension on
  // "0;0.5" with a 0.005 step, an unloaded density 0.003 below the point driver's)
  const int n_phases = prm.unload ? 2 : 1;
  while (s.phase < n_phases) {
    const char* phase_name = s.phase == 0 ? "load" : "unload";
    // (the slope from the last two records, the stress-free start counting as the first, where
    // the last record is of this branch: the rule of run_point)
    double land = 1.0;
    const std::size_t n_rec = result.curve.size();
    if (n_rec >= 1 && result.curve.back().phase == phase_name) {
      const IncrementRecord& b = result.curve.back();
      const double eps_a = n_rec >= 2 ? result.curve[n_rec - 2].mean_eps[2] : 0.0;
      const double pz_a = n_rec >= 2 ? result.curve[n_rec - 2].mean_p_dir[2] : 0.0;
      land = common::landing_step(x, std::abs(b.mean_eps[2] - eps_a), b.mean_p_dir[2] - pz_a,
                                  (s.phase == 0 ? prm.target_pressure : 0.0) - b.mean_p_dir[2], 1e-3) /
             x;
    }
    const Tensor<1, 3> step_strain = (s.phase == 0 ? s.f * land : -s.f * land) * e_load;
    AssemblyInfo info;
    int it = 0;
    if (prm.softening_substeps > 1 && any_point_softened()) {
      // The law takes its softening factor at the start of an increment: a step that starts
      // softened is solved in equal parts, as the point driver integrates it (one record per
      // step; a part that fails is halved, the step's strain is consumed in full).
      double done = 0.0, part = 1.0 / prm.softening_substeps;
      while (done < 1.0 - 1e-12) {
        const double take = std::min(part, 1.0 - done);
        s.load.strain = take * step_strain;
        int it_part = 0;
        if (!do_increment(s.load, 0, info, it_part)) {
          part *= 0.5;
          count_cut(s.cuts, "homogeneous (softened part)");
          continue;
        }
        accept_increment();
        s.eps_cum += s.load.strain;
        done += take;
        it += it_part;
      }
    } else {
      s.load.strain = step_strain;
      if (!do_increment(s.load, 0, info, it)) {
        s.f *= 0.5;
        count_cut(s.cuts, "homogeneous");
        continue;
      }
      accept_increment();
      s.eps_cum += s.load.strain;
    }
    record(s.phase == 0 ? "load" : "unload", info, it);
    s.cuts = 0;
    s.f = 1.0;
    const double pz = result.curve.back().mean_p_dir[2];
    const bool phase_done = (s.phase == 0 && pz >= prm.target_pressure) || (s.phase == 1 && pz <= 0);
    if (!phase_done && std::abs(s.eps_cum[2]) > 5)
      throw std::runtime_error("homogeneous: no p_max before eps_zz = -5");
    if (phase_done) {
      if (s.phase == 0) result.max_load_field = sample_field();
      ++s.phase;
    }
    increment_done();
  }
  write_output("final");
}

// ---------------------------------------------------------------- checkpoints
// Everything a run needs to continue bit for bit, of this rank: the scene state between
// increments, the load program's loop state, the displacements, every quadrature point's state,
// the result so far and the list of field files. Saving and loading use this one function.
// Not saved: what setup_system() rebuilds identically from the scene (mesh, dofs, sparsity,
// initial volume and mass), and what every increment recomputes before use (constraints, the
// matrix, du, the trial states `new_state` and `last` of the quadrature points).
template <int dim>
void PressSolver<dim>::io_state(Archive& a) {
  a & step & top_travel & bottom_travel & have_prev & max_force_level & stiffness_scale;
  // wall time so far: a resumed run's wall_time column goes on from it (the time it was down
  // is not counted)
  const auto now = std::chrono::steady_clock::now();
  double elapsed = std::chrono::duration<double>(now - t_start).count();
  a & elapsed;
  if (a.loading())
    t_start = now - std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                        std::chrono::duration<double>(elapsed));
  a & die & iso & homog;
  // the displacements: this rank's owned entries
  for (Vec* v : {&u_total, &du_prev}) {
    std::uint64_t n = v->locally_owned_size();
    a & n;
    if (a.loading() && n != v->locally_owned_size())
      throw std::runtime_error("the checkpoint does not fit this mesh (" + std::to_string(n) +
                               " owned dofs, this run has " + std::to_string(v->locally_owned_size()) + ")");
    for (auto& value : *v) a & value;
  }
  // quadrature-point history, in the order of this rank's owned cells
  std::uint64_t n_points = 0;
  for (const auto& cell : tria.active_cell_iterators())
    if (cell->is_locally_owned()) n_points += history.get_data(cell).size();
  std::uint64_t stored = n_points;
  a & stored;
  if (a.loading() && stored != n_points)
    throw std::runtime_error("the checkpoint does not fit this mesh (" + std::to_string(stored) +
                             " quadrature points, this run has " + std::to_string(n_points) + ")");
  for (const auto& cell : tria.active_cell_iterators())
    if (cell->is_locally_owned())
      for (auto& d : history.get_data(cell)) a & d->old_state;
  // the result so far (rank 0 holds the gathered fields and wall profile, every rank the curve)
  a & result.curve & result.wall_profile & result.max_load_field & result.total_newton_iterations &
      result.total_cuts;
  a & pvd;
  if (a.loading()) {
    u_total_ghost = u_total;
    du = du_prev;
    for (const auto& cell : tria.active_cell_iterators())
      if (cell->is_locally_owned())
        for (auto& d : history.get_data(cell)) d->new_state = d->old_state;
  }
}

template <int dim>
void PressSolver<dim>::write_checkpoint() {
  TimerOutput::Scope scope(timer, "checkpoint");
  const auto t0 = std::chrono::steady_clock::now();
  Archive a;
  io_state(a);
  checkpoints.write(step, a.data());
  last_checkpoint = std::chrono::steady_clock::now();
  const double seconds = std::chrono::duration<double>(last_checkpoint - t0).count();
  const double bytes = Utilities::MPI::sum(double(a.data().size()), comm);
  std::ostringstream line;
  line << "checkpoint of step " << step << " written in " << std::setprecision(3) << seconds
       << " s (" << bytes / 1024 << " KiB, " << Utilities::MPI::n_mpi_processes(comm)
       << " file(s)) to " << checkpoints.folder();
  newton_log << "# " << line.str() << '\n';
  pcout << "  " << line.str() << '\n';
}

// The end of an accepted increment, with the loop state already set for the next one.
template <int dim>
void PressSolver<dim>::increment_done() {
  if (!prm.checkpoints_on()) return;
  const double since =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - last_checkpoint).count();
  const bool due = (prm.checkpoint_every > 0 && step % prm.checkpoint_every == 0) ||
                   (prm.checkpoint_interval > 0 && since >= prm.checkpoint_interval);
  // the ranks' clocks differ: one rank's "due" is everyone's
  if (Utilities::MPI::max(due ? 1 : 0, comm) == 1) write_checkpoint();
}

template <int dim>
int PressSolver<dim>::restore_checkpoint() {
  int saved_step = -1;
  Archive a(checkpoints.read(saved_step));
  bool ok = true;
  std::string message;
  try {
    io_state(a);
    if (a.remaining() != 0 || step != saved_step)
      throw std::runtime_error("its content does not match this version of the solver");
  } catch (const std::exception& e) {
    ok = false;
    message = "checkpoint '" + checkpoints.folder() + "' cannot be used: " + e.what();
  }
  throw_if_any_failed(ok, message, comm);
  return saved_step;
}

template <int dim>
void PressSolver<dim>::accept_local_roots() {
  for (const auto& cell : tria.active_cell_iterators())
    if (cell->is_locally_owned())
      for (auto& d : history.get_data(cell)) {
        d->start = d->last.ok ? d->last.root : LocalRoot{};
        d->start_attempt = attempt;
      }
}

template <int dim>
void PressSolver<dim>::report_timing() {
  if (prm.verbosity > 0) timer.print_summary();
  // this process's time (t_start is moved back by a resumed run's earlier time)
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - timer_start).count();
  for (const auto& [section, seconds] : timer.get_summary_data(TimerOutput::total_wall_time))
    newton_log << "# time: " << section << " " << std::setprecision(4) << seconds << " s ("
               << std::setprecision(3) << 100.0 * seconds / std::max(total, 1e-300) << " %)\n";
  newton_log << "# time: total " << std::setprecision(4) << total << " s (this process" << (prm.resume ? ", resumed" : "")
             << ")\n";
}

template <int dim>
SceneResult PressSolver<dim>::run() {
  t_start = std::chrono::steady_clock::now();
  const bool root = Utilities::MPI::this_mpi_process(comm) == 0;
  const int existing = checkpoints.latest_step();
  if (prm.resume && existing < 0)
    throw std::runtime_error("--resume: there is no checkpoint to resume in '" + checkpoints.folder() +
                             "' (run without --resume to start from the beginning)");
  if (!prm.resume && existing >= 0 && root)
    std::cerr << "nanopress press: note: '" << checkpoints.folder() << "' holds a checkpoint of step "
              << existing << " of this output; to continue it, run the same command with --resume. "
              << "Starting from the beginning.\n";
  if (root && (prm.write_vtu || prm.log || prm.write_csv || prm.checkpoints_on()))
    std::filesystem::create_directories(prm.output_directory);
  MPI_Barrier(comm);
  if (prm.log && root)
    newton_log.open(prm.output_directory + "/" + prm.output_name + "_newton.log",
                    prm.resume ? std::ios::app : std::ios::trunc);
  if (!newton_log.is_open()) newton_log.setstate(std::ios::badbit);  // other ranks: discard
  make_grid();
  setup_system();
  pcout << "nanopress press: " << prm.type << " (" << prm.geometry << "), material " << material.name()
        << ", " << result.n_cells << " cells, Q" << prm.degree << ", " << result.n_dofs << " dofs, "
        << Utilities::MPI::n_mpi_processes(comm) << " rank(s)\n";
  newton_log << "# nanopress press: " << prm.type << ", " << result.n_dofs << " dofs\n";
  if (prm.resume) {
    const int from = restore_checkpoint();
    if (root)
      std::cout << "nanopress press: resuming from step " << from << " (checkpoint '"
                << checkpoints.folder() << "')" << std::endl;  // seen even if killed
    newton_log << "# resumed from step " << from << " (checkpoint " << checkpoints.folder() << ")\n";
  }
  last_checkpoint = std::chrono::steady_clock::now();
  try {
    if (prm.type == "die") run_die();
    else if (prm.type == "isostatic") run_isostatic();
    else run_homogeneous();
  } catch (const TooManyCuts& e) {
    // the numerical guard: stop cleanly with the last converged state. Nothing of a failed
    // increment is in the saved state (u_total, the old states); the loop state is saved as it
    // stands, cuts included, so that a resume with a larger `Max cuts` goes on exactly as a run
    // with that setting from the start would have.
    result.message = e.what();
    newton_log << "# stopped: " << e.what() << '\n';
    if (prm.checkpoints_on()) {
      write_checkpoint();
      result.checkpoint = checkpoints.folder();
    }
    result.final_field = sample_field();
    result.run_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    result.success = false;
    report_timing();
    return result;
  }
  result.final_field = sample_field();
  result.run_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  result.success = true;
  report_timing();
  return result;
}

}  // namespace

std::unique_ptr<Material> make_material(const SceneParameters& p) {
  if (p.model == "elastic") return std::make_unique<LinearElastic>(p.bulk_modulus, p.shear_modulus);
  if (p.model == "cap")
    return std::make_unique<VolumetricCap>(p.bulk_modulus, p.shear_modulus, p.cap_p0, p.cap_lambda,
                                           p.cap_max_increment);
  return make_nanopowder_material(p.model_file, p.flow_direction, p.local_tolerance);
}

SceneResult run_scene(const SceneParameters& p, MPI_Comm comm) {
  std::unique_ptr<Material> m = make_material(p);
  if (const std::string w = m->fill_warning(p.initial_density); !w.empty() && Utilities::MPI::this_mpi_process(comm) == 0)
    std::cerr << w << '\n';
  if (p.geometry == "axisymmetric") {
    PressSolver<2> s(p, *m, comm);
    return s.run();
  }
  PressSolver<3> s(p, *m, comm);
  return s.run();
}

}  // namespace nanopress::fem
