// Hardening by plastic shear (ModelParameters::ShearHardening, yield.shear_hardening): the law
// inside the return, its bound, the fit, the model file.
#include <catch2/catch.hpp>
#include <cmath>
#include <random>
#include <string>

#include "local_problem.hpp"
#include "nanopress/constitutive/calibration.hpp"
#include "nanopress/constitutive/point_driver.hpp"
#include "test_helpers_curves.hpp"
#include "test_helpers_material.hpp"

using namespace nanopress::constitutive;

namespace {

// data/models/calibrated.json of 93888aa with eta 0.08, recovery 0.12, fade [0.44, 0.60]
ModelParameters shear_model() {
  return read_model_file(std::string(NANOPRESS_SOURCE_DIR) + "/tests/data/model_shear_hardening.json");
}

ModelParameters without_shear(ModelParameters m) {
  m.shear = ShearHardening{};
  return m;
}

}  // namespace

TEST_CASE("shear hardening: 1:1 untouched, a sheared path compacts later, the offset saturates and fades out",
          "[shear]") {
  const ModelParameters m = shear_model();
  REQUIRE(m.shear.active());
  const NanopowderMaterial with(m), off(without_shear(m));
  // uniform compression has no plastic shear: the same curve to the last bits
  const MaterialState a = testing::process_state(with, 1, 1, 0.5), b = testing::process_state(off, 1, 1, 0.5);
  CHECK(a.density == b.density);
  CHECK(a.shear_offset == 0.0);
  // "0:0" at 0.05 GPa: the sheared compact's surface is a denser one's, so it is less dense
  const MaterialState c = testing::process_state(with, 0, 0, 0.05), d = testing::process_state(off, 0, 0, 0.05);
  INFO("0:0 at 0.05 GPa: rho " << c.density << " with, " << d.density << " without; offset " << c.shear_offset
                               << ", saturation " << m.shear.saturation());
  CHECK(c.density < d.density - 0.004);
  CHECK(c.shear_offset > 0.2 * m.shear.saturation());
  CHECK(c.shear_offset < m.shear.saturation());
  CHECK(c.shear_applied == Approx(c.shear_offset).epsilon(1e-12));  // below the fade: all of it
  CHECK(c.density_plast - c.shear_applied < d.density_plast);       // compaction's own rho_c
  // at 2 GPa rho_c is past the fade: no offset in rho_plast, and "0:0" ends where it does without
  const MaterialState e = testing::process_state(with, 0, 0, 2.0), f = testing::process_state(off, 0, 0, 2.0);
  CHECK(e.density_plast - e.shear_applied > m.shear.fade_end);
  CHECK(e.shear_applied == 0.0);
  CHECK(e.density == Approx(f.density).margin(0.002));
}

