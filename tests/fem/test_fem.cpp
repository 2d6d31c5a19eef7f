// Tests of the pressing solver (fem/): analytic elasticity, homogeneous paths against a direct
// integration of the same material, mass and force balance, friction patterns, convergence,
// increment cutting.
#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <map>
#include <string>
#include <vector>

#include "nanopress/common/branch_landing.hpp"
#include "nanopress/constitutive/point_driver.hpp"
#include "nanopress/fem/material.hpp"
#include "nanopress/fem/press.hpp"

using namespace nanopress::fem;
using Catch::Matchers::WithinRel;

namespace {

/// PRM text from "Section/Entry" -> value pairs (later pairs override earlier ones).
std::string prm(const std::vector<std::pair<std::string, std::string>>& kv) {
  std::string t;
  for (const auto& [k, v] : kv) {
    const auto slash = k.find('/');
    t += "subsection " + k.substr(0, slash) + "\n  set " + k.substr(slash + 1) + " = " + v + "\nend\n";
  }
  return t;
}

using KV = std::vector<std::pair<std::string, std::string>>;

KV quiet() {
  // no checkpoints: the test cases share this output folder and run side by side under ctest -j
  return {{"Scene/Write vtu", "false"}, {"Scene/Write csv", "false"}, {"Solver/Log", "false"},
          {"Solver/Verbosity", "0"}, {"Scene/Output directory", "fem_test_output"},
          {"Checkpoint/Interval", "0"}};
}

KV operator+(KV a, const KV& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

KV elastic(double K = 3, double G = 2) {
  return {{"Material/Model", "elastic"}, {"Material/Bulk modulus", std::to_string(K)},
          {"Material/Shear modulus", std::to_string(G)}};
}

KV cap(double max_inc = 0.2) {
  return {{"Material/Model", "cap"}, {"Material/Bulk modulus", "3"}, {"Material/Shear modulus", "2"},
          {"Material/Cap p0", "0.02"}, {"Material/Cap lambda", "0.2"},
          {"Material/Cap max increment", std::to_string(max_inc)}};
}

/// A material's stresses and density along a diagonal strain path (point_path below).
struct PointCurve {
  std::vector<double> p_x, p_y, p_z, density;
};

}  // namespace

TEST_CASE("elastic uniaxial-strain die compression matches the analytic stresses", "[fem][die]") {
  const double K = 3, G = 2, x = 0.01;
  const SceneResult r = run_scene_text(prm(quiet() + elastic(K, G) + KV{
      {"Scene/Type", "die"}, {"Loading/Control", "displacement"}, {"Loading/Target displacement", "0.0099"},
      {"Loading/Strain increment", std::to_string(x)}, {"Loading/Unload", "true"}, {"Loading/Eject", "true"},
      {"Mesh/Refinement", "0"}, {"Mesh/Cells radial", "2"}, {"Mesh/Cells axial", "2"},
      {"Friction/Penalty", "1e6"}}));
  REQUIRE(r.success);
  const IncrementRecord& a = r.curve.front();
  REQUIRE(a.phase == "load");
  // one increment, integrated on the mid configuration: eps_zz = -d / (H - d/2)
  const double eps = a.top_displacement / (1.0 - 0.5 * a.top_displacement);
  const double M = K + 4.0 / 3.0 * G, lambda = K - 2.0 / 3.0 * G;
  CHECK_THAT(a.punch_pressure, WithinRel(M * eps, 2e-5));
  CHECK_THAT(a.bottom_force, WithinRel(a.top_force, 1e-9));  // frictionless: no wall shear
  const double wall_pressure = a.wall_force_r / (2 * M_PI * 0.5 * (1.0 - 0.5 * a.top_displacement));
  CHECK_THAT(wall_pressure, WithinRel(lambda * eps, 2e-4));
  CHECK_THAT(a.max_density, WithinRel(a.min_density, 1e-9));   // homogeneous
  CHECK_THAT(a.mean_density, WithinRel(0.24 * std::exp(eps), 1e-8));
  // unloaded and ejected elastic part: back to the initial state
  const IncrementRecord& z = r.curve.back();
  CHECK(z.phase == "eject");
  CHECK(std::abs(z.top_force) < 1e-6);
  CHECK_THAT(z.mean_density, WithinRel(0.24, 1e-5));
  CHECK_THAT(z.height, WithinRel(1.0, 1e-5));
}

namespace {

// A frozen copy of the paper's model (its p_a table from a session-1 DEM run): the shipped
// data/models/paper.json is regenerated from data/dem, and the numbers tested here must not move with it.
const std::string kModel = std::string(NANOPRESS_SOURCE_DIR) + "/tests/data/paper_model_fixture.json";

KV nanopowder() {
  if (nanopowder_material_available()) return {{"Material/Model", "nanopowder"}, {"Material/Model file", kModel}};
  return cap();
}

std::unique_ptr<Material> direct_material() {
  if (nanopowder_material_available()) return make_nanopowder_material(kModel);
  return std::make_unique<VolumetricCap>(3, 2, 0.02, 0.2, 0.2);
}

/// The point-driver protocol on a material: increments e (load) until p_z >= pmax, then -e
/// until p_z <= 0.
// The point driver's path (nanopress point): full steps, the last of each branch shortened to
// land just past p_max and 0 (common/branch_landing.hpp) from the slope of the last two rows, the
// stress-free start counting as the first row, as run_point does.
PointCurve point_path(const Material& m, double rho0, std::array<double, 3> e, double pmax) {
  MaterialState s = m.initial_state(rho0), n;
  PointCurve c;
  const double h = std::abs(e[2]);
  std::vector<double> eps_rows{0.0}, pz_rows{0.0};  // with the start
  for (int phase = 0; phase < 2; ++phase) {
    for (int k = 0; k < 100000; ++k) {
      double f = 1.0;
      if (k >= 1) {
        const std::size_t z = pz_rows.size();
        f = nanopress::common::landing_step(h, std::abs(eps_rows[z - 1] - eps_rows[z - 2]), pz_rows[z - 1] - pz_rows[z - 2],
                                            (phase == 0 ? pmax : 0.0) - pz_rows[z - 1], 1e-3) /
            h;
      }
      dealii::SymmetricTensor<2, 3> d;
      for (unsigned i = 0; i < 3; ++i) d[i][i] = (phase == 0 ? f : -f) * e[i];
      REQUIRE(m.update(s, d, n, nullptr).ok);
      s = n;
      eps_rows.push_back(eps_rows.back() + d[2][2]);
      pz_rows.push_back(-s.stress[2][2]);
      c.p_x.push_back(-s.stress[0][0]);
      c.p_y.push_back(-s.stress[1][1]);
      c.p_z.push_back(-s.stress[2][2]);
      c.density.push_back(s.density);
      if (phase == 0 && c.p_z.back() >= pmax) break;
      if (phase == 1 && c.p_z.back() <= 0) break;
    }
  }
  return c;
}

double rel(double a, double b) { return std::abs(a - b) / std::max(std::abs(b), 1e-12); }

}  // namespace

TEST_CASE("axisymmetric thick cylinder under outer pressure matches Lame (plane strain)", "[fem][axisymmetric]") {
  const double K = 3, G = 2, p = 1e-4, a = 0.2, b = 0.5;
  const double lam = K - 2.0 / 3.0 * G, mu = G;
  const double A = -p * b * b / (b * b - a * a), B = A * a * a;
  const double C1 = A / (2 * (lam + mu)), C2 = B / (2 * mu), ub = C1 * b + C2 / b;
  // errors of p and tau at the quadrature points and of the outer displacement u_r(b)
  auto errors = [&](int refinement) {
    const SceneResult r = run_scene_text(prm(quiet() + elastic(K, G) + KV{
        {"Scene/Type", "isostatic"}, {"Geometry/Shape", "hollow"}, {"Geometry/Diameter", "1"},
        {"Geometry/Hole diameter", "0.4"}, {"Geometry/Height", "0.4"}, {"Loading/Pressure surfaces", "outer"},
        {"Loading/Plane strain", "true"}, {"Loading/Target pressure", std::to_string(p)},
        {"Loading/Unload", "false"}, {"Mesh/Cells radial", "3"}, {"Mesh/Cells axial", "1"},
        {"Mesh/Refinement", std::to_string(refinement)}}));
    REQUIRE(r.success);
    double worst = 0;
    for (const FieldSample& s : r.final_field) {
      const double rr = s.x[0];
      const double srr = A - B / (rr * rr), stt = A + B / (rr * rr);
      const double szz = lam / (2 * (lam + mu)) * (srr + stt);
      const double pa = -(srr + stt + szz) / 3;
      const double tau = std::sqrt((srr + pa) * (srr + pa) + (stt + pa) * (stt + pa) + (szz + pa) * (szz + pa));
      worst = std::max({worst, std::abs(s.p - pa) / p, std::abs(s.tau - tau) / p});
    }
    return std::make_pair(worst, std::abs((r.curve.back().radius - b) / ub - 1));
  };
  const auto e1 = errors(1), e2 = errors(2);
  INFO("stress error " << e1.first << " -> " << e2.first << ", u_r(b) error " << e1.second << " -> " << e2.second);
  CHECK(e2.first < 5e-3);
  CHECK(e1.first / e2.first > 2.8);  // measured: 8.8e-3 -> 2.75e-3, order 1.7 in h
  CHECK(e2.second < 1e-3);         // the rest: geometric nonlinearity of p / K ~ 3e-5
}

TEST_CASE("a homogeneous 3D block along 0:0.5 reproduces the point driver of the same material", "[fem][homogeneous]") {
  // with either flow direction (the scenes' default is secant, the point driver's implicit), to
  // the ends of both branches (each last step shortened to land just past p_max and 0)
  const double x = 0.01, pmax = nanopowder_material_available() ? 1.0 : 0.5;
  for (const std::string flow : {"secant", "implicit"}) {
    const SceneResult r = run_scene_text(prm(quiet() + nanopowder() + KV{
        {"Scene/Type", "homogeneous"}, {"Scene/Geometry", "3d"}, {"Geometry/Shape", "block"},
        {"Loading/Process", "0;0.5"}, {"Loading/Strain increment", std::to_string(x)},
        {"Loading/Target pressure", std::to_string(pmax)}, {"Mesh/Cells radial", "1"},
        {"Mesh/Refinement", "0"}, {"Mesh/Degree", "1"}, {"Solver/Newton tolerance", "1e-11"},
        {"Material/Flow direction", flow}}));
    REQUIRE(r.success);
    const auto m = nanopowder_material_available() ? make_nanopowder_material(kModel, flow) : direct_material();
    const PointCurve c = point_path(*m, 0.24, {{0.0, -0.5 * x, -x}}, pmax);
    REQUIRE(r.curve.size() == c.p_z.size());
    double worst = 0;
    for (size_t k = 0; k < c.p_z.size(); ++k) {
      const auto& f = r.curve[k];
      worst = std::max({worst, std::abs(f.mean_p_dir[0] - c.p_x[k]) / pmax, std::abs(f.mean_p_dir[1] - c.p_y[k]) / pmax,
                        std::abs(f.mean_p_dir[2] - c.p_z[k]) / pmax, rel(f.mean_density, c.density[k])});
      CHECK(f.max_density - f.min_density < 1e-9);
    }
    INFO(flow << ": largest difference FE - point driver: " << worst << ", last p_z " << r.curve.back().mean_p_dir[2]);
    CHECK(worst < 1e-7);
    // the unloading landed: p_z just past 0, not up to a step of tension
    CHECK(r.curve.back().mean_p_dir[2] <= 0.0);
    CHECK(r.curve.back().mean_p_dir[2] > -2e-3 * pmax);
  }
}

TEST_CASE("frictionless die pressing is homogeneous and equals the point driver's 0:0 path", "[fem][die]") {
  const double x = 0.02;
  const SceneResult r = run_scene_text(prm(quiet() + nanopowder() + KV{
      {"Scene/Type", "die"}, {"Loading/Control", "displacement"}, {"Loading/Target displacement", "0.3"},
      {"Loading/Strain increment", std::to_string(x)}, {"Loading/Unload", "false"},
      {"Friction/Coefficient", "0"}, {"Friction/Penalty", "1e6"}, {"Mesh/Cells radial", "2"},
      {"Mesh/Cells axial", "2"}, {"Mesh/Refinement", "0"}, {"Solver/Newton tolerance", "1e-11"}}));
  REQUIRE(r.success);
  const auto m = direct_material();
  MaterialState s = m->initial_state(0.24), n;
  double worst = 0;
  for (size_t k = 0; k + 1 < r.curve.size(); ++k) {  // the last increment is clipped to the target
    dealii::SymmetricTensor<2, 3> d;
    d[2][2] = -x;
    REQUIRE(m->update(s, d, n, nullptr).ok);
    s = n;
    const auto& f = r.curve[k];
    worst = std::max({worst, rel(f.punch_pressure, -s.stress[2][2]), rel(f.bottom_force, f.top_force),
                      rel(f.mean_density, s.density)});
    CHECK(f.max_density - f.min_density < 1e-6 * f.mean_density);
  }
  INFO("largest relative difference die - point driver: " << worst);
  CHECK(worst < 1e-5);
}

TEST_CASE("isostatic pressing of a homogeneous block follows the point driver's 1:1 path", "[fem][isostatic]") {
  const double pmax = 0.5;
  const SceneResult r = run_scene_text(prm(quiet() + nanopowder() + KV{
      {"Scene/Type", "isostatic"}, {"Scene/Geometry", "3d"}, {"Geometry/Shape", "block"},
      {"Loading/Target pressure", std::to_string(pmax)}, {"Loading/Strain increment", "0.01"},
      {"Loading/Unload", "true"}, {"Mesh/Cells radial", "1"}, {"Mesh/Refinement", "0"}, {"Mesh/Degree", "1"},
      {"Solver/Newton tolerance", "1e-11"}}));
  REQUIRE(r.success);
  // the point driver along the FE's own strain increments: d eps = -ln(rho_k / rho_k-1) / 3 I
  const auto m = direct_material();
  MaterialState s = m->initial_state(0.24), n;
  double worst = 0, worst_stress = 0, rho_prev = 0.24;
  for (const auto& f : r.curve) {
    dealii::SymmetricTensor<2, 3> d = -std::log(f.mean_density / rho_prev) / 3 * dealii::unit_symmetric_tensor<3>();
    rho_prev = f.mean_density;
    REQUIRE(m->update(s, d, n, nullptr).ok);
    s = n;
    worst = std::max(worst, std::abs(-s.stress[2][2] - f.applied_pressure) / pmax);
    worst_stress = std::max({worst_stress, std::abs(f.mean_p_dir[0] - f.applied_pressure) / pmax,
                             std::abs(f.mean_p_dir[2] - f.applied_pressure) / pmax});
    CHECK(f.max_density - f.min_density < 1e-9);
  }
  INFO("pressure difference against the 1;1 point path " << worst);
  CHECK(worst_stress < 1e-8);  // the stress is the applied pressure
  CHECK(worst < 1e-6);
  CHECK(std::abs(r.curve.back().applied_pressure) < 1e-12);
  CHECK(r.curve.back().mean_density < r.curve[r.curve.size() - 2].mean_density);  // springback
}

TEST_CASE("homogeneous block of a softening material: softened steps in parts, as the point driver", "[fem][homogeneous]") {
  // the calibrated model (softening inside the surface) along "1;1" at d_eps 0.0025: one FE
  // increment per step unloaded to 0.6153 (the point driver with one material increment per step
  // too), against 0.6111 for both with 16 parts per softened step
  if (!nanopowder_material_available()) return;
  const std::string model = std::string(NANOPRESS_SOURCE_DIR) + "/data/models/calibrated.json";
  auto fe = [&](const std::string& parts) {
    const SceneResult r = run_scene_text(prm(quiet() + KV{
        {"Material/Model", "nanopowder"}, {"Material/Model file", model}, {"Material/Flow direction", "implicit"},
        {"Scene/Type", "homogeneous"}, {"Scene/Geometry", "3d"}, {"Geometry/Shape", "block"},
        {"Loading/Process", "1;1"}, {"Loading/Strain increment", "0.0025"}, {"Loading/Target pressure", "5"},
        {"Loading/Unload", "true"}, {"Loading/Softening substeps", parts}, {"Mesh/Cells radial", "1"},
        {"Mesh/Refinement", "0"}, {"Mesh/Degree", "1"}, {"Solver/Newton tolerance", "1e-11"}}));
    REQUIRE(r.success);
    return r.curve.back().mean_density;
  };
  namespace cm = nanopress::constitutive;
  const cm::NanopowderMaterial law(cm::read_model_file(model));
  auto point = [&](int parts) {
    cm::PointSettings s;
    s.process = cm::PointProcess::parse("1:1");
    s.strain_step = 0.0025;
    s.softening_substeps = parts;
    return cm::run_point(law, s).back().density;
  };
  const double fe16 = fe("16"), fe1 = fe("1"), pt16 = point(16), pt1 = point(1);
  INFO("unloaded density FE / point driver: 16 parts " << fe16 << " / " << pt16 << ", one " << fe1 << " / " << pt1);
  CHECK(std::abs(fe16 - pt16) < 2e-5);
  CHECK(std::abs(fe1 - pt1) < 2e-5);
  CHECK(fe1 - fe16 > 2e-3);
}

TEST_CASE("isostatic unloading of a softening material: short increments where the softening falls", "[fem][isostatic]") {
  // The calibrated model softens its moduli inside the surface, taken at the start of each
  // increment; 4 equal unloading increments from 0.5 GPa end 0.002 too dense (the cylinder of
  // examples/isostatic_cylinder.prm: 0.5554 against 0.5533 with 1024), the softening tolerance
  // shortens the increments where the factor falls
  if (!nanopowder_material_available()) return;
  auto unloaded = [](const std::string& tolerance, const std::string& increments) {
    const SceneResult r = run_scene_text(prm(quiet() + KV{
        {"Material/Model", "nanopowder"},
        {"Material/Model file", std::string(NANOPRESS_SOURCE_DIR) + "/data/models/calibrated.json"},
        {"Scene/Type", "isostatic"}, {"Scene/Geometry", "3d"}, {"Geometry/Shape", "block"},
        {"Loading/Target pressure", "0.5"}, {"Loading/Strain increment", "0.02"}, {"Loading/Unload", "true"},
        {"Loading/Unload increments", increments}, {"Loading/Softening tolerance", tolerance},
        {"Mesh/Cells radial", "1"}, {"Mesh/Refinement", "0"}, {"Mesh/Degree", "1"}}));
    REQUIRE(r.success);
    CHECK(std::abs(r.curve.back().applied_pressure) < 1e-12);
    return std::make_pair(r.curve.back().mean_density, r.curve.size());
  };
  const auto [fixed, n_fixed] = unloaded("0", "4");
  const auto [adaptive, n_adaptive] = unloaded("0.05", "4");
  const auto [reference, n_reference] = unloaded("0", "1024");
  INFO("unloaded density: 4 equal increments " << fixed << ", adaptive " << adaptive << " (" << n_adaptive
       << " records), 1024 equal " << reference);
  CHECK(fixed - reference > 1e-3);
  CHECK(std::abs(adaptive - reference) < 0.25 * (fixed - reference));
  CHECK(n_adaptive < n_reference / 4);
}

namespace {
KV die_friction(const std::string& action, double mu, int refinement, double x, double travel) {
  return quiet() + nanopowder() + KV{
      {"Scene/Type", "die"}, {"Loading/Action", action}, {"Loading/Control", "displacement"},
      {"Loading/Target displacement", std::to_string(travel)}, {"Loading/Strain increment", std::to_string(x)},
      {"Loading/Unload", "false"}, {"Friction/Coefficient", std::to_string(mu)},
      {"Mesh/Cells radial", "2"}, {"Mesh/Cells axial", "2"}, {"Mesh/Refinement", std::to_string(refinement)}};
}
}  // namespace

TEST_CASE("single action with wall friction: force balance, mass, densest at the top outer edge", "[fem][friction]") {
  const SceneResult r = run_scene_text(prm(die_friction("single", 0.3, 2, 0.03, 0.5)));
  REQUIRE(r.success);
  for (const auto& f : r.curve) {
    // axial equilibrium of the powder: top punch = bottom punch + wall friction
    CHECK(std::abs(f.top_force - f.bottom_force - f.wall_force_z) < 1e-4 * f.top_force);  // Newton tolerance 1e-5
    CHECK(f.bottom_force < f.top_force);
    // mass: mean density x volume = initial mass (to the time-integration error)
    CHECK(rel(f.mean_density, f.geometric_density) < 2e-3);
  }
  const auto& last = r.curve.back();
  const FieldSample* best = &r.final_field.front();
  for (const auto& s : r.final_field)
    if (s.density > best->density) best = &s;
  INFO("densest point r = " << best->x[0] << ", z = " << best->x[1] << " of R = 1, h = " << last.height);
  CHECK(best->x[0] > 0.75 * 0.5);
  CHECK(best->x[1] > 0.75 * last.height);
  CHECK(last.max_density > last.min_density * 1.01);
}

TEST_CASE("die ejection by push-out: the ejection force is the wall friction, and the part leaves the die", "[fem][friction][eject]") {
  const double mu = 0.3;
  KV scene = die_friction("single", mu, 1, 0.03, 0.5);
  for (auto& kv : scene)
    if (kv.first == "Loading/Unload") kv.second = "true";
  scene = scene + KV{{"Loading/Eject", "true"}, {"Loading/Eject by", "push"}, {"Loading/Die height", "1.2"}};
  const SceneResult r = run_scene_text(prm(scene));
  REQUIRE(r.success);
  const double edge = 1.2;  // Height 1
  double peak = 0;
  int sliding = 0;
  for (std::size_t k = 1; k < r.curve.size(); ++k) {
    const IncrementRecord& f = r.curve[k];
    if (f.phase != "eject") continue;
    CHECK(std::abs(f.top_force) < 1e-6 * std::max(1.0, peak));  // the top punch is released
    // axial equilibrium: the bottom punch pushes against the wall friction alone
    CHECK(std::abs(f.bottom_force + f.wall_force_z) < 1e-4 * std::max(1e-3, f.bottom_force));
    peak = std::max(peak, f.bottom_force);
    // Sliding wholly inside the die (the part's top below the edge), after the first pushes
    // have turned the friction: every wall point slips by the push v, and the regularised
    // Coulomb law gives mu t_n v / sqrt(v^2 + (0.05 v)^2).
    const double push = f.bottom_displacement - r.curve[k - 1].bottom_displacement;
    const bool inside = f.bottom_displacement + f.height < edge - 1e-9;
    if (inside && f.bottom_displacement > 0.05) {
      ++sliding;
      INFO("step " << f.step << " push " << push);
      CHECK_THAT(f.bottom_force, WithinRel(mu * f.wall_force_r / std::sqrt(1 + 0.05 * 0.05), 1e-4));
    }
  }
  CHECK(sliding >= 1);
  double pressed = 0;
  for (const auto& f : r.curve) pressed = std::max(pressed, f.top_force);
  CHECK(peak > 0.01 * pressed);  // the residual wall pressure resists
  const IncrementRecord& last = r.curve.back();
  CHECK(last.phase == "eject");
  CHECK(last.bottom_displacement >= edge);  // the bottom face has passed the edge
  CHECK(last.wall_force_r == 0.0);          // no point touches the die
  CHECK(std::abs(last.bottom_force) < 1e-6 * peak);
  CHECK(rel(last.mean_density, last.geometric_density) < 2e-3);  // mass
}

TEST_CASE("die ejection without friction: pushed out or released by the opening wall, the same springback density", "[fem][eject]") {
  KV base = quiet() + nanopowder() + KV{{"Scene/Type", "die"}, {"Loading/Control", "displacement"},
                                      {"Loading/Target displacement", "0.5"}, {"Loading/Strain increment", "0.03"},
                                      {"Loading/Unload", "true"}, {"Loading/Eject", "true"},
                                      {"Mesh/Cells radial", "2"}, {"Mesh/Cells axial", "2"}, {"Mesh/Refinement", "1"}};
  const SceneResult push = run_scene_text(prm(base + KV{{"Loading/Eject by", "push"}}));
  const SceneResult open = run_scene_text(prm(base + KV{{"Loading/Eject by", "opening"}}));
  REQUIRE(push.success);
  REQUIRE(open.success);
  const IncrementRecord &a = push.curve.back(), &b = open.curve.back();
  INFO("push " << a.mean_density << ", opening " << b.mean_density);
  // the part leaves its lateral constraint gradually over the die's lip instead of all at once:
  // the plastic springback differs a little in shape (docs/fem.md), not in volume
  CHECK(std::abs(a.mean_density - b.mean_density) < 5e-4);
  CHECK(a.wall_force_r == 0.0);
  double pressed = 0;
  for (const auto& f : push.curve) pressed = std::max(pressed, f.top_force);
  for (const auto& f : push.curve)
    if (f.phase == "eject") CHECK(std::abs(f.bottom_force) < 1e-4 * pressed);  // mu = 0: none (Newton tolerance 1e-5)
}

namespace {
/// The default die from the loose fill (H = D = 10, 4 x 4 cells, Q2, mu = 0.2) with a nanopowder
/// model file (relative to the source tree), single action to `target` GPa, no unloading.
KV die_from_fill(const std::string& model_file, double target, double increment) {
  return quiet() + KV{{"Material/Model", "nanopowder"},
                      {"Material/Model file", std::string(NANOPRESS_SOURCE_DIR) + model_file},
                      {"Material/Initial density", "0.24"}, {"Scene/Type", "die"}, {"Loading/Action", "single"},
                      {"Loading/Control", "pressure"}, {"Loading/Target pressure", std::to_string(target)},
                      {"Loading/Strain increment", std::to_string(increment)}, {"Loading/Unload", "false"},
                      {"Friction/Coefficient", "0.2"}, {"Geometry/Height", "10"}, {"Geometry/Diameter", "10"},
                      {"Mesh/Cells radial", "4"}, {"Mesh/Cells axial", "4"}, {"Mesh/Refinement", "0"},
                      {"Mesh/Degree", "2"}};
}
}  // namespace

TEST_CASE("steep cap from loose fill: the die with wall friction presses without a stall at the first increments", "[fem][friction][robustness]") {
  // tests/data/model_steep_cap_small.json: the small-data calibration of the pipeline test (k at
  // its bound 200, a near-corner cap) with omega1 = 0.77. The fill sits at the apex of a vanishing
  // surface; before session 9 the Newton of step 1 stalled (|R|/F 0.48 after the predictor for
  // any increment size, then line-search steps of 1/32) and the run stopped with too many cuts
  // at step 1 (omega1 = 0.97 ran through 150 cuts). Measured now: 2 cuts.
  if (!nanopowder_material_available()) return;
  const KV scene = die_from_fill("/tests/data/model_steep_cap_small.json", 0.3, 0.02);
  const SceneResult r = run_scene_text(prm(scene));
  REQUIRE(r.success);
  INFO("cuts " << r.total_cuts << ", increments " << r.curve.size());
  CHECK(r.total_cuts <= 8);
  const auto& last = r.curve.back();
  CHECK(last.punch_pressure == Approx(0.3).epsilon(0.01));
  CHECK(last.bottom_force < last.top_force);  // the wall carries part of the load
  CHECK(last.max_density > last.min_density * 1.01);
}

TEST_CASE("implicit flow rule: the die with wall friction presses with few cuts, each point continuing its local root", "[fem][friction][robustness]") {
  // The paper's implicit rule has several local roots at the soft states near the top outer edge
  // early in pressing. When each local return started from the elastic trial, the root it found
  // could swap under a global correction of 1e-7, the residual stalled at |R|/F ~ 1e-4 and this
  // scene (paper model, 0.5 GPa, 4 x 4 cells) took 583 increments, 504 cuts and 58 s. Started
  // from the root of the point's last accepted iterate in the same increment (ReturnStart),
  // measured: 87 increments, 3 cuts, 0.33 s, mean density 0.5631.
  if (!nanopowder_material_available()) return;
  const KV scene = die_from_fill("/data/models/paper.json", 0.5, 0.01) + KV{{"Material/Flow direction", "implicit"}};
  const SceneResult r = run_scene_text(prm(scene));
  REQUIRE(r.success);
  INFO("cuts " << r.total_cuts << ", increments " << r.curve.size());
  CHECK(r.total_cuts <= 20);
  const auto& last = r.curve.back();
  CHECK(last.punch_pressure == Approx(0.5).epsilon(0.01));
  CHECK(last.mean_density == Approx(0.5633).margin(5e-4));
  CHECK(last.bottom_force < last.top_force);
}

TEST_CASE("double action with wall friction: symmetric punches and a low-density neutral zone", "[fem][friction]") {
  const SceneResult r = run_scene_text(prm(die_friction("double", 0.3, 2, 0.03, 0.5)));
  REQUIRE(r.success);
  const auto& last = r.curve.back();
  CHECK(rel(last.bottom_force, last.top_force) < 1e-3);
  // near the wall: density at mid-height below the density at the top and at the bottom
  const double z0 = last.top_displacement * 0 + r.final_field.front().x[1];
  (void)z0;
  double zmin = 1e300, zmax = -1e300;
  for (const auto& s : r.final_field) {
    zmin = std::min(zmin, s.x[1]);
    zmax = std::max(zmax, s.x[1]);
  }
  const double h = zmax - zmin;
  double mid = 0, ends = 0;
  int nm = 0, ne = 0;
  for (const auto& s : r.final_field) {
    if (s.x[0] < 0.4) continue;  // outer fifth of the radius 0.5
    const double t = (s.x[1] - zmin) / h;
    if (t > 0.4 && t < 0.6) mid += s.density, ++nm;
    if (t < 0.1 || t > 0.9) ends += s.density, ++ne;
  }
  REQUIRE(nm > 0);
  REQUIRE(ne > 0);
  mid /= nm;
  ends /= ne;
  INFO("wall region: mid-height density " << mid << ", near the punches " << ends);
  CHECK(mid < ends * 0.995);
}

TEST_CASE("increment cutting: refused local updates are cut and the run still converges", "[fem][cutting]") {
  // the cap check model refuses |d eps| > 0.03: a strain increment of 0.1 must be cut
  auto scene = [&](double x, double limit) {
    return run_scene_text(prm(quiet() + cap(limit) + KV{
        {"Scene/Type", "die"}, {"Loading/Control", "displacement"}, {"Loading/Target displacement", "0.3"},
        {"Loading/Strain increment", std::to_string(x)}, {"Loading/Unload", "false"},
        {"Mesh/Cells radial", "2"}, {"Mesh/Cells axial", "2"}, {"Mesh/Refinement", "0"}}));
  };
  const SceneResult cut = scene(0.1, 0.03);
  REQUIRE(cut.success);
  CHECK(cut.total_cuts > 0);
  const SceneResult fine = scene(0.02, 1.0);
  CHECK(rel(cut.curve.back().punch_pressure, fine.curve.back().punch_pressure) < 2e-2);
  // too few cuts allowed: the run stops with a message instead of a wrong answer
  const std::string text = prm(quiet() + cap(0.03) + KV{
      {"Scene/Type", "die"}, {"Loading/Control", "displacement"}, {"Loading/Target displacement", "0.3"},
      {"Loading/Strain increment", "0.5"}, {"Solver/Max cuts", "1"}, {"Mesh/Refinement", "0"}});
  CHECK_THROWS_WITH(run_scene_text(text), Catch::Contains("too many cuts"));
}

namespace {
/// Mean density in 4 x 4 bins of (r / R, (z - z_min) / h): a mesh-independent view of the field.
std::vector<double> binned(const std::vector<FieldSample>& f) {
  double zmin = 1e300, zmax = -1e300, rmax = 0;
  for (const auto& s : f) {
    zmin = std::min(zmin, s.x[1]);
    zmax = std::max(zmax, s.x[1]);
    rmax = std::max(rmax, s.x[0]);
  }
  std::vector<double> m(16, 0), w(16, 0);
  for (const auto& s : f) {
    const int i = std::min(3, int(4 * s.x[0] / rmax)), j = std::min(3, int(4 * (s.x[1] - zmin) / (zmax - zmin)));
    m[4 * j + i] += s.density * s.weight;
    w[4 * j + i] += s.weight;
  }
  for (int k = 0; k < 16; ++k) m[k] /= w[k];
  return m;
}
double field_error(const std::vector<double>& a, const std::vector<double>& b) {
  double e = 0;
  for (size_t k = 0; k < a.size(); ++k) e = std::max(e, std::abs(a[k] - b[k]) / b[k]);
  return e;
}
}  // namespace

TEST_CASE("mesh and increment convergence of punch force and density field", "[fem][convergence]") {
  // single action, mu = 0.3, 40 % travel; reference: refinement 3 (mesh) and x = 0.005 (increments)
  SECTION("mesh") {
    std::vector<SceneResult> r;
    for (int ref = 0; ref <= 3; ++ref) r.push_back(run_scene_text(prm(die_friction("single", 0.3, ref, 0.04, 0.4))));
    const auto bref = binned(r[3].final_field);
    std::vector<double> ef, ed;
    for (int k = 0; k < 3; ++k) {
      ef.push_back(rel(r[k].curve.back().top_force, r[3].curve.back().top_force));
      ed.push_back(field_error(binned(r[k].final_field), bref));
      WARN("mesh refinement " << k << ": punch force error " << ef.back() << ", density field error " << ed.back());
    }
    CHECK(ef[1] < ef[0]);
    CHECK(ef[2] < ef[1]);
    CHECK(ed[2] < ed[0]);
    CHECK(std::log2(ef[0] / ef[2]) / 2 > 0.8);  // measured rate in h
  }
  SECTION("increments") {
    const std::vector<double> xs{0.08, 0.04, 0.02, 0.005};
    std::vector<SceneResult> r;
    for (double x : xs) r.push_back(run_scene_text(prm(die_friction("single", 0.3, 1, x, 0.4))));
    std::vector<double> ef;
    for (int k = 0; k < 3; ++k) {
      ef.push_back(rel(r[k].curve.back().top_force, r[3].curve.back().top_force));
      WARN("strain increment " << xs[k] << ": punch force error " << ef.back() << ", "
                               << r[k].total_newton_iterations / double(r[k].curve.size()) << " Newton iterations per increment");
    }
    CHECK(ef[1] < ef[0]);
    CHECK(ef[2] < ef[1]);
    CHECK(std::log2(ef[0] / ef[2]) / 2 > 0.8);  // measured rate in the increment size
  }
}

TEST_CASE("die unloading of a softening material: no unloading increment longer than a loading one", "[fem][die]") {
  // The calibrated model yields in reverse and softens inside the surface as the punch retracts,
  // both integrated at first order in an increment's travel; the unloading takes none longer
  // than a loading increment's (Loading/Strain increment), whatever the force steps (one here).
  // Measured on the default scene: 0.6183 with 5 force steps alone against the limit 0.6122
  // (docs/fem.md). Frictionless, one cell: the "0;0" path, whose continuum limit is the point
  // driver's at a fine step (0.6059 at p_z = 2 GPa, secant rule as the scenes, session 33's model
  // with the shear hardening's path memory; 0.6058 with session 25's and 24's, 0.6052 with
  // session 22's, 0.6059 before session 21's joint refinement).
  if (!nanopowder_material_available()) return;
  const std::string model = std::string(NANOPRESS_SOURCE_DIR) + "/data/models/calibrated.json";
  auto die = [&](double x) {
    const SceneResult r = run_scene_text(prm(quiet() + KV{
        {"Material/Model", "nanopowder"}, {"Material/Model file", model},
        {"Scene/Type", "die"}, {"Loading/Action", "single"}, {"Loading/Control", "pressure"},
        {"Loading/Target pressure", "2"}, {"Loading/Strain increment", std::to_string(x)},
        {"Loading/Unload", "true"}, {"Loading/Unload increments", "1"}, {"Loading/Eject", "false"},
        {"Loading/Target tolerance", "1e-6"}, {"Friction/Coefficient", "0"}, {"Mesh/Cells radial", "1"},
        {"Mesh/Cells axial", "1"}, {"Mesh/Refinement", "0"}, {"Mesh/Degree", "1"}}));
    REQUIRE(r.success);
    REQUIRE(r.curve.back().phase == "unload");
    int unload_records = 0;
    for (const auto& c : r.curve) unload_records += c.phase == "unload";
    return std::make_pair(r.curve.back().mean_density, unload_records);
  };
  namespace cm = nanopress::constitutive;
  cm::UpdateOptions secant;
  secant.flow_direction = cm::FlowDirection::secant;
  const cm::NanopowderMaterial law(cm::read_model_file(model), secant);
  cm::PointSettings s;
  s.process = cm::PointProcess::parse("0:0");
  s.p_max = 2.0;
  s.strain_step = 0.0001;
  const double limit = cm::run_point(law, s).back().density;
  const auto [coarse, n_coarse] = die(0.04);
  const auto [fine, n_fine] = die(0.0025);
  INFO("unloaded density: point driver limit " << limit << "; die at x = 0.04 " << coarse << " (" << n_coarse
       << " unloading increments), at 0.0025 " << fine << " (" << n_fine << ")");
  CHECK(limit == Approx(0.6059).margin(3e-4));  // docs/fem.md; a changed model moves it
  CHECK(n_fine > 3 * n_coarse);                 // the travel, not the one force step, sets them
  CHECK(std::abs(coarse - limit) > 2e-3);       // the check below can fail
  CHECK(std::abs(fine - limit) < 1.2e-3);
}

TEST_CASE("Material/Local tolerance reaches the local return: a loose one moves the result, within its size", "[fem][homogeneous]") {
  // the homogeneous block on "0;0.5" to 1 GPa with the local return's tolerance at 1e-3 (loose)
  // and the material's default 1e-11: the loose one must change the curve (the parameter is
  // used) and by no more than its own order (the residuals are scaled by max(p_a, |p|))
  if (!nanopowder_material_available()) return;
  auto final_pz = [](const std::string& tolerance) {
    const SceneResult r = run_scene_text(prm(quiet() + nanopowder() + KV{
        {"Material/Local tolerance", tolerance}, {"Scene/Type", "homogeneous"}, {"Scene/Geometry", "3d"},
        {"Geometry/Shape", "block"}, {"Loading/Process", "0;0.5"}, {"Loading/Strain increment", "0.01"},
        {"Loading/Target pressure", "1"}, {"Loading/Unload", "false"}, {"Mesh/Cells radial", "1"},
        {"Mesh/Refinement", "0"}, {"Mesh/Degree", "1"}}));
    REQUIRE(r.success);
    return std::make_pair(r.curve.back().mean_p_dir[0], r.curve.back().mean_density);
  };
  const auto [px_loose, rho_loose] = final_pz("1e-3");
  const auto [px_tight, rho_tight] = final_pz("1e-11");
  INFO("p_x at the end: " << px_loose << " (1e-3) against " << px_tight << " (1e-11); density " << rho_loose
                           << " against " << rho_tight);
  CHECK(std::abs(px_loose - px_tight) > 1e-9);
  CHECK(std::abs(px_loose - px_tight) < 1e-2 * std::abs(px_tight));
  CHECK(std::abs(rho_loose - rho_tight) < 1e-3);
}

TEST_CASE("nanopowder adapter: the converted tangent is the derivative of the stress", "[fem][adapter]") {
  if (!nanopowder_material_available()) {
    WARN("constitutive library not built: adapter test skipped");
    return;
  }
  const auto m = make_nanopowder_material(kModel);
  MaterialState s = m->initial_state(0.24), n;
  dealii::SymmetricTensor<2, 3> d;
  d[0][0] = -0.01;
  d[1][1] = -0.005;
  d[2][2] = -0.03;
  for (int k = 0; k < 20; ++k) {  // a compacted, plastically loading state
    REQUIRE(m->update(s, d, n, nullptr).ok);
    s = n;
  }
  dealii::SymmetricTensor<2, 3> de;
  de[0][0] = -0.001;
  de[1][1] = -0.0004;
  de[2][2] = -0.002;
  de[0][1] = 0.0003;
  de[1][2] = -0.0002;
  dealii::SymmetricTensor<4, 3> C;
  REQUIRE(m->update(s, de, n, &C).ok);
  CHECK(n.plastic);
  double worst = 0;
  const double h = 1e-7;
  for (unsigned a = 0; a < 3; ++a)
    for (unsigned b = a; b < 3; ++b) {
      dealii::SymmetricTensor<2, 3> dp = de, dm = de;
      dp[a][b] += h;
      dm[a][b] -= h;
      MaterialState np, nm;
      REQUIRE(m->update(s, dp, np, nullptr).ok);
      REQUIRE(m->update(s, dm, nm, nullptr).ok);
      // deal.II's C : e with e = unit perturbation of the symmetric component (a,b)
      dealii::SymmetricTensor<2, 3> e;
      e[a][b] = 1;
      const dealii::SymmetricTensor<2, 3> lin = C * e;
      const dealii::SymmetricTensor<2, 3> fd = (np.stress - nm.stress) / (2 * h);
      worst = std::max(worst, (lin - fd).norm() / std::max(1.0, C.norm()));
    }
  CHECK(worst < 1e-5);
}

TEST_CASE("nanopowder adapter: the reverse-loading fabric survives the history round trip", "[fem][adapter]") {
  // data/models/calibrated.json has yield.reverse: on the uniaxial unloading the deviator turns
  // over and yields at a fraction of the surface only if the fabric made during loading comes
  // back from the quadrature-point history (MaterialState::internal); without it the reversed
  // deviator is held by the full surface and p_x stays near 1.9 GPa at p_z = 0 (docs/material.md).
  if (!nanopowder_material_available()) return;
  const auto m = make_nanopowder_material(std::string(NANOPRESS_SOURCE_DIR) + "/data/models/calibrated.json", "secant");
  MaterialState s = m->initial_state(0.24), n;
  dealii::SymmetricTensor<2, 3> d;
  d[2][2] = -0.002;
  for (int k = 0; k < 5000 && -s.stress[2][2] < 3.0; ++k) {
    REQUIRE(m->update(s, d, n, nullptr).ok);
    s = n;
  }
  const double px_loaded = -s.stress[0][0], rho_loaded = s.density;
  double fabric = 0;
  for (int k = 2; k < 8; ++k) fabric += s.internal[k] * s.internal[k];
  CHECK(std::sqrt(fabric) > 0.99);
  d[2][2] = 5e-4;
  for (int k = 0; k < 5000 && -s.stress[2][2] > 0.0; ++k) {
    REQUIRE(m->update(s, d, n, nullptr).ok);
    s = n;
  }
  INFO("loaded: p_x " << px_loaded << ", rho " << rho_loaded << "; unloaded: p_x " << -s.stress[0][0] << ", rho "
                      << s.density);
  CHECK(px_loaded > 1.5);
  CHECK(-s.stress[0][0] < 0.4);  // 0.25 (the DEM's "0;0" ends at 0.23 GPa)
  CHECK(s.density < rho_loaded - 0.05);  // 0.060 with the fabric (session 8: 0.0596); held by the full surface it springs back far less
}

TEST_CASE("nanopowder adapter: the shear-hardening offset survives the history round trip", "[fem][adapter]") {
  // data/models/calibrated.json has yield.shear_hardening: the die path from a loose fill shears
  // plastically, the offset (MaterialState::internal[9], its applied part [10]) grows and must come
  // back from the quadrature-point history; the adapter's states then follow the constitutive
  // material's own to rounding
  if (!nanopowder_material_available()) return;
  namespace cm = nanopress::constitutive;
  const std::string model = std::string(NANOPRESS_SOURCE_DIR) + "/data/models/calibrated.json";
  const auto m = make_nanopowder_material(model, "secant");
  cm::UpdateOptions o;
  o.flow_direction = cm::FlowDirection::secant;
  const cm::NanopowderMaterial law(cm::read_model_file(model), o);
  REQUIRE(law.parameters().shear.active());
  MaterialState s = m->initial_state(0.30), n;
  cm::MaterialState c = law.initial_state(0.30, 0.0), cn;
  dealii::SymmetricTensor<2, 3> d;
  d[2][2] = -0.002;
  cm::Vector6 de = cm::Vector6::Zero();
  de[2] = -0.002;
  for (int k = 0; k < 5000 && -s.stress[2][2] < 0.05; ++k) {
    REQUIRE(m->update(s, d, n, nullptr).ok);
    REQUIRE(law.update(c, de, cn, nullptr).success);
    s = n;
    c = cn;
  }
  INFO("at p_z " << -s.stress[2][2] << ": offset " << s.internal[9] << ", applied " << s.internal[10] << ", rho "
                 << s.density << " (material " << c.density << ")");
  CHECK(s.internal[9] > 0.005);
  // the applied part is the offset times the fade at the compaction's own rho_c
  double fade, dfade;
  law.parameters().shear.fade(s.density_plast - s.internal[10], fade, dfade);
  CHECK(s.internal[10] == Approx(s.internal[9] * fade).epsilon(1e-12));
  CHECK(s.internal[9] == Approx(c.shear_offset).epsilon(1e-10));
  CHECK(s.density_plast == Approx(c.density_plast).epsilon(1e-12));
  CHECK(-s.stress[2][2] == Approx(-c.stress(2, 2)).epsilon(1e-10));
}

TEST_CASE("FE with the calibrated model: unloaded densities of the DEM point-test paths", "[fem][dem]") {
  // data/models/calibrated.json (softening inside the surface, reverse loading) along "1;1",
  // "0;0.5" and "0;0", homogeneous block, load to 5 GPa and unload: the FE end density against
  // the DEM's (last row of data/dem/<process>.csv). Stated tolerance 0.002 (the point driver at
  // this increment: +0.0008, -0.0003, -0.0016 with reverse reference `loading`, session 12;
  // +0.0008, +0.0003, -0.0010 with session 11's `surface` model; the DEM's 2 SEM is
  // 0.0009-0.0011); without
  // reverse loading "0;0" ended 0.048 too dense, without the softening "1;1" 0.032.
  if (!nanopowder_material_available()) return;
  // the implicit flow rule, the one the calibration's point runs use (the pressing scenes' default,
  // the secant rule, unloads "0;0" and "0;0.5" 0.0034 and 0.0033 denser: docs/material.md)
  // and data/models/calibrated_secant.json, the same fitted for the secant rule, with that rule
  // (session 23: 0.6121, 0.6211, 0.6244 against the DEM's 0.6125, 0.6206, 0.6248; calibrated.json
  // implicit 0.6121, 0.6208, 0.6241)
  for (const auto& [model_file, flow] : std::vector<std::pair<std::string, std::string>>{
           {"calibrated.json", "implicit"}, {"calibrated_secant.json", "secant"}}) {
  const KV model = {{"Material/Model", "nanopowder"},
                    {"Material/Model file", std::string(NANOPRESS_SOURCE_DIR) + "/data/models/" + model_file},
                    {"Material/Flow direction", flow}};
  for (const auto& [process, file] : std::vector<std::pair<std::string, std::string>>{
           {"1;1", "kx1_ky1.csv"}, {"0;0.5", "kx0_ky0.5.csv"}, {"0;0", "kx0_ky0.csv"}}) {
    std::ifstream in(std::string(NANOPRESS_SOURCE_DIR) + "/data/dem/" + file);
    REQUIRE(in);
    std::string line, last;
    std::getline(in, line);
    std::vector<std::string> head;
    {
      std::stringstream ss(line);
      for (std::string c; std::getline(ss, c, ',');) head.push_back(c);
    }
    while (std::getline(in, line))
      if (!line.empty()) last = line;
    std::vector<std::string> v;
    {
      std::stringstream ss(last);
      for (std::string c; std::getline(ss, c, ',');) v.push_back(c);
    }
    const auto col = std::size_t(std::find(head.begin(), head.end(), "density") - head.begin());
    REQUIRE(col < v.size());
    const double rho_dem = std::stod(v[col]);
    const SceneResult r = run_scene_text(prm(quiet() + model + KV{
        {"Scene/Type", "homogeneous"}, {"Scene/Geometry", "3d"}, {"Geometry/Shape", "block"},
        {"Loading/Process", process}, {"Loading/Strain increment", "0.0005"}, {"Loading/Target pressure", "5"},
        {"Loading/Unload", "true"}, {"Mesh/Cells radial", "1"}, {"Mesh/Refinement", "0"}, {"Mesh/Degree", "1"}}));
    REQUIRE(r.success);
    const double rho_fe = r.curve.back().mean_density;
    INFO(model_file << ", " << flow << " rule, " << process << ": FE unloaded density " << rho_fe << ", DEM " << rho_dem);
    CHECK(r.curve.back().phase == "unload");
    CHECK(std::abs(rho_fe - rho_dem) < 0.002);
  }
  }
}

TEST_CASE("FE on the DEM point-test paths lies within the DEM error bars of data/dem", "[fem][dem]") {
  // data/dem/<process>.csv: averaged DEM curves (columns phase, density, p_z, p_z_sem), made by
  // `nanopress dem campaign`. Until that data set exists the check has nothing to compare with.
  if (!nanopowder_material_available()) return;
  int compared = 0;
  for (const auto& [process, file] : std::vector<std::pair<std::string, std::string>>{
           {"0;0", "kx0_ky0.csv"}, {"1;1", "kx1_ky1.csv"}, {"0;0.5", "kx0_ky0.5.csv"}}) {
    std::ifstream in(std::string(NANOPRESS_SOURCE_DIR) + "/data/dem/" + file);
    if (!in) continue;
    std::string line;
    std::getline(in, line);
    std::vector<std::string> head;
    {
      std::stringstream ss(line);
      for (std::string c; std::getline(ss, c, ',');) head.push_back(c);
    }
    auto col = [&](const std::string& n) { return int(std::find(head.begin(), head.end(), n) - head.begin()); };
    const int ip = col("phase"), ir = col("density"), iz = col("p_z"), is = col("p_z_sem");
    REQUIRE(ir < int(head.size()));
    REQUIRE(iz < int(head.size()));
    REQUIRE(is < int(head.size()));
    std::vector<std::array<double, 3>> dem;
    while (std::getline(in, line)) {
      std::vector<std::string> v;
      std::stringstream ss(line);
      for (std::string c; std::getline(ss, c, ',');) v.push_back(c);
      if (ip < int(head.size()) && v[ip] != "load") continue;
      dem.push_back({{std::stod(v[ir]), std::stod(v[iz]), std::stod(v[is])}});
    }
    for (const std::string model : {"paper", "calibrated", "calibrated_secant"}) {
    // paper.json: the paper's surface with its p_a table from this data set's "1;1" curve;
    // calibrated.json: the model calibrated on this data set (the pipeline's default);
    // calibrated_secant.json: the same fitted for the secant rule that these scenes integrate
    const KV shipped = {{"Material/Model", "nanopowder"},
                        {"Material/Model file", std::string(NANOPRESS_SOURCE_DIR) + "/data/models/" + model + ".json"}};
    const SceneResult r = run_scene_text(prm(quiet() + shipped + KV{
        {"Scene/Type", "homogeneous"}, {"Scene/Geometry", "3d"}, {"Geometry/Shape", "block"},
        {"Loading/Process", process}, {"Loading/Strain increment", "0.0005"}, {"Loading/Target pressure", "5"},
        {"Loading/Unload", "false"}, {"Mesh/Cells radial", "1"}, {"Mesh/Refinement", "0"}, {"Mesh/Degree", "1"}}));
    REQUIRE(r.success);
    int outside = 0, n = 0;
    for (const auto& d : dem) {
      size_t k = 1;
      while (k + 1 < r.curve.size() && r.curve[k].mean_density < d[0]) ++k;
      if (k + 1 >= r.curve.size() || d[0] < r.curve.front().mean_density) continue;
      const auto &a = r.curve[k - 1], &b = r.curve[k];
      const double t = (d[0] - a.mean_density) / (b.mean_density - a.mean_density);
      const double pz = a.mean_p_dir[2] + t * (b.mean_p_dir[2] - a.mean_p_dir[2]);
      ++n;
      if (std::abs(pz - d[1]) > 2 * d[2] + 1e-3) ++outside;
    }
    // On "1;1" the FE path of either model must lie within the DEM error bars (measured: 9 of 194
    // points outside with paper.json, 3 of 193 with calibrated.json). On the sheared paths it
    // measures how far each model's surface is from our DEM (docs/fem.md): "0;0" 149 of 180
    // (paper) and 16 of 189 (calibrated) outside, "0;0.5" 128 of 184 and 11 of 190 (session 33's
    // model, the shear hardening with its path memory; 18 and 11 with session 25's model; 19 and
    // 13 with session 24's, the shear hardening's shape refined; 26 and 33 with session 22's; 34 with session 21's joint refinement, fitted with the point driver's implicit rule while the scenes run the
    // secant one; 52 and 21 with session 20's p_a table down to 10 kPa, 56 and 23 with session
    // 19's refit, 96 and 30 with session 18's model, 122 and 68 before session 17's shear
    // hardening). The calibrated model must not fall back past a quarter more than that: a bound
    // on a regression, not a claim of agreement.
    INFO(process << ", " << model << ": " << outside << " of " << n << " DEM points outside 2 SEM");
    if (process == "1;1") {
      CHECK(n > 50);
      CHECK(outside <= n / 20);  // 95 %
    } else {
      WARN(process << ", " << model << ".json: " << outside << " of " << n << " DEM points outside 2 SEM");
      if (model == std::string("calibrated")) {
        CHECK(n > 150);
        CHECK(outside <= (process == "0;0" ? 20 : 14));
      }
      if (model == std::string("calibrated_secant")) {  // measured 8 of 189 and 11 of 190 (session 33; 5 and 13 in session 26, 7 and 14 in session 25, 13 and 11 in session 24, 22 and 35 in session 23)
        CHECK(n > 150);
        CHECK(outside <= (process == "0;0" ? 10 : 14));
      }
    }
    }
    ++compared;
  }
  if (compared == 0) WARN("data/dem/ has no averaged DEM curves yet: nothing to compare with");
}

TEST_CASE("checkpoint: a run stopped by too many cuts saves its state, and only the same scene resumes it", "[fem][checkpoint]") {
  // Isostatic block of the cap model, which refuses |d eps| > 0.01: the pressure increments
  // double from 1e-3 of the target until one strains more than that and is cut. With
  // Max cuts = 0 the run stops there (a few increments in) with its checkpoint and CSV.
  namespace fs = std::filesystem;
  const std::string dir = "fem_test_checkpoint";
  fs::remove_all(dir);
  const KV scene = quiet() + cap(0.01) + KV{
      {"Scene/Type", "isostatic"}, {"Geometry/Shape", "block"}, {"Mesh/Cells radial", "2"},
      {"Mesh/Refinement", "0"}, {"Loading/Target pressure", "0.1"}, {"Loading/Strain increment", "0.05"},
      {"Loading/Unload", "true"}, {"Scene/Output directory", dir}, {"Scene/Output name", "iso"}};
  const KV on = {{"Checkpoint/Interval", "120"}, {"Scene/Write csv", "true"}};
  const SceneResult ref = run_scene_text(prm(scene + KV{{"Solver/Max cuts", "8"}}));
  REQUIRE(ref.success);
  REQUIRE(ref.total_cuts > 0);
  std::string stopped;
  try {
    run_scene_text(prm(scene + on + KV{{"Solver/Max cuts", "0"}}));
  } catch (const std::exception& e) {
    stopped = e.what();
  }
  INFO(stopped);
  REQUIRE_THAT(stopped, Catch::Contains("too many cuts") && Catch::Contains(dir + "/iso.csv") &&
                            Catch::Contains(dir + "/iso.checkpoint") && Catch::Contains("--resume"));
  REQUIRE(fs::exists(dir + "/iso.checkpoint/metadata.txt"));
  int rows = 0;
  {
    std::ifstream csv(dir + "/iso.csv");
    for (std::string line; std::getline(csv, line);) ++rows;
  }
  CHECK(rows > 3);  // header + the converged increments before the first cut
  CHECK(rows < int(ref.curve.size()));
  // another scene (one material constant differs) is refused, and the checkpoint stays
  CHECK_THROWS_WITH(run_scene_text(prm(scene + on + KV{{"Material/Cap lambda", "0.25"}}), true),
                    Catch::Contains("different scene"));
  CHECK(fs::exists(dir + "/iso.checkpoint/metadata.txt"));
  // the same scene with a larger Max cuts (not part of the scene's identity) goes on exactly as
  // the run that had it from the start
  const SceneResult resumed = run_scene_text(prm(scene + on + KV{{"Solver/Max cuts", "8"}}), true);
  REQUIRE(resumed.success);
  REQUIRE(resumed.curve.size() == ref.curve.size());
  for (size_t i = 0; i < ref.curve.size(); ++i) {
    const IncrementRecord &a = ref.curve[i], &b = resumed.curve[i];
    INFO("increment " << i + 1);
    CHECK(a.step == b.step);
    CHECK(a.phase == b.phase);
    CHECK(a.cuts == b.cuts);
    CHECK(a.newton_iterations == b.newton_iterations);
    CHECK(a.applied_pressure == b.applied_pressure);  // exact: the same numbers, bit for bit
    CHECK(a.mean_density == b.mean_density);
    CHECK(a.volume == b.volume);
    CHECK(a.mean_p == b.mean_p);
  }
  CHECK(resumed.total_cuts == ref.total_cuts);
  CHECK(resumed.total_newton_iterations == ref.total_newton_iterations);
  CHECK(resumed.final_field.size() == ref.final_field.size());
  CHECK(resumed.final_field.back().density == ref.final_field.back().density);
  CHECK(resumed.max_load_field.back().p == ref.max_load_field.back().p);
  // a completed run removes its checkpoint; --resume without one is an error
  CHECK_FALSE(fs::exists(dir + "/iso.checkpoint"));
  CHECK_THROWS_WITH(run_scene_text(prm(scene + on), true), Catch::Contains("no checkpoint to resume"));
}
