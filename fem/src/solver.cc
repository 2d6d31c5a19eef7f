// The pressing solver: quasi-static updated Lagrangian, axisymmetric (dim = 2, r-z) or 3D,
// Newton with the consistent tangent, line search, increment cutting, die wall contact with
// regularised Coulomb friction, follower pressure, parallel (p4est + Trilinos).
#include <deal.II/base/conditional_ostream.h>
#include <deal.II/base/function.h>
#include <deal.II/base/mpi.h>
#include <deal.II/base/quadrature_lib.h>
#include <deal.II/base/quadrature_point_data.h>
#include <deal.II/base/tensor.h>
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

#include "nanopress/fem/material.hpp"
#include "solver.hpp"

namespace nanopress::fem {

using namespace dealii;
using Vec = TrilinosWrappers::MPI::Vector;

namespace {

constexpr double kPi = 3.14159265358979323846;

// Boundary ids. Die (axisymmetric): 0 axis, 1 die wall, 2 bottom punch, 3 top punch.
// Parts: 10/11/12 symmetry planes x = 0 (axis r = 0), y = 0 (z = 0 in r-z), z = 0 (3D); 1 loaded.
constexpr types::boundary_id kAxis = 0, kWall = 1, kBottom = 2, kTop = 3;
constexpr types::boundary_id kSymX = 10, kSymY = 11, kSymZ = 12, kLoaded = 1, kTopPlane = 13;

struct QPData {
  MaterialState old_state, new_state;
  LocalResult last;
};

/// What the boundary does during one increment.
struct IncrementLoad {
  double top = 0, bottom = 0;      // die: punch displacement increments (positive = into powder)
  bool top_active = true;          // die: top punch in contact (u_z prescribed)
  double wall_gap = 0;             // die: wall opening (total, absolute)
  double pressure = 0;             // isostatic: total applied pressure at the end of the increment
  Tensor<1, 3> strain;             // homogeneous: diagonal strain increment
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
  void solve_linear(Vec& x, const Vec& b);
  void accept_increment();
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
  // kinematics: the 3D displacement gradient (with the hoop term in r-z)
  Tensor<2, 3> shape_grad3(const FEValues<dim>& fv, unsigned i, unsigned q, double r) const;
  Tensor<2, 3> grad3(const Tensor<1, dim>& v, const Tensor<2, dim>& g, double r) const;
  double radius_weight(const Point<dim>& x) const { return axi ? 2 * kPi * x[0] : 1.0; }
  double current_height() const;
  double volumetric_increment();