TEST_CASE("shear hardening: compaction never shrinks the surface, the offset stays below its saturation",
          "[shear]") {
  // d rho_plast / d rho_c >= floor where max(C / recovery, eta threshold) + 1.5 C / fade width <=
  // 1 - floor holds: over old offsets up to C, compactions across the fade and shears of any
  // size, with and without a threshold, for the floors 0.5 (files without the key), 0.2
  // (calibrate's) and 0.05 (the least allowed), rho_plast(rho_c) is increasing with slope >=
  // the floor and rho_plast(gamma) nondecreasing, delta in [0, C]
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double floors[3] = {0.5, 0.2, 0.05};
  double min_margin[3] = {10, 10, 10};  // the smallest slope above each floor
  for (int n = 0; n < 60000; ++n) {
    ShearHardening sh;
    const int which = (n / 4) % 3;
    sh.hardening_floor = floors[which];
    sh.eta = n % 2 ? 0.5 : 0.2;
    sh.threshold = n % 2 ? 0.0 : 2.0;  // eta threshold 0.4, the largest allowed
    sh.recovery_density = n % 4 < 2 ? 0.12 : 0.03;
    sh.fade_start = 0.44, sh.fade_end = 0.60;
    const double C = sh.saturation(), w = sh.fade_end - sh.fade_start;
    CHECK(std::max(C / sh.recovery_density, sh.eta * sh.threshold) + 1.5 * C / w <= 1.0 - sh.hardening_floor + 1e-12);
    detail::History h;
    const double rc_n = 0.3 + 0.35 * u(rng);
    h.shear_delta = C * u(rng);
    double F, dF;
    sh.fade(rc_n, F, dF);
    h.shear_applied = h.shear_delta * F;
    h.rho_plast_n = rc_n + h.shear_applied;
    const double gain = 0.2 * u(rng), gamma = std::pow(10.0, -6.0 + 6.0 * u(rng)), d = 1e-6;
    const detail::ShearOffset s0 = detail::shear_offset(sh, h, rc_n + gain, gamma);
    const detail::ShearOffset s1 = detail::shear_offset(sh, h, rc_n + gain + d, gamma);
    const double dg = 1e-6 * std::max(gamma, 1e-2);  // < gamma / 10: both sides have gamma > 0
    const detail::ShearOffset s2 = detail::shear_offset(sh, h, rc_n + gain, gamma + dg);
    const detail::ShearOffset s3 = detail::shear_offset(sh, h, rc_n + gain, gamma - dg);
    min_margin[which] = std::min(min_margin[which], (s1.rho - s0.rho) / d - sh.hardening_floor);
    CHECK(s0.d_rho_c >= sh.hardening_floor - 1e-12);
    CHECK(s0.delta >= 0.0);
    CHECK(s0.delta <= C * (1.0 + 1e-12));
    CHECK(s2.rho >= s0.rho);
    // the partials are the derivatives (away from the kink where the shear passes the threshold)
    const double past = gamma - sh.threshold * gain;
    if (std::fabs(past) > 10.0 * (dg + sh.threshold * d)) {
      CHECK(s0.d_rho_c == Approx((s1.rho - s0.rho) / d).margin(1e-4));
      CHECK(s0.d_gamma == Approx((s2.rho - s3.rho) / (2.0 * dg)).epsilon(1e-5).margin(1e-7));
    }
    // no compaction, no shear: the state's own rho_plast
    CHECK(detail::shear_offset(sh, h, rc_n, 0.0).rho == Approx(h.rho_plast_n).epsilon(1e-15));
  }
  for (int k = 0; k < 3; ++k) {
    INFO("floor " << floors[k] << ": smallest slope d rho_plast / d rho_c above it " << min_margin[k]);
    CHECK(min_margin[k] >= -1e-6);
    CHECK(min_margin[k] < 0.4);  // the bound is approached, not vacuous
  }
}

TEST_CASE("shear hardening: tangent exact and fuzz clean for both flow rules, reverse loading on", "[shear][tangent][fuzz]") {
  // the offset follows the return's tau, and where h follows p the two depend on each other
  // (local_jacobian_reverse.hpp): 2e5 fuzz increments of each rule clean when measured (session 17)
  const ModelParameters m = shear_model();
  REQUIRE(m.reverse.active());
  testing::check_tangent_and_fuzz_both_rules(m, 300, 13, 200, 20000, 100);
}

