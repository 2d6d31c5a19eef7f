// The plastic return: yield condition, the "1;1" curve it was calibrated on, the awkward
// places (apex, tau -> 0, reversal, unloading, tension), rotation invariance.
#include <catch2/catch.hpp>
#include <cmath>

#include "nanopress/constitutive/elasticity.hpp"
#include "test_helpers_material.hpp"

using namespace nanopress::constitutive;

TEST_CASE("uniform compression follows the apex: p = p_a(rho_plast) with Eq. (13)'s split", "[return]") {
  const ModelParameters& m = testing::paper_model();
  const NanopowderMaterial mat(m);
  MaterialState s = mat.initial_state(0.30), n;
  double drho_ela = 0.0;  // Eq. (13) integrated along the model's own curve
  for (int k = 0; k < 900 && pressure(s.stress) < 3.0; ++k) {
    const UpdateResult r = mat.update(s, testing::diagonal_increment(1, 1, 1, -0.0005), n, nullptr);
    REQUIRE(r.success);
    drho_ela += n.density / bulk_modulus_GPa(m.elastic, n.density) * (pressure(n.stress) - pressure(s.stress));
    s = n;
    if (r.plastic) {
      CHECK(tau_norm(s.stress) < 1e-12);
      CHECK(pressure(s.stress) == Approx(mat.surface().at(s.density_plast).p_a).epsilon(1e-9));
      CHECK(r.omega == Approx(0.9));  // tau_p = 0 on this path
    }
  }
  REQUIRE(pressure(s.stress) > 2.9);
  // the table point: rho_plast(p) of the DEM curve is what the model returns
  CHECK(s.density - drho_ela == Approx(s.density_plast).margin(2e-4));
}

TEST_CASE("after every plastic return the state is on the surface and lambda >= 0", "[return]") {
  const NanopowderMaterial mat(testing::paper_model());
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int plastic = 0;
  for (int k = 0; k < 200; ++k) {
    const MaterialState s = testing::loaded_state(mat, rng, 0.02 + 3.0 * std::fabs(u(rng)));
    Vector6 de;
    for (int i = 0; i < 6; ++i) de[i] = 2e-3 * u(rng);
    de.head<3>().array() -= 2e-3;  // mostly compressive
    MaterialState n;
    const UpdateResult r = mat.update(s, de, n, nullptr);
    REQUIRE(r.success);
    if (r.plastic) {
      ++plastic;
      CHECK(std::fabs(mat.yield_function(n)) < 1e-9);
      CHECK(r.lambda >= 0.0);
    }
  }
  CHECK(plastic > 100);
}

TEST_CASE("isotropic trial at the apex: tau stays exactly 0 and the tangent is finite", "[return]") {
  const NanopowderMaterial mat(testing::paper_model());
  MaterialState s = mat.initial_state(0.45, 0.0), n;
  // bring it onto the apex
  for (int k = 0; k < 200; ++k) {
    mat.update(s, testing::diagonal_increment(1, 1, 1, -0.001), n, nullptr);
    s = n;
  }
  Matrix6 D;
  const UpdateResult r = mat.update(s, testing::diagonal_increment(1, 1, 1, -0.001), n, &D);
  REQUIRE(r.success);
  REQUIRE(r.plastic);
  CHECK(tau_norm(n.stress) == 0.0);
  CHECK(D.allFinite());
  // the tangent at tau = 0 against finite differences (a deviatoric perturbation included)
  const Matrix6 Dfd = testing::fd_tangent(mat, s, testing::diagonal_increment(1, 1, 1, -0.001), 1e-8);
  CHECK((D - Dfd).norm() / D.norm() < 1e-5);
}

TEST_CASE("unloading inside the surface is elastic, reloading yields again near the old state", "[return]") {
  const NanopowderMaterial mat(testing::paper_model());
  const MaterialState loaded = testing::process_state(mat, 0.0, 0.0, 1.0);
  MaterialState s = loaded, n;
  const Vector6 de = testing::diagonal_increment(0, 0, 1, 2e-4);  // stretch back along z
  for (int k = 0; k < 10; ++k) {
    const UpdateResult r = mat.update(s, de, n, nullptr);
    REQUIRE(r.success);
    CHECK_FALSE(r.plastic);
    CHECK(n.density_plast == loaded.density_plast);
    s = n;
  }
  for (int k = 0; k < 10; ++k) {  // reversal: back to the same strain, elastically
    const UpdateResult r = mat.update(s, Vector6(-de), n, nullptr);
    REQUIRE(r.success);
    s = n;
  }
  CHECK((to_mandel(s.stress) - to_mandel(loaded.stress)).norm() < 2e-3 * to_mandel(loaded.stress).norm());
}

TEST_CASE("tension beyond the cut-off holds p at p_cut and keeps rho_plast", "[return]") {
  const NanopowderMaterial mat(testing::paper_model());
  const MaterialState loaded = testing::process_state(mat, 0.5, 1.0, 0.5);
  MaterialState s = loaded, n;
  const YieldPoint y = mat.surface().at(loaded.density_plast);
  bool cut = false;
  for (int k = 0; k < 400 && !cut; ++k) {
    const UpdateResult r = mat.update(s, testing::diagonal_increment(1, 1, 1, 1e-3), n, nullptr);
    REQUIRE(r.success);
    cut = r.tension_cutoff;
    s = n;
  }
  REQUIRE(cut);
  CHECK(pressure(s.stress) == Approx(y.p_cut).epsilon(1e-12));
  CHECK(y.p_cut < 0.0);
  CHECK(s.density_plast == loaded.density_plast);
  CHECK(mat.yield_function(s) <= 1e-12);
}

TEST_CASE("rotating the principal axes rotates the answer (isotropy)", "[return]") {
  const NanopowderMaterial mat(testing::paper_model());
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < 30; ++k) {
    const MaterialState s = testing::loaded_state(mat, rng, 0.05 + 2.0 * std::fabs(u(rng)));
    Eigen::Matrix3d de;
    de << u(rng), u(rng), u(rng), 0, u(rng), u(rng), 0, 0, u(rng);
    de = 1e-3 * (de + de.transpose()).eval();
    de.diagonal().array() -= 2e-3;
    const Eigen::Matrix3d Q = testing::random_rotation(rng);
    MaterialState sr = s, n, nr;
    sr.stress = Q * s.stress * Q.transpose();
    Matrix6 D, Dr;
    REQUIRE(mat.update(s, de, n, &D).success);
    REQUIRE(mat.update(sr, Eigen::Matrix3d(Q * de * Q.transpose()), nr, &Dr).success);
    CHECK((nr.stress - Q * n.stress * Q.transpose()).norm() < 1e-11 * (1 + n.stress.norm()));
    CHECK(nr.density_plast == Approx(n.density_plast).epsilon(1e-13));
  }
}

TEST_CASE("a non-finite increment is reported, not thrown", "[return]") {
  const NanopowderMaterial mat(testing::paper_model());
  MaterialState n;
  const UpdateResult r = mat.update(mat.initial_state(0.4), testing::diagonal_increment(0, 0, NAN), n, nullptr);
  CHECK_FALSE(r.success);
  CHECK(std::string(r.reason) == "non-finite strain increment");
}