  const SceneParameters& prm;
  const Material& material;
  MPI_Comm comm;
  ConditionalOStream pcout;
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
  SceneResult result;
  std::vector<std::pair<double, std::string>> pvd;
  std::ofstream newton_log;
  std::chrono::steady_clock::time_point t_start;
};

template <int dim>
PressSolver<dim>::PressSolver(const SceneParameters& p, const Material& m, MPI_Comm c)
    : prm(p),
      material(m),
      comm(c),
      pcout(std::cout, Utilities::MPI::this_mpi_process(c) == 0 && p.verbosity > 0),
      tria(c),
      fe(FE_Q<dim>(p.degree), dim),
      dof_handler(tria),
      quadrature(p.degree + 1),
      face_quadrature(p.degree + 1) {}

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
  std::vector<Tensor<1, dim>> vals(nq), fvals(nfq), ftot(nfq);
  std::vector<Tensor<2, dim>> grads(nq);
  std::vector<SymmetricTensor<2, 3>> eps(n), Ceps(n);
  SymmetricTensor<4, 3> C;
  double force2 = 0, top = 0, bottom = 0, wall_r = 0, wall_z = 0, stiff = 0;
  bool ok = true;
  std::string msg;
  const double kappa = prm.penalty * stiffness_scale / cell_size;
  const double slip_d = prm.slip_regularisation * prm.diameter;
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
      d.last = material.update(d.old_state, deps, d.new_state, matrix ? &C : nullptr);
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
          // sit at r = R0 in the reference mesh): no round-off of the positions in the penalty
          const double pen = ftot[q][0] + fvals[q][0] - load.wall_gap;
          if (pen >= 0) {  // in contact (pen = 0: touching, active for the tangent)
            const double tn = kappa * pen;
            const double v = fvals[q][dim - 1];
            const double root = std::sqrt(v * v + slip_d * slip_d);
            const double s = slip_d > 0 ? v / root : (v > 0 ? 1.0 : (v < 0 ? -1.0 : 0.0));
            const double ds = slip_d > 0 ? slip_d * slip_d / (root * root * root) : 0.0;
            t[0] = -tn;
            t[dim - 1] = -prm.friction * tn * s;
            dt[0][0] = -kappa;
            dt[dim - 1][0] = -prm.friction * kappa * s;
            dt[dim - 1][dim - 1] = -prm.friction * tn * ds;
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
    if (!started) log << "  predictor refused by the material: " << info.message << '\n';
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
void PressSolver<dim>::accept_increment() {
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
      f.x = {v[k], v[k + 1], v[k + 2]};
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
    const double slip_d = prm.slip_regularisation * prm.diameter;
    const FEValuesExtractors::Vector disp(0);
    std::vector<Tensor<1, dim>> dv(face_quadrature.size()), ut(face_quadrature.size());
    du_ghost = du;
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
            const double pen = ut[q][0] - load.wall_gap;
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
    for (const auto& d : qpd) {
      rho[k] += float(d->old_state.density / qpd.size());
      rhop[k] += float(d->old_state.density_plast / qpd.size());
      p[k] += float(-trace(d->old_state.stress) / 3 / qpd.size());
      tau[k] += float(deviator(d->old_state.stress).norm() / qpd.size());
      plastic[k] += float((d->old_state.plastic ? 1.0 : 0.0) / qpd.size());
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

// ---------------------------------------------------------------- die pressing
template <int dim>
void PressSolver<dim>::run_die() {
  const double area = kPi * R0 * R0;
  const bool dbl = prm.action == "double";
  IncrementLoad load;
  double factor = 1.0, last_d = 0;
  int cuts = 0;
  double p_prev = 0;
  auto log_inc = [&](const IncrementRecord& r) {
    pcout << std::setw(4) << r.step << " " << std::setw(6) << r.phase << " travel "
          << std::setprecision(5) << (r.top_displacement + r.bottom_displacement) / H0
          << " P_top " << r.punch_pressure << " P_bot " << r.bottom_force / area << " rho "
          << r.mean_density << " [" << r.min_density << ", " << r.max_density << "] it "
          << r.newton_iterations << (r.cuts ? " cuts " + std::to_string(r.cuts) : std::string())
          << '\n';
  };
  auto record = [&](const std::string& phase, const AssemblyInfo& info, int it) {
    ++step;
    IncrementRecord r = measure(phase, top_travel + bottom_travel, info, load, it, cuts);
    result.curve.push_back(r);
    result.total_newton_iterations += it;
    log_inc(r);
    if (prm.vtu_every > 0 && step % prm.vtu_every == 0) write_output(phase);
    return r;
  };
  auto fail = [&](const std::string& what) {
    result.success = false;
    result.message = what;
    throw std::runtime_error(what);
  };
  // --- load: punch travel increments sized by the strain of the current height
  const double x = prm.strain_increment;
  const bool by_pressure = prm.control == "pressure";
  const double target_travel = prm.target_displacement * H0;
  bool done = false;
  double resize = 1.0;  // secant resizing of the last increment onto the target
  while (!done) {
    const double h = current_height();
    double d = x * factor * resize * h / (1 + 0.5 * x * factor * resize);  // strain x on mid-height
    if (!by_pressure) d = std::min(d, target_travel - (top_travel + bottom_travel));
    load.top = dbl ? d / 2 : d;
    load.bottom = dbl ? d / 2 : 0;
    AssemblyInfo info;
    int it = 0;
    const double scale = last_d != 0 ? d / last_d : 0;
    if (!do_increment(load, scale, info, it)) {
      factor *= 0.5;
      ++cuts;
      ++result.total_cuts;
      if (cuts > prm.max_cuts) fail("die load: too many cuts at step " + std::to_string(step + 1));
      continue;
    }
    const double P = info.top_force / area;
    if (by_pressure && P > prm.target_pressure * (1 + prm.target_tolerance)) {
      // overshoot: resize this increment by secant interpolation and redo it
      const double frac = (prm.target_pressure - p_prev) / (P - p_prev);
      resize *= std::clamp(frac, 0.05, 0.95);
      continue;
    }
    top_travel += load.top;
    bottom_travel += load.bottom;
    accept_increment();
    last_d = d;
    record("load", info, it);
    p_prev = P;
    cuts = 0;
    factor = std::min(1.0, factor * 2);
    if (by_pressure) {
      done = P >= prm.target_pressure * (1 - prm.target_tolerance);
      if (!done && resize < 1.0) resize = std::min(1.0, resize * 2);
      // next increment would overshoot a lot: resize by a linear estimate
      if (!done && result.curve.size() >= 2) {
        const auto& a = result.curve[result.curve.size() - 2];
        const double slope = (P - a.punch_pressure) / std::max(1e-300, d);
        const double dnext = x * factor * h;
        if (slope > 0 && P + slope * dnext > prm.target_pressure * (1 + prm.target_tolerance))
          resize = std::clamp((prm.target_pressure - P) / (slope * dnext), 0.05, 1.0);
      }
    } else {
      done = top_travel + bottom_travel >= target_travel * (1 - 1e-12);
    }
  }
  result.max_load_field = sample_field();
  write_output("load");
  const double F_max = result.curve.back().top_force;
  // --- unload: punches retract until the top punch force vanishes
  if (prm.unload) {
    double k = 0;  // unloading stiffness dF/dd (secant)
    double F = F_max;
    double d = -0.02 * x * current_height();  // first probe: small
    int n_done = 0;
    last_d = 0;
    while (true) {
      load.top = dbl ? d / 2 : d;
      load.bottom = dbl ? d / 2 : 0;
      AssemblyInfo info;
      int it = 0;
      const double scale = last_d != 0 ? d / last_d : 0;
      if (!do_increment(load, scale, info, it)) {
        d *= 0.5;
        ++cuts;
        ++result.total_cuts;
        if (cuts > prm.max_cuts) fail("die unload: too many cuts");
        continue;
      }
      const double Fn = info.top_force;
      if (Fn < -prm.target_tolerance * F_max) {  // punch would pull: interpolate back
        const double frac = F / std::max(1e-300, F - Fn);
        d *= std::clamp(frac, 0.05, 0.95);
        continue;
      }
      top_travel += load.top;
      bottom_travel += load.bottom;
      accept_increment();
      last_d = d;
      k = (Fn - F) / d;
      F = Fn;
      ++n_done;
      record("unload", info, it);
      cuts = 0;
      if (F <= prm.target_tolerance * F_max) break;
      const int left = std::max(1, prm.unload_increments - n_done);
      const double dF = F / left;
      d = k > 0 ? -dF / k : d;
    }
  }
  write_output("unload");
  // --- ejection: release the top punch, open the die wall until the part is free
  if (prm.unload && prm.eject) {
    load.top_active = false;
    load.top = 0;
    load.bottom = 0;
    double dg = prm.eject_increment * R0;
    last_d = 0;
    for (int n = 0; n < 2000; ++n) {
      load.wall_gap += dg;
      AssemblyInfo info;
      int it = 0;
      const double scale = last_d != 0 ? 1.0 : 0;
      if (!do_increment(load, scale, info, it)) {
        load.wall_gap -= dg;
        dg *= 0.5;
        ++cuts;
        ++result.total_cuts;
        if (cuts > prm.max_cuts) fail("die ejection: too many cuts");
        continue;
      }
      accept_increment();
      last_d = dg;
      IncrementRecord r = record("eject", info, it);
      cuts = 0;
      if (r.wall_force_r <= 1e-12 * std::max(1.0, F_max)) break;
    }
  }
  write_output("final");
}

// ---------------------------------------------------------------- isostatic pressing
template <int dim>
void PressSolver<dim>::run_isostatic() {
  IncrementLoad load;
  int cuts = 0;
  const double target = prm.target_pressure;
  // first guess: a small fraction of the target; then sized by the volumetric strain
  double dp = std::min(target, 1e-3 * target);
  double last_dp = 0;
  auto record = [&](const std::string& phase, const AssemblyInfo& info, int it) {
    ++step;
    IncrementRecord r = measure(phase, load.pressure, info, load, it, cuts);
    result.curve.push_back(r);
    result.total_newton_iterations += it;
    pcout << std::setw(4) << r.step << " " << std::setw(6) << phase << " p " << std::setprecision(5)
          << load.pressure << " rho " << r.mean_density << " [" << r.min_density << ", "
          << r.max_density << "] V/V0 " << r.volume / V0 << " it " << it << '\n';
    if (prm.vtu_every > 0 && step % prm.vtu_every == 0) write_output(phase);
    return r;
  };
  double p_acc = 0;
  while (p_acc < target * (1 - 1e-12)) {
    dp = std::min(dp, target - p_acc);
    load.pressure = p_acc + dp;
    AssemblyInfo info;
    int it = 0;
    if (!do_increment(load, last_dp != 0 ? dp / last_dp : 0, info, it)) {
      dp *= 0.5;
      ++cuts;
      ++result.total_cuts;
      if (cuts > prm.max_cuts) throw std::runtime_error("isostatic load: too many cuts");
      continue;
    }
    // volumetric strain of the increment (trace of the strain increment, volume average)
    const double dev = std::abs(volumetric_increment());
    if (dev > 2 * prm.strain_increment) {  // far too large a step: redo it smaller
      dp *= std::max(0.05, prm.strain_increment / dev);
      continue;
    }
    accept_increment();
    p_acc = load.pressure;
    last_dp = dp;
    record("load", info, it);
    cuts = 0;
    // next pressure increment: volumetric strain increment ~ strain increment
    if (dev > 0) dp *= std::clamp(prm.strain_increment / dev, 0.5, 2.0);
  }
  result.max_load_field = sample_field();
  write_output("load");
  if (prm.unload) {
    const double pmax = p_acc;
    int n = 0;
    double frac = 1.0 / prm.unload_increments;
    last_dp = 0;
    while (p_acc > 1e-14 * pmax) {
      const double dpu = std::min(p_acc, frac * pmax);
      load.pressure = p_acc - dpu;
      AssemblyInfo info;
      int it = 0;
      if (!do_increment(load, 0, info, it)) {
        frac *= 0.5;
        ++cuts;
        ++result.total_cuts;
        if (cuts > prm.max_cuts) throw std::runtime_error("isostatic unload: too many cuts");
        continue;
      }
      accept_increment();
      p_acc = load.pressure;
      record("unload", info, it);
      cuts = 0;
      ++n;
    }
  }
  write_output("final");
}

// ---------------------------------------------------------------- homogeneous block
template <int dim>
void PressSolver<dim>::run_homogeneous() {
  const auto [kx, ky] = parse_process(prm.process);
  IncrementLoad load;
  const double x = prm.strain_increment;
  Tensor<1, 3> e_load;
  e_load[0] = -kx * x;
  e_load[1] = -ky * x;
  e_load[2] = -x;
  if (axi && std::abs(kx - ky) > 1e-14)
    throw std::runtime_error("homogeneous axisymmetric scene: kx must equal ky");
  Tensor<1, 3> eps_cum;
  int cuts = 0;
  auto record = [&](const std::string& phase, const AssemblyInfo& info, int it) {
    ++step;
    IncrementRecord r = measure(phase, eps_cum[2], info, load, it, cuts);
    for (unsigned d = 0; d < 3; ++d) r.mean_eps[d] = eps_cum[d];
    result.curve.push_back(r);
    result.total_newton_iterations += it;
    if (prm.verbosity > 1)
      pcout << std::setw(4) << r.step << " " << phase << " eps_zz " << eps_cum[2] << " p_z "
            << r.mean_p_dir[2] << " rho " << r.mean_density << " it " << it << '\n';
  };
  // like the point driver: load until p_z >= p_max, then the opposite increments until p_z <= 0
  for (int phase = 0; phase < (prm.unload ? 2 : 1); ++phase) {
    double f = 1.0;
    while (true) {
      load.strain = (phase == 0 ? f : -f) * e_load;
      AssemblyInfo info;
      int it = 0;
      if (!do_increment(load, 0, info, it)) {
        f *= 0.5;
        ++cuts;
        ++result.total_cuts;
        if (cuts > prm.max_cuts) throw std::runtime_error("homogeneous: too many cuts");
        continue;
      }
      accept_increment();
      eps_cum += load.strain;
      record(phase == 0 ? "load" : "unload", info, it);
      cuts = 0;
      f = 1.0;
      const double pz = result.curve.back().mean_p_dir[2];
      if (phase == 0 && pz >= prm.target_pressure) break;
      if (phase == 1 && pz <= 0) break;
      if (std::abs(eps_cum[2]) > 5) throw std::runtime_error("homogeneous: no p_max before eps_zz = -5");
    }
    if (phase == 0) result.max_load_field = sample_field();
  }
  write_output("final");
}

template <int dim>
SceneResult PressSolver<dim>::run() {
  t_start = std::chrono::steady_clock::now();
  if (Utilities::MPI::this_mpi_process(comm) == 0 && (prm.write_vtu || prm.log || prm.write_csv))
    std::filesystem::create_directories(prm.output_directory);
  MPI_Barrier(comm);
  if (prm.log && Utilities::MPI::this_mpi_process(comm) == 0)
    newton_log.open(prm.output_directory + "/" + prm.output_name + "_newton.log");
  if (!newton_log.is_open()) newton_log.setstate(std::ios::badbit);  // other ranks: discard
  make_grid();
  setup_system();
  pcout << "nanopress press: " << prm.type << " (" << prm.geometry << "), material " << material.name()
        << ", " << result.n_cells << " cells, Q" << prm.degree << ", " << result.n_dofs << " dofs, "
        << Utilities::MPI::n_mpi_processes(comm) << " rank(s)\n";
  newton_log << "# nanopress press: " << prm.type << ", " << result.n_dofs << " dofs\n";
  if (prm.type == "die") run_die();
  else if (prm.type == "isostatic") run_isostatic();
  else run_homogeneous();
  result.final_field = sample_field();
  result.run_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  result.success = true;
  return result;
}

}  // namespace

std::unique_ptr<Material> make_material(const SceneParameters& p) {
  if (p.model == "elastic") return std::make_unique<LinearElastic>(p.bulk_modulus, p.shear_modulus);
  if (p.model == "cap")
    return std::make_unique<VolumetricCap>(p.bulk_modulus, p.shear_modulus, p.cap_p0, p.cap_lambda,
                                           p.cap_max_increment);
  return make_nanopowder_material(p.model_file, p.flow_direction);
}

SceneResult run_scene(const SceneParameters& p, MPI_Comm comm) {
  std::unique_ptr<Material> m = make_material(p);
  if (p.geometry == "axisymmetric") {
    PressSolver<2> s(p, *m, comm);
    return s.run();
  }
  PressSolver<3> s(p, *m, comm);
  return s.run();
}

}  // namespace nanopress::fem
