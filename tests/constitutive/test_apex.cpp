// The apex steepness of the yield surface (yield.apex_steepness): the shape phi(x; k) that
// replaces Eq. (14)'s 1 - x, the level ratio on that family, and a material that uses it.
#include <catch2/catch.hpp>
#include <cmath>

#include "nanopress/constitutive/calibration_formulas.hpp"
#include "nanopress/constitutive/curve_compare.hpp"
#include "nanopress/constitutive/point_driver.hpp"
#include "nanopress/constitutive/stress_tests.hpp"
#include "nanopress/constitutive/yield_surface.hpp"
#include "test_helpers_material.hpp"

using namespace nanopress::constitutive;

namespace {

/// The paper model with a cap at low density: k = 30 at rho_plast = 0.35, 0.5 at 0.58.
ModelParameters steep_model() {
  ModelParameters m = testing::paper_model();
  m.yield.has_apex_steepness = true;
  const double k_lo = std::log(30.0), k_hi = std::log(0.5), r_lo = 0.35, r_hi = 0.58;
  m.yield.ln_apex_steepness.c1 = (k_hi - k_lo) / (r_hi - r_lo);
  m.yield.ln_apex_steepness.c0 = k_lo - m.yield.ln_apex_steepness.c1 * r_lo;
  return m;
}

double E(double z) { return z == 0.0 ? 1.0 : std::expm1(z) / z; }

}  // namespace

TEST_CASE("apex shape: k = 0 is Eq. (14), tau1 p_a at p = 0, p_a at the apex, the slope there", "[apex]") {
  const double pa = 2.0, t1 = 0.3, t2 = 0.4;
  for (double x : {-0.5, 0.0, 0.3, 0.9, 0.999})
    CHECK(calibration::yield_tau_GPa(x * pa, pa, t1, t2, 0.0) == Approx(pa * (t1 + t2 * x) * std::sqrt(1 - x)).epsilon(1e-15));
  for (double k : {1e-7, 0.5, 5.0, 30.0, 200.0}) {
    INFO("k = " << k);
    CHECK(calibration::yield_tau_GPa(0.0, pa, t1, t2, k) == Approx(t1 * pa).epsilon(1e-13));
    CHECK(calibration::yield_tau_GPa(pa, pa, t1, t2, k) == 0.0);
    // closed form phi = (1 - x) E(k (x - 1)) / E(-k) at a few points, against std::expm1
    for (double x : {-1.0, 0.2, 0.7, 0.95, 0.9999}) {
      const double phi = (1 - x) * E(k * (x - 1)) / E(-k);
      CHECK(calibration::yield_shape_sqrt(x, k) == Approx(std::sqrt(phi)).epsilon(1e-11));
    }
  }
  // k -> 0 joins Eq. (14) continuously
  CHECK(calibration::yield_shape_sqrt(0.6, 1e-9) == Approx(std::sqrt(0.4)).epsilon(1e-9));
  // a cap: at k = 20 the shape at x = 0.9 is sqrt(0.1 E(-2) / E(-20)) = 0.93 of its value at p = 0
  CHECK(calibration::yield_shape_sqrt(0.9, 20.0) == Approx(0.9300).margin(5e-4));
}

TEST_CASE("apex shape: the normal is normal to the surface, f is C1 through the apex", "[apex]") {
  const ModelParameters m = steep_model();
  const YieldSurface ys(m);
  for (double rp : {0.35, 0.45, 0.55}) {
    const YieldPoint y = ys.at(rp);
    INFO("rho_plast = " << rp << ", k = " << y.k);
    REQUIRE(y.k > 0.4);
    for (double x : {-0.3, 0.2, 0.6, 0.9, 0.97}) {
      INFO("x = " << x);
      const double p = x * y.p_a, h = 1e-6 * y.p_a;
      const double tau = ys.tau_on_surface(p, rp);
      CHECK(std::fabs(YieldSurface::f(p, tau, y)) < 1e-12);
      const double dtau = (ys.tau_on_surface(p + h, rp) - ys.tau_on_surface(p - h, rp)) / (2 * h);
      const auto n = calibration::yield_normal(p, tau, y.p_a, y.tau1, y.tau2, y.k);
      // the tangent (1, dtau/dp) of the surface is orthogonal to its normal
      CHECK(std::fabs(n[0] + n[1] * dtau) / std::hypot(1.0, dtau) < 1e-6);
    }
    // through the apex along the axis: one-sided slopes of f agree (the continuation beyond it)
    const double h = 1e-5;
    const double f0 = YieldSurface::f(y.p_a, 0.0, y);
    const double right = (YieldSurface::f(y.p_a * (1 + h), 0.0, y) - f0) / h;
    const double left = (f0 - YieldSurface::f(y.p_a * (1 - h), 0.0, y)) / h;
    const double g = y.tau1 + y.tau2;
    CHECK(f0 == Approx(0.0).margin(1e-15));
    CHECK(right == Approx(g * g * y.k / -std::expm1(-y.k)).epsilon(1e-3));
    CHECK(left == Approx(right).epsilon(1e-3));
  }
}

