// Softening of the elastic moduli inside the yield surface (elastic.unloading): the level ratio
// s it is a function of, its effect on an elastic step, and the tangent and stability of a
// material that uses it.
#include <catch2/catch.hpp>
#include <cmath>

#include "nanopress/constitutive/elasticity.hpp"
#include "nanopress/constitutive/point_driver.hpp"
#include "nanopress/constitutive/stress_tests.hpp"
#include "nanopress/constitutive/yield_surface.hpp"
#include "test_helpers_material.hpp"

using namespace nanopress::constitutive;

namespace {

ModelParameters softened_model(double g0 = 0.3, double m = 0.45) { return testing::paper_model_with(g0, m); }

}  // namespace

TEST_CASE("level ratio: p / p_a on the axis, 1 on Eq. (14), continuous through p = 0, self-similar", "[unloading]") {
  const YieldSurface ys(testing::paper_model());
  for (double rp : {0.45, 0.55, 0.6}) testing::check_level_ratio(ys, rp);
}

TEST_CASE("softening factor: g0 at zero stress, 1 on the surface, g0 = 1 switches it off", "[unloading]") {
  ElasticParameters e;
  CHECK_FALSE(e.unload_softening());
  CHECK(unloading_factor(e, 0.0) == 1.0);
  e.unload_g0 = 0.25;
  e.unload_m = 0.5;
  CHECK(unloading_factor(e, 0.0) == Approx(0.25));
  CHECK(unloading_factor(e, 1.0) == Approx(1.0));
  CHECK(unloading_factor(e, 0.36) == Approx(0.25 + 0.75 * 0.6));
  CHECK(unloading_factor(e, 2.0) == Approx(1.0));  // s is clamped
}

TEST_CASE("an elastic step inside the surface is softer by g(s), loading from the surface is not", "[unloading]") {
  const ModelParameters soft = softened_model(0.3, 0.45);
  const NanopowderMaterial stiff_mat(testing::paper_model()), soft_mat(soft);
  // a 1:1 state on the surface, then unloaded elastically to half its pressure with the probe moduli
  const MaterialState loaded = testing::process_state(stiff_mat, 1, 1, 2.0);
  const double pa = -loaded.stress.trace() / 3.0;
  MaterialState half = loaded, next;
  for (int k = 0; k < 10000 && -half.stress.trace() / 3.0 > 0.5 * pa; ++k) {
    stiff_mat.update(half, testing::diagonal_increment(1, 1, 1, 1e-5), next, nullptr);
    half = next;
  }
  const double p_half = -half.stress.trace() / 3.0;
  const double s = p_half / pa;
  REQUIRE(s == Approx(0.5).margin(0.01));
  const Vector6 de = testing::diagonal_increment(1, 1, 1, 1e-6);  // a small volumetric opening
  MaterialState a, b;
  REQUIRE(stiff_mat.update(half, de, a, nullptr).success);
  REQUIRE(soft_mat.update(half, de, b, nullptr).success);
  const double dp_stiff = -a.stress.trace() / 3.0 - p_half, dp_soft = -b.stress.trace() / 3.0 - p_half;
  CHECK(dp_soft / dp_stiff == Approx(0.3 + 0.7 * std::pow(s, 0.45)).epsilon(1e-9));
  // from the surface itself (s = 1) both materials take the same step, loading or unloading
  for (double sign : {-1.0, 1.0}) {
    REQUIRE(stiff_mat.update(loaded, testing::diagonal_increment(1, 1, 1, sign * 1e-4), a, nullptr).success);
    REQUIRE(soft_mat.update(loaded, testing::diagonal_increment(1, 1, 1, sign * 1e-4), b, nullptr).success);
    CHECK((a.stress - b.stress).norm() <= 1e-12 * a.stress.norm());
  }
}

TEST_CASE("softened unloading: more springback, tangent exact, fuzz clean", "[unloading][tangent][fuzz]") {
  const NanopowderMaterial stiff_mat(testing::paper_model()), soft_mat(softened_model());
  // unloading 1:1 from 3 GPa to zero stress: the softened material recovers more density
  auto unloaded_density = [](const NanopowderMaterial& mat) {
    MaterialState s = testing::process_state(mat, 1, 1, 3.0), next;
    for (int k = 0; k < 20000 && -s.stress.trace() / 3.0 > 0.0; ++k) {
      mat.update(s, testing::diagonal_increment(1, 1, 1, 2e-4), next, nullptr);
      s = next;
    }
    return s.density;
  };
  CHECK(unloaded_density(soft_mat) < unloaded_density(stiff_mat) - 0.005);
  testing::check_tangent_and_fuzz_both_rules(softened_model(), 200, 3, 150, 5000, 40);
}

