// Tests of the pressing solver (fem/): analytic elasticity, homogeneous paths against a direct
// integration of the same material, mass and force balance, friction patterns, convergence,
// increment cutting.
#include <catch2/catch.hpp>
#include <cmath>
#include <map>
#include <string>
#include <vector>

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
  return {{"Scene/Write vtu", "false"}, {"Scene/Write csv", "false"}, {"Solver/Log", "false"},
          {"Solver/Verbosity", "0"}, {"Scene/Output directory", "fem_test_output"}};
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

/// Direct integration of a material along a diagonal strain path (the point driver of fem/).
struct PointCurve {
  std::vector<double> p_x, p_y, p_z, density;
};
PointCurve integrate(const Material& m, double rho0, const std::vector<std::array<double, 3>>& incs) {
  MaterialState s = m.initial_state(rho0), n;
  PointCurve c;
  for (const auto& e : incs) {
    dealii::SymmetricTensor<2, 3> d;
    for (unsigned k = 0; k < 3; ++k) d[k][k] = e[k];
    REQUIRE(m.update(s, d, n, nullptr).ok);
    s = n;
    c.p_x.push_back(-s.stress[0][0]);
    c.p_y.push_back(-s.stress[1][1]);
    c.p_z.push_back(-s.stress[2][2]);
    c.density.push_back(s.density);
  }
  return c;
}

}  // namespace

TEST_CASE("elastic uniaxial-strain die compression matches the analytic stresses", "[fem][die]") {
  const double K = 3, G = 2, x = 0.01;
  const SceneResult r = run_scene_text(prm(quiet() + elastic(K, G) + KV{
      {"Scene/Type", "die"}, {"Loading/Control", "displacement"}, {"Loading/Target displacement", "0.0099"},
      {"Loading/Strain increment", std::to_string(x)}, {"Loading/Unload", "true"}, {"Loading/Eject", "true"},
      {"Mesh/Refinement", "0"}, {"Mesh/Cells radial", "2"}, {"Mesh/Cells axial", "2"}}));
  REQUIRE(r.success);
  const IncrementRecord& a = r.curve.front();
  REQUIRE(a.phase == "load");
  // one increment: eps_zz = -d / H (start configuration, first increment)
  const double eps = a.top_displacement / 1.0;
  const double M = K + 4.0 / 3.0 * G, lambda = K - 2.0 / 3.0 * G;
  CHECK_THAT(a.punch_pressure, WithinRel(M * eps, 2e-5));
  CHECK_THAT(a.bottom_force, WithinRel(a.top_force, 1e-9));  // frictionless: no wall shear
  const double wall_pressure = a.wall_force_r / (2 * M_PI * 0.5 * (1.0 - eps));
  CHECK_THAT(wall_pressure, WithinRel(lambda * eps, 2e-4));
  CHECK_THAT(a.max_density, WithinRel(a.min_density, 1e-9));   // homogeneous
  CHECK_THAT(a.mean_density, WithinRel(0.24 * std::exp(eps), 1e-9));
  // unloaded and ejected elastic part: back to the initial state
  const IncrementRecord& z = r.curve.back();
  CHECK(z.phase == "eject");
  CHECK(std::abs(z.top_force) < 1e-6);
  CHECK_THAT(z.mean_density, WithinRel(0.24, 1e-5));
  CHECK_THAT(z.height, WithinRel(1.0, 1e-5));
}