TEST_CASE("the surface's shape linearised (the secant start's): f and its partials against central differences",
          "[apex][start]") {
  // f at (x, q) = (p, tau) / p_a is p_a-free, so f(x p_a(rho), q p_a(rho); rho) varies in rho only
  // through the shape: tau1, tau2 and k
  for (const bool steep : {true, false}) {
    const ModelParameters m = steep ? steep_model() : testing::paper_model();
    const YieldSurface ys(m);
    const double rho_lo = m.yield.rho_plast_min, rho_hi = m.yield.rho_plast_max;
    auto f_at = [&](double x, double q, double rho) {
      const YieldPoint y = ys.at(rho);
      return YieldSurface::f(x * y.p_a, q * y.p_a, y);
    };
    // inside the valid range (the cap, near the apex, beyond it, the shear side) and outside it
    for (double rho : {0.5 * (rho_lo + rho_hi), rho_lo + 0.01, rho_lo - 0.02, rho_hi + 0.02}) {
      const YieldPoint y = ys.at(rho);
      for (const double x : {0.3, 0.8, 0.999, 1.02, -0.1}) {
        for (const double q : {0.0, 0.05, 0.2}) {
          INFO("steep " << steep << ", rho_plast " << rho << ", x " << x << ", q " << q);
          const YieldSurface::ShapeLinearisation L = ys.linearise_shape(x, q, rho, y);
          const double hx = 1e-6, hr = 1e-6;
          CHECK(L.f == Approx(f_at(x, q, rho)).margin(1e-14));
          CHECK(L.f_x == Approx((f_at(x + hx, q, rho) - f_at(x - hx, q, rho)) / (2 * hx)).epsilon(1e-6).margin(1e-9));
          CHECK(L.f_q == Approx((f_at(x, q + hx, rho) - f_at(x, q - hx, rho)) / (2 * hx)).epsilon(1e-6).margin(1e-9));
          const double fd_r = (f_at(x, q, rho + hr) - f_at(x, q, rho - hr)) / (2 * hr);
          CHECK(L.f_rho == Approx(fd_r).epsilon(1e-5).margin(1e-8));
          if (!ys.in_valid_range(rho)) CHECK(L.f_rho == 0.0);  // the shape is held there
        }
      }
    }
  }
}

TEST_CASE("level ratio on the steep family: 1 on the surface, self-similar, continuous through p = 0", "[apex][unloading]") {
  const YieldSurface ys(steep_model());
  for (double rp : {0.35, 0.45, 0.55}) {
    REQUIRE(ys.at(rp).k > 0.4);
    testing::check_level_ratio(ys, rp);
  }
}

TEST_CASE("steep apex: 1:1 is untouched, a sheared path compacts later, tangent exact, fuzz clean", "[apex][tangent][fuzz]") {
  const NanopowderMaterial paper(testing::paper_model()), steep(steep_model());
  // the apex itself does not move: uniform compression gives the same curve
  const MaterialState a = testing::process_state(paper, 1, 1, 1.0), b = testing::process_state(steep, 1, 1, 1.0);
  CHECK(b.density == Approx(a.density).epsilon(1e-12));
  // "0:0" at low pressure: with the cap the sheared state needs nearly p_a, so it is less dense
  const MaterialState c = testing::process_state(paper, 0, 0, 0.05), d = testing::process_state(steep, 0, 0, 0.05);
  CHECK(d.density < c.density - 0.01);
  testing::check_tangent_and_fuzz_both_rules(steep_model(), 300, 11, 200, 5000, 41);
}