TEST_CASE("point driver: the unloading lands on p_z = 0, so the unloaded density converges in the step", "[unloading][point]") {
  const NanopowderMaterial mat(softened_model());
  auto unloaded = [&](double h, bool land, double* last_pz = nullptr) {
    PointSettings s;
    s.process.kappa_x = s.process.kappa_y = 1.0;
    s.p_max = 2.0;
    s.strain_step = h;
    s.land_on_ends = land;
    const std::vector<PointRow> rows = run_point(mat, s);
    if (last_pz) *last_pz = rows.back().p_z;
    return rows.back().density;
  };
  double pz_land = 0, pz_past = 0;
  const double a = unloaded(0.004, true, &pz_land), b = unloaded(0.002, true), c = unloaded(0.001, true);
  unloaded(0.004, false, &pz_past);
  CHECK(pz_land <= 0.0);
  CHECK(pz_past <= 0.0);
  CHECK(pz_land > 0.2 * pz_past);  // the landed end is much closer to 0
  // first order: the differences halve with the step (the overshoot of p_z = 0 made them erratic)
  INFO("unloaded density " << a << ", " << b << ", " << c);
  CHECK((a - b) * (b - c) > 0.0);
  CHECK(std::abs(a - b) / std::abs(b - c) == Approx(2.0).margin(0.6));
}

TEST_CASE("point driver: softened steps in substeps take the unloaded density to its limit in the substeps",
          "[unloading][point]") {
  // The material takes g at the start of an increment; near the end of an unloading g falls to g0
  // with slope m s^(m-1), so one increment per step leaves "1;1" too stiff: with the calibrated
  // model 0.6133 with 1 increment per step, 0.6121 with 16, 0.6120 with 64 (d_eps = 0.0005).
  const NanopowderMaterial mat(read_model_file(std::string(NANOPRESS_SOURCE_DIR) + "/tests/data/model_calibrated_ratio0188.json"));
  auto unloaded = [&](int substeps) {
    PointSettings s;
    s.process = PointProcess::parse("1:1");
    s.softening_substeps = substeps;
    const std::vector<PointRow> rows = run_point(mat, s);
    REQUIRE(rows.back().phase == 1);
    return rows.back().density;
  };
  const double one = unloaded(1), sixteen = unloaded(16), many = unloaded(64);
  INFO("unloaded density with 1 / 16 / 64 increments per softened step: " << one << " " << sixteen << " " << many);
  CHECK(one - many > 8e-4);  // the first-order error of one increment per step, too dense
  CHECK(std::fabs(sixteen - many) < 1.5e-4);
  CHECK(std::fabs(sixteen - many) < 0.2 * (one - many));
  PointSettings bad;
  bad.process = PointProcess::parse("1:1");
  bad.softening_substeps = 0;
  CHECK_THROWS_WITH(run_point(mat, bad), Catch::Contains("softening-substeps"));
}

TEST_CASE("elastic.unloading out of range is refused, read from a file or built in code", "[unloading][model]") {
  ModelParameters m = softened_model();
  REQUIRE_NOTHROW(m.validate());
  m.elastic.unload_g0 = 0.0;
  CHECK_THROWS_WITH(m.validate(), Catch::Contains("elastic.unloading.g0"));
  m = softened_model();
  m.elastic.unload_m = 0.0;
  CHECK_THROWS_WITH(m.validate(), Catch::Contains("elastic.unloading.m"));
  const std::string base = R"({"elastic": {"k1_GPa": 10, "k2_GPa": 0.6, "k3": 5.7, "unloading": {"g0": 1.5, "m": 0.3}},
    "yield": {"p_a_table": {"rho_plast": [0.4, 0.6], "p_a_GPa": [0.1, 2]}, "tau1": {"c0": 2.4, "c1": -3.62},
              "tau2": {"c0": 0.51, "c1": -0.42}, "rho_plast_range": [0.4, 0.6]},
    "flow": {"omega1": 0.9, "omega2": 1.0}})";
  CHECK_THROWS_WITH(parse_model_json(base, "m.json"), Catch::Contains("elastic.unloading.g0") && Catch::Contains("[0.01, 1]"));
}
