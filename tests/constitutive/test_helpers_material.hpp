#pragma once
// Shared fixtures of the constitutive tests: the shipped paper model and random states.
#include <catch2/catch.hpp>
#include <random>
#include <string>

#include "nanopress/constitutive/material.hpp"
#include "nanopress/constitutive/model_parameters.hpp"
#include "nanopress/constitutive/stress_tests.hpp"
#include "nanopress/constitutive/yield_surface.hpp"

namespace nanopress::constitutive::testing {

inline const ModelParameters& paper_model() {
  static const ModelParameters m = read_model_file(std::string(NANOPRESS_SOURCE_DIR) + "/tests/data/paper_model_fixture.json");
  return m;
}

/// The paper model with the softening inside the surface (elastic.unloading) and, if ratio < 1,
/// reverse loading (yield.reverse).
inline ModelParameters paper_model_with(double g0, double m, double ratio = 1.0, double memory = 0.05) {
  ModelParameters p = paper_model();
  p.elastic.unload_g0 = g0;
  p.elastic.unload_m = m;
  p.reverse.ratio = ratio;
  p.reverse.memory_strain = memory;
  return p;
}

inline Vector6 diagonal_increment(double ex, double ey, double ez, double scale = 1.0) {
  Vector6 v = Vector6::Zero();
  v[0] = ex * scale;
  v[1] = ey * scale;
  v[2] = ez * scale;
  return v;
}

/// A random admissible state (library helper, see stress_tests.hpp).
inline MaterialState loaded_state(const NanopowderMaterial& mat, std::mt19937_64& rng, double pz_max,
                                  double unload_fraction = 0.0) {
  return random_loaded_state(mat, rng(), pz_max, unload_fraction);
}

/// A small model file's text (the paper's elasticity and Eq. 14, a two-point p_a table) with the
/// given `yield.shear_hardening` block.
inline std::string model_text_with_shear(const std::string& shear_block) {
  return R"({"format": "nanopress-model", "version": 1,
    "elastic": {"law": "K_rho_eq15", "k1_GPa": 10.987, "k2_GPa": 0.638, "k3": 5.744},
    "yield": {"p_a_table": {"rho_plast": [0.3, 0.6], "p_a_GPa": [0.01, 2.0]},
              "tau1": {"c0": 2.4, "c1": -3.62}, "tau2": {"c0": 0.51, "c1": -0.42},
              "rho_plast_range": [0.35, 0.58], "shear_hardening": )" +
         shear_block + R"(},
    "flow": {"omega1": 0.9, "omega2": 1.0}})";
}

/// The model text is refused, with a message that names the file `name` and the key `key`.
inline void check_model_refused(const std::string& text, const std::string& name, const std::string& key) {
  try {
    parse_model_json(text, name);
    FAIL("accepted");
  } catch (const std::invalid_argument& e) {
    const std::string w = e.what();
    CHECK(w.find(name) != std::string::npos);
    CHECK(w.find(key) != std::string::npos);
  }
}

/// A state loaded along the process kx:ky to p_z = pz_max.
inline MaterialState process_state(const NanopowderMaterial& mat, double kx, double ky, double pz_max) {
  MaterialState s = mat.initial_state(0.32), next;
  for (int k = 0; k < 4000 && -s.stress(2, 2) < pz_max; ++k) {
    mat.update(s, diagonal_increment(kx, ky, 1.0, -0.001), next, nullptr);
    s = next;
  }
  return s;
}

}  // namespace nanopress::constitutive::testing

namespace nanopress::constitutive::testing {

/// Central finite differences of sigma_new with respect to the Mandel strain increment.
inline Matrix6 fd_tangent(const NanopowderMaterial& mat, const MaterialState& s, const Vector6& de, double h,
                          bool* branch_changed = nullptr) {
  Matrix6 D;
  MaterialState a, b;
  const UpdateResult r0 = mat.update(s, de, a, nullptr);
  for (int j = 0; j < 6; ++j) {
    Vector6 e = Vector6::Zero();
    e[j] = h;
    const UpdateResult rp = mat.update(s, Vector6(de + e), a, nullptr);
    const UpdateResult rm = mat.update(s, Vector6(de - e), b, nullptr);
    if (branch_changed && (rp.plastic != r0.plastic || rm.plastic != r0.plastic ||
                           rp.tension_cutoff != r0.tension_cutoff || rm.tension_cutoff != r0.tension_cutoff))
      *branch_changed = true;
    D.col(j) = (to_mandel(a.stress) - to_mandel(b.stress)) / (2 * h);
  }
  return D;
}

inline Eigen::Matrix3d random_rotation(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Quaterniond q(g(rng), g(rng), g(rng), g(rng));
  q.normalize();
  return q.toRotationMatrix();
}

}  // namespace nanopress::constitutive::testing