TEST_CASE("steep apex, secant rule: a soft state returns to the root that smaller increments lead to", "[apex][robustness]") {
  // A state of the tangent check's sample set (seed 11): p = 0.0083 GPa on the dilatant side of a
  // cap with k = 17. This increment has several roots. From the elastic trial, with the apex's
  // tangent continuation, the Newton found tau = 0.0055 (omega 0.30), next to a fold: the central
  // differences of the stress were 15 % apart on the two sides at h = 1e-7. The same increment
  // in 2 ... 256 substeps stays on the root with omega = 0 (tau = 0.0091 ... 0.0097); the return
  // starts from the old stress so that it lands there (tau = 0.0088).
  UpdateOptions o;
  o.flow_direction = FlowDirection::secant;
  const NanopowderMaterial mat(steep_model(), o);
  MaterialState s;
  s.stress << -0.0026021808266878596, -0.00073176418517625311, -0.0037550390041908976, -0.00073176418517625311,
      -0.0077080986177356812, -0.00026293232125241265, -0.0037550390041908976, -0.00026293232125241276,
      -0.014731354378593818;
  s.stress = 0.5 * (s.stress + s.stress.transpose()).eval();
  s.density = 0.38013356884778704;
  s.density_plast = 0.37971851820435554;
  s.path_dp = 0.70546064093057592;
  s.path_dtau = 0.70874909812840048;
  Vector6 de;
  de << -0.0011896089849186796, -0.00038729662621398862, -0.00090887018560598489, -0.00036855691397114261,
      0.00021436521301381972, 1.9160563296889171e-05;
  auto tau_of = [](const MaterialState& m) { return deviator(to_mandel(m.stress)).norm(); };
  MaterialState one, a = s, b;
  Matrix6 D;
  const UpdateResult r = mat.update(s, de, one, &D);
  REQUIRE(r.success);
  REQUIRE(r.plastic);
  for (int k = 0; k < 256; ++k) {
    REQUIRE(mat.update(a, Vector6(de / 256.0), b, nullptr).success);
    a = b;
  }
  INFO("one step: tau " << tau_of(one) << ", omega " << r.omega << "; 256 substeps: tau " << tau_of(a));
  CHECK(r.omega == 0.0);
  CHECK(std::fabs(tau_of(one) - tau_of(a)) < 0.15 * tau_of(a));  // 0.095 (the root near the fold: 0.43)
  // and away from the fold the tangent is the derivative
  const Matrix6 F = testing::fd_tangent(mat, s, de, 1e-7);
  CHECK((D - F).norm() < 1e-4 * D.norm());
}

TEST_CASE("apex_steepness in a model file: read, written back, out of range refused by key", "[apex][model]") {
  const std::string base = R"({"format": "nanopress-model", "version": 1,
    "elastic": {"law": "K_rho_eq15", "k1_GPa": 10.987, "k2_GPa": 0.638, "k3": 5.744},
    "yield": {"p_a_table": {"rho_plast": [0.3, 0.6], "p_a_GPa": [0.01, 2.0]},
              "tau1": {"c0": 2.4, "c1": -3.62}, "tau2": {"c0": 0.51, "c1": -0.42},
              "rho_plast_range": [0.35, 0.58], "apex_steepness": {"ln_k": {"c0": LNK0, "c1": -20.0}}},
    "flow": {"omega1": 0.9, "omega2": 1.0}})";
  auto with = [&](const std::string& c0) {
    std::string s = base;
    s.replace(s.find("LNK0"), 4, c0);
    return s;
  };
  const ModelParameters m = parse_model_json(with("10.0"), "steep.json");
  CHECK(m.yield.has_apex_steepness);
  CHECK(m.yield.apex_steepness(0.4) == Approx(std::exp(10.0 - 8.0)).epsilon(1e-14));
  // k(0.35) = exp(12 - 7) = 148 is allowed, exp(13 - 7) = 403 is not
  CHECK_NOTHROW(parse_model_json(with("12.0"), "steep.json"));
  try {
    parse_model_json(with("13.0"), "steep.json");
    FAIL("accepted k = 403");
  } catch (const std::invalid_argument& e) {
    const std::string w = e.what();
    CHECK(w.find("steep.json") != std::string::npos);
    CHECK(w.find("yield.apex_steepness.ln_k") != std::string::npos);
    CHECK(w.find("200") != std::string::npos);
  }
}

