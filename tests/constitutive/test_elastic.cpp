// Elastic part: K(rho) of Eq. (12) against hand-computed values, the Eq. (15) split
// (nu = 0: a uniaxial strain gives no lateral stress), and the exact volumetric integral.
#include <catch2/catch.hpp>
#include <cmath>

#include "nanopress/constitutive/elasticity.hpp"
#include "test_helpers_material.hpp"

using namespace nanopress::constitutive;

TEST_CASE("K(rho) of Eq. (12) with the paper's coefficients", "[elastic]") {
  const ElasticParameters e = testing::paper_model().elastic;
  // 10.987 rho + 0.638 rho exp(5.744 rho), by hand (python)
  CHECK(bulk_modulus_GPa(e, 0.5) == Approx(11.130972483282576).epsilon(1e-14));
  CHECK(bulk_modulus_GPa(e, 0.6) == Approx(18.607218159583603).epsilon(1e-14));
  CHECK(bulk_modulus_GPa(e, 0.7) == Approx(32.58692271581633).epsilon(1e-14));
  const double h = 1e-6;
  CHECK(bulk_modulus_slope_GPa(e, 0.6) ==
        Approx((bulk_modulus_GPa(e, 0.6 + h) - bulk_modulus_GPa(e, 0.6 - h)) / (2 * h)).epsilon(1e-8));
}

TEST_CASE("mean modulus of an increment: small and large steps agree, derivative is right", "[elastic]") {
  const ElasticParameters e = testing::paper_model().elastic;
  for (double x : {1e-8, 1e-4, 9.99e-4, 1.001e-3, 0.05, -0.05}) {
    const double r0 = 0.6, r1 = r0 * std::exp(x);
    const IncrementModuli m = increment_moduli(e, r0, r1);
    // the closed form cancels for tiny x: compare at the accuracy it has there
    CHECK(m.K_GPa * x == Approx(elastic_pressure_rise_GPa(e, r0, r1)).epsilon(std::max(1e-11, 1e-15 / std::fabs(x))));
    const double h = 1e-7 * r1;
    const double fd = (increment_moduli(e, r0, r1 + h).K_GPa - increment_moduli(e, r0, r1 - h).K_GPa) / (2 * h);
    CHECK(m.dK_drho_new == Approx(fd).epsilon(1e-5));
    CHECK(m.G2_GPa == Approx(3 * m.K_GPa));
  }
}

TEST_CASE("a small uniaxial elastic strain gives d sigma_zz = 3K d eps_zz and no lateral stress", "[elastic]") {
  const NanopowderMaterial mat(testing::paper_model());
  const MaterialState s = mat.initial_state(0.5);  // rho_plast = 0.5: p_a ~ 0.16 GPa, far away
  MaterialState n;
  const double de = -1e-6;
  const UpdateResult r = mat.update(s, testing::diagonal_increment(0, 0, de), n, nullptr);
  REQUIRE(r.success);
  CHECK_FALSE(r.plastic);
  CHECK(n.stress(2, 2) == Approx(3 * 11.130972483282576 * de).epsilon(3e-6));  // K over the step
  CHECK(std::fabs(n.stress(0, 0)) < 1e-15);
  CHECK(std::fabs(n.stress(1, 1)) < 1e-15);
  CHECK(n.density == Approx(0.5 * std::exp(1e-6)).epsilon(1e-15));
  CHECK(n.density_plast == 0.5);
}

TEST_CASE("elastic uniform compression integrates Eq. (9) exactly however the path is cut", "[elastic]") {
  const NanopowderMaterial mat(testing::paper_model());
  const ElasticParameters e = testing::paper_model().elastic;
  const MaterialState s0 = mat.initial_state(0.5);
  const double total = -0.009;  // tr d eps: p rises to ~0.1 GPa < p_a(0.5)
  for (int n : {1, 3, 17, 100}) {
    MaterialState s = s0, next;
    for (int k = 0; k < n; ++k) {
      REQUIRE(mat.update(s, testing::diagonal_increment(1, 1, 1, total / 3 / n), next, nullptr).success);
      s = next;
    }
    CHECK_FALSE(mat.yield_function(s) > 0);
    CHECK(pressure(s.stress) == Approx(elastic_pressure_rise_GPa(e, 0.5, 0.5 * std::exp(-total))).epsilon(1e-12));
  }
}

TEST_CASE("the nu(rho) alternative gives the Hooke lateral ratio nu/(1-nu)", "[elastic]") {
  ModelParameters m = testing::paper_model();
  m.elastic.law = ElasticLaw::nu_rho;
  m.elastic.nu0 = 0.25;
  m.elastic.nu1 = 0.0;
  const NanopowderMaterial mat(m);
  MaterialState n;
  REQUIRE(mat.update(mat.initial_state(0.5), testing::diagonal_increment(0, 0, -1e-6), n, nullptr).success);
  CHECK(n.stress(0, 0) / n.stress(2, 2) == Approx(0.25 / 0.75).epsilon(1e-6));
}