namespace nanopress::constitutive::testing {

/// Random increments from random admissible states: every update succeeds, is finite, ends on
/// or inside the surface, with lambda >= 0 and rho_plast never decreasing under compression.
inline FuzzReport check_fuzz_clean(const NanopowderMaterial& mat, long increments, long states) {
  FuzzSettings fs;
  fs.increments = increments;
  fs.states = int(states);
  const FuzzReport r = run_fuzz(mat, fs);
  INFO("elastic " << r.elastic << " plastic " << r.plastic << " tension " << r.tension << " substepped "
                  << r.substepped << " failed " << r.failed << " max|f| " << r.max_abs_f << " mean it "
                  << r.mean_iterations << (r.failure_reasons.empty() ? "" : " first failure: " + r.failure_reasons[0]));
  CHECK(r.failed == 0);
  CHECK(r.non_finite == 0);
  CHECK(r.yield_violations == 0);
  CHECK(r.negative_lambda == 0);
  CHECK(r.rho_plast_decrease_in_compression == 0);
  // the same returns started near their own roots (ReturnStart, as a finite-element iterate)
  INFO("started " << r.started << ", failed " << r.started_failed << ", violations " << r.started_violations
                  << ", elsewhere " << r.started_elsewhere);
  CHECK(r.started > 0);
  CHECK(r.started_failed == 0);
  CHECK(r.started_violations == 0);
  CHECK(r.started_elsewhere == 0);  // counted for the secant rule, whose root is unique
  return r;
}

/// For both flow rules: the consistent tangent against central differences at `samples` random
/// states (tolerance 1e-4, at least `min_checked` checked) and a clean fuzz of `increments`.
inline void check_tangent_and_fuzz_both_rules(const ModelParameters& model, long samples, std::uint64_t seed,
                                               long min_checked, long increments, long states) {
  for (FlowDirection d : {FlowDirection::implicit, FlowDirection::secant}) {
    UpdateOptions o;
    o.flow_direction = d;
    const NanopowderMaterial mat(model, o);
    const TangentCheck c = check_tangent(mat, samples, seed, 1e-4);
    INFO("direction " << int(d) << ": checked " << c.checked << ", skipped " << c.skipped_branch_change
                      << ", max relative error " << c.max_relative_error);
    CHECK(c.failed == 0);
    CHECK(c.checked > min_checked);
    check_fuzz_clean(mat, increments, states);
  }
}


/// The level ratio s of the softening at rho_plast: p / p_a on the axis, 0 only at zero stress,
/// continuous through p = 0 (tau / (tau1 p_a) from both sides), 1 on the surface (its tension side
/// p_tip < p < 0 included), self-similar (c p, c tau) -> c, capped at 1 outside.
inline void check_level_ratio(const YieldSurface& ys, double rp) {
  const YieldPoint y = ys.at(rp);
  INFO("rho_plast = " << rp << ", k = " << y.k);
  const double pa = y.p_a;
  CHECK(ys.level_ratio(0.37 * pa, 0.0, rp) == Approx(0.37).epsilon(1e-14));
  CHECK(ys.level_ratio(0.0, 0.0, rp) == 0.0);
  const double tau0 = 0.02 * pa, s0 = tau0 / (y.tau1 * pa);
  CHECK(ys.level_ratio(0.0, tau0, rp) == Approx(s0).epsilon(1e-14));
  CHECK(ys.level_ratio(1e-9 * pa, tau0, rp) == Approx(s0).epsilon(1e-6));
  CHECK(ys.level_ratio(-1e-9 * pa, tau0, rp) == Approx(s0).epsilon(1e-6));
  for (double x : {0.2, 0.5, 0.9}) {
    const double p = x * y.p_tip;
    CHECK(ys.level_ratio(p, ys.tau_on_surface(p, rp), rp) == Approx(1.0).epsilon(1e-10));
    CHECK(ys.level_ratio(0.3 * p, 0.3 * ys.tau_on_surface(p, rp), rp) == Approx(0.3).epsilon(1e-10));
  }
  for (double x : {0.05, 0.3, 0.6, 0.9, 0.99, 0.9999}) {
    const double p = x * pa, tau = ys.tau_on_surface(p, rp);
    INFO("x = " << x);
    CHECK(ys.level_ratio(p, tau, rp) == Approx(1.0).epsilon(1e-10));
    for (double c : {0.8, 0.31, 0.02}) CHECK(ys.level_ratio(c * p, c * tau, rp) == Approx(c).epsilon(1e-10));
  }
  CHECK(ys.level_ratio(1.5 * pa, 0.0, rp) == 1.0);
}

}  // namespace nanopress::constitutive::testing