TEST_CASE("the calibrated model against data/dem: the cap brings sheared loading at 0.1 GPa to the DEM", "[apex][calibrated]") {
  // point driver, step 0.001, loading density at p_z = 0.1 and 1 GPa, model - DEM. Measured with
  // the apex steepness (2026-12-17): "0;0" +0.0126 / -0.0009, "0;0.5" +0.0035 / +0.0005,
  // "0.196;0.196" +0.0045 / +0.0003; the same model without it +0.027, +0.016, +0.018 at 0.1 GPa.
  const std::string src = NANOPRESS_SOURCE_DIR;
  ModelParameters with = read_model_file(src + "/data/models/calibrated.json");
  REQUIRE(with.yield.has_apex_steepness);
  ModelParameters without = with;
  without.yield.has_apex_steepness = false;
  auto errors = [&](const ModelParameters& m, const std::string& process) {
    const CurveTable dem = read_curve_csv(src + "/data/dem/" + process + ".csv");
    PointSettings s = settings_from_curve(dem);
    s.strain_step = 0.001;
    const CurveComparison c = compare_curves(dem, run_point(NanopowderMaterial(m), s));
    double at01 = std::nan(""), at1 = std::nan("");
    for (const auto& [pz, e] : c.density_error_at_pz) {
      if (pz == 0.1) at01 = e;
      if (pz == 1.0) at1 = e;
    }
    return std::pair{at01, at1};
  };
  const std::pair<std::string, double> cases[] = {{"kx0_ky0", 0.016}, {"kx0_ky0.5", 0.006}, {"kx0.196152_ky0.196152", 0.007}};
  for (const auto& [process, bound] : cases) {
    INFO(process);
    const auto [e01, e1] = errors(with, process);
    CHECK(std::fabs(e01) < bound);
    CHECK(std::fabs(e1) < 0.002);
    const auto [f01, f1] = errors(without, process);
    CHECK(f01 > e01 + 0.01);  // Eq. (14) alone compacts the sheared paths too early
    (void)f1;
  }
}

TEST_CASE("forward unloading level: a reversed deviator does not hold the softening up, 1:1 and loading unchanged",
          "[calibrated][unloading]") {
  // data/models/calibrated.json has elastic.unloading.level = "forward" (session 8). The same
  // model with "stress" springs back less on "0;0" (unloaded 0.6244 against 0.6233 measured with
  // the point driver at step 0.0005) and identically on "1:1", whose deviator is zero.
  const std::string src = NANOPRESS_SOURCE_DIR;
  const ModelParameters forward = read_model_file(src + "/data/models/calibrated.json");
  REQUIRE(forward.elastic.unload_level == ElasticParameters::UnloadLevel::forward);
  ModelParameters stress = forward;
  stress.elastic.unload_level = ElasticParameters::UnloadLevel::stress;
  auto run = [&](const ModelParameters& m, double kx, double ky) {
    PointSettings s;
    s.process = PointProcess{kx, ky};
    s.p_max = 3.0;
    s.strain_step = 0.001;
    return run_point(NanopowderMaterial(m), s);
  };
  const auto f00 = run(forward, 0, 0), s00 = run(stress, 0, 0);
  // loading: the same states (s = 1 on the forward surface either way)
  std::size_t last_load = 0;
  while (last_load + 1 < f00.size() && f00[last_load + 1].phase == 0) ++last_load;
  REQUIRE(s00.size() > last_load);
  CHECK(f00[last_load].density == Approx(s00[last_load].density).epsilon(1e-12));
  CHECK(f00[last_load].p_x == Approx(s00[last_load].p_x).epsilon(1e-9));
  // unloading: the forward level springs back further
  CHECK(f00.back().density < s00.back().density - 0.0005);
  const auto f11 = run(forward, 1, 1), s11 = run(stress, 1, 1);
  REQUIRE(f11.size() == s11.size());
  CHECK(f11.back().density == Approx(s11.back().density).epsilon(1e-12));
}

TEST_CASE("the secant start on the linearised new surface: a sheared compaction's next step in two iterations",
          "[apex][start]") {
  // data/models/calibrated_secant.json along 0:0 and 0:-0.3 at p_z 0.2 ... 2 GPa, the next
  // increment of the same path cold (no ReturnStart), as `bench material` times it: the start
  // that held x = p / p_a took 3 Newton iterations on these states (p 4e-4 ... 1.5e-3 above the
  // root), the linearised one takes 2, to the same root
  UpdateOptions o;
  o.flow_direction = FlowDirection::secant;
  const NanopowderMaterial mat(read_model_file(std::string(NANOPRESS_SOURCE_DIR) + "/data/models/calibrated_secant.json"), o);
  for (const double ky : {0.0, -0.3}) {
    Vector6 de = Vector6::Zero();
    de << 0.0, ky, 1.0, 0.0, 0.0, 0.0;
    de *= -0.001;
    MaterialState s = mat.initial_state(0.32), next;
    for (const double pz : {0.2, 0.5, 1.0, 2.0}) {
      while (-s.stress(2, 2) < pz) {
        REQUIRE(mat.update(s, de, next, nullptr).success);
        s = next;
      }
      INFO("0:" << ky << " at p_z = " << -s.stress(2, 2) << " GPa");
      Matrix6 D;
      const UpdateResult r = mat.update(s, de, next, &D);
      REQUIRE(r.success);
      CHECK(r.plastic);
      CHECK(r.iterations <= 2);
      CHECK(std::fabs(mat.yield_function(next, s)) < 1e-10);
    }
  }
}