TEST_CASE("shear hardening: the fit recovers eta of a material from its own curves", "[shear][calibration]") {
  // the truth holds what the fit holds: calibrate's recovery, fade and hardening floor
  calibration::Settings s;
  s.shear_thresholds = {0.0, 1.0, 2.0};
  ModelParameters truth = testing::paper_model_with(1.0, 1.0);
  truth.shear.eta = 0.15;
  truth.shear.threshold = 1.0;
  truth.shear.recovery_density = s.shear_recovery_density;
  truth.shear.fade_start = s.shear_fade_start, truth.shear.fade_end = s.shear_fade_end;
  truth.shear.hardening_floor = s.shear_hardening_floor;
  const NanopowderMaterial mat(truth);
  PointSettings st;
  st.density0 = 0.32, st.p_max = 1.0, st.strain_step = 0.001, st.unload = false;
  const std::vector<calibration::ProcessCurve> curves =
      testing::point_curves(mat, {{0.0, 0.0}, {0.0, 1.0}, {0.0, -0.2}, {1.0, 1.0}}, st);
  const calibration::ShearFit fit = calibration::fit_shear(curves, without_shear(truth), s);
  REQUIRE(fit.fitted);
  INFO("eta " << fit.shear.eta << ", threshold " << fit.shear.threshold << ", RMS " << fit.rms_rho << " (without "
              << fit.rms_rho_off << ")");
  CHECK(fit.processes.size() == 3);  // "1:1" is not sheared
  CHECK(fit.shear.threshold == 1.0);
  CHECK(fit.shear.eta == Approx(0.15).epsilon(0.02));
  CHECK(fit.rms_rho < 1e-4);
  CHECK(fit.rms_rho_off > 10 * fit.rms_rho);
}

TEST_CASE("yield.shear_hardening in a model file: read, and out of range refused by key", "[shear][model]") {
  auto with = [](const std::string& block) { return testing::model_text_with_shear(block); };
  const ModelParameters m = parse_model_json(
      with(R"({"eta": 0.1, "threshold": 2, "recovery_density": 0.1, "fade_rho_plast": [0.45, 0.55]})"), "sh.json");
  CHECK(m.shear.eta == 0.1);
  CHECK(m.shear.threshold == 2.0);
  CHECK(m.shear.recovery_density == 0.1);
  CHECK(m.shear.fade_start == 0.45);
  CHECK(m.shear.fade_end == 0.55);
  CHECK(m.shear.saturation() == Approx(0.5 / (10.0 + 15.0)));  // 0.02 (the threshold's bound: 0.02 too)
  // a lower hardening floor leaves more of d rho_plast / d rho_c to the offset
  const ModelParameters f = parse_model_json(
      with(R"({"eta": 0.1, "threshold": 2, "recovery_density": 0.1, "fade_rho_plast": [0.45, 0.55],
               "hardening_floor": 0.2})"),
      "sh.json");
  CHECK(f.shear.hardening_floor == 0.2);
  CHECK(f.shear.saturation() == Approx(0.8 / (10.0 + 15.0)));  // 0.032 (the threshold's: (0.8 - 0.2) / 15 = 0.04)
  // defaults: no threshold, session 17's recovery, fade and floor
  const ModelParameters d = parse_model_json(with(R"({"eta": 0.1})"), "sh.json");
  CHECK(d.shear.threshold == 0.0);
  CHECK(d.shear.recovery_density == 0.12);
  CHECK(d.shear.fade_start == 0.44);
  CHECK(d.shear.hardening_floor == 0.5);
  for (auto [block, key] : {std::pair{R"({"eta": -1, "recovery_density": 0.1})", "yield.shear_hardening.eta"},
                            {R"({"eta": 0.5, "threshold": 1})", "yield.shear_hardening.threshold"},
                            {R"({"eta": 0.1, "fade_rho_plast": [0.5, 0.505]})", "yield.shear_hardening.fade_rho_plast"},
                            {R"({"eta": 0.1, "recovery_density": 0})", "yield.shear_hardening.recovery_density"},
                            {R"({"eta": 0.1, "hardening_floor": 0.6})", "yield.shear_hardening.hardening_floor"},
                            {R"({"eta": 0.1, "hardening_floor": 0.01})", "yield.shear_hardening.hardening_floor"},
                            {R"({"eta": 0.1, "recovery_density": 0.1, "fade_rho_plast": [0.6, 0.5]})",
                             "yield.shear_hardening.fade_rho_plast"},
                            {R"({"eta": 0.1, "recovery_density": 0.1, "rate": 2})", "yield.shear_hardening"}}) {
    INFO(block);
    testing::check_model_refused(with(block), "sh.json", key);
  }
}
