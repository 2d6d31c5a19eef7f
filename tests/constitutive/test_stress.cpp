// Stress tests of numerical stability in their CI size; `nanopress bench material` runs the
// same code at full size (docs/material.md).
#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>
#include <string>

#include "nanopress/constitutive/stress_tests.hpp"
#include "test_helpers_material.hpp"

using namespace nanopress::constitutive;

TEST_CASE("the consistent tangent matches central finite differences at random states", "[tangent]") {
  const NanopowderMaterial mat(testing::paper_model());
  const TangentCheck c = check_tangent(mat, 300, 1, 1e-4);
  INFO("checked " << c.checked << ", skipped (branch change within h) " << c.skipped_branch_change
                  << ", max relative error " << c.max_relative_error);
  CHECK(c.failed == 0);
  CHECK(c.checked > 250);
}

TEST_CASE("10^4 random increments of 1e-6 to 10 % strain: no NaN, yield holds, lambda >= 0", "[fuzz]") {
  const NanopowderMaterial mat(testing::paper_model());
  const FuzzReport r = testing::check_fuzz_clean(mat, 10000, 60);
  CHECK(r.plastic > 1000);
  CHECK(r.tension > 10);
}

TEST_CASE("backward Euler converges at first order under step refinement", "[convergence]") {
  const NanopowderMaterial mat(testing::paper_model());
  const ConvergenceReport r = convergence_study(mat, 256, 8192);
  std::ostringstream errors;  // (an INFO inside the loop would end with the loop's scope)
  for (const ConvergencePoint& p : r.points) errors << p.steps << " steps: error " << p.error << "; ";
  INFO(errors.str());
  INFO("order " << r.order << ", constant " << r.constant << ", cut difference " << r.cut_difference);
  CHECK(r.order > 0.85);
  CHECK(r.order < 1.3);
  // cutting the same path into unequal increments changes the answer only at the integrator's order
  CHECK(r.cut_difference < 2.0 * r.points.back().error + 1e-12);
}

TEST_CASE("increments from 1e-6 to 10 % strain along the DEM processes all succeed", "[fuzz]") {
  const NanopowderMaterial mat(testing::paper_model());
  for (double size : {1e-6, 1e-4, 1e-3, 1e-2, 0.05, 0.1}) {
    for (double kx : {1.0, 0.5, 0.0, -0.3}) {
      MaterialState s = mat.initial_state(0.32), n;
      const Vector6 de = testing::diagonal_increment(kx, kx == -0.3 ? 0.0 : 1.0, 1.0, -size);
      int steps = 0;
      for (; steps < 200000 && -s.stress(2, 2) < 2.0 && s.density < 0.9; ++steps) {
        const UpdateResult r = mat.update(s, de, n, nullptr);
        REQUIRE(r.success);
        if (r.plastic) REQUIRE(std::fabs(mat.yield_function(n)) < 1e-9);
        s = n;
        if (size < 1e-5 && steps > 20000) break;  // enough to see it is fine
      }
      CHECK(s.stress.allFinite());
    }
  }
}

TEST_CASE("cyclic loading: repeated unload-reload cycles stay on or inside the surface", "[fuzz]") {
  const NanopowderMaterial mat(testing::paper_model());
  MaterialState s = mat.initial_state(0.32), n;
  const Vector6 de = testing::diagonal_increment(0, 0, 1, -0.001);
  double last_rho_plast = 0;
  for (int cycle = 0; cycle < 8; ++cycle) {
    const double pmax = 0.2 * (cycle + 1);
    while (-s.stress(2, 2) < pmax) {
      REQUIRE(mat.update(s, de, n, nullptr).success);
      s = n;
    }
    CHECK(s.density_plast >= last_rho_plast);
    last_rho_plast = s.density_plast;
    while (-s.stress(2, 2) > 0.02) {
      const UpdateResult r = mat.update(s, Vector6(-de), n, nullptr);
      REQUIRE(r.success);
      CHECK(mat.yield_function(n) < 1e-9);
      s = n;
    }
  }
}

namespace {
NanopowderMaterial secant_material() {
  UpdateOptions o;
  o.flow_direction = FlowDirection::secant;
  return NanopowderMaterial(testing::paper_model(), o);
}
}  // namespace

TEST_CASE("secant flow direction: exact tangent everywhere, fuzz clean, first order", "[tangent][fuzz][secant]") {
  // t and omega are functions of the state, so the response is smooth in the increment: no
  // sample may be skipped as a branch change (the implicit rule skips some), and the tangent
  // holds to the finite-difference accuracy at every one.
  const NanopowderMaterial mat = secant_material();
  const TangentCheck c = check_tangent(mat, 300, 1, 1e-4);
  INFO("checked " << c.checked << ", skipped " << c.skipped_branch_change << ", max relative error "
                  << c.max_relative_error);
  CHECK(c.failed == 0);
  CHECK(c.skipped_branch_change == 0);
  CHECK(c.max_relative_error < 1e-6);
  const FuzzReport r = testing::check_fuzz_clean(mat, 10000, 60);
  CHECK(r.lagged_direction == 0);
  const ConvergenceReport k = convergence_study(mat, 256, 8192);
  CHECK(k.order > 0.85);
  CHECK(k.order < 1.3);
}

TEST_CASE("secant and implicit flow directions agree on uniform compression", "[secant]") {
  // tau = 0: the secant direction (p, 0) is the implicit one (dp, 0), t = (1, 0) for both
  const NanopowderMaterial a(testing::paper_model()), b = secant_material();
  MaterialState sa = a.initial_state(0.3), sb = b.initial_state(0.3), na, nb;
  for (int k = 0; k < 250; ++k) {  // to rho = 0.3 exp(0.75) = 0.64
    const Vector6 de = testing::diagonal_increment(1, 1, 1, -0.001);
    const UpdateResult ra = a.update(sa, de, na, nullptr), rb = b.update(sb, de, nb, nullptr);
    INFO("step " << k << ": " << ra.reason << " / " << rb.reason);
    REQUIRE(ra.success);
    REQUIRE(rb.success);
    sa = na, sb = nb;
  }
  CHECK(sb.density == Approx(sa.density).epsilon(1e-12));
  CHECK(pressure(sb.stress) == Approx(pressure(sa.stress)).epsilon(1e-9));
  CHECK(pressure(sa.stress) > 1.0);
}

TEST_CASE("implicit rule on the calibrated model: a path cut into unequal increments ends where the equal cut does",
          "[convergence]") {
  // The convergence path of the calibrated model passes a stretch where the stress barely moves
  // (p, tau stationary within 1e-5 GPa per step): the implicit return has no root at some
  // increments there and falls back to a held direction. With the last step's direction as that
  // fallback (before session 11) omega jumped 0.02 -> 0.68 on the unequal cut and the end stress
  // moved by 2.6 %, 230 x the integration error; the held return nearest to self-consistency
  // keeps it at 4e-4 (bench material --stress-tests, 1024 steps).
  UpdateOptions o;
  o.flow_direction = FlowDirection::implicit;
  const NanopowderMaterial mat(read_model_file(std::string(NANOPRESS_SOURCE_DIR) + "/data/models/calibrated.json"), o);
  const ConvergenceReport r = convergence_study(mat, 1024, 4096);
  std::ostringstream errors;  // (an INFO inside the loop would end with the loop's scope)
  for (const ConvergencePoint& p : r.points) errors << p.steps << " steps: error " << p.error << "; ";
  INFO(errors.str());
  INFO("order " << r.order << ", cut difference " << r.cut_difference);
  CHECK(r.order > 0.85);
  CHECK(r.cut_difference < 2e-3);
}

TEST_CASE("a substepped update returns the tangent of the whole increment", "[tangent]") {
  // Large increments from loaded states that the single step refuses (substeps 2 or 4); the
  // tangent is checked against central differences of the same substepped map at another h. The last
  // substep's tangent, which update() returned before session 11, is d sigma / d(d_eps / n) of
  // the last substep alone: it misses the dependence of that substep's start on d_eps.
  for (const char* file : {"/data/models/paper.json", "/data/models/calibrated.json"}) {
    UpdateOptions o;
    o.flow_direction = FlowDirection::secant;
    const NanopowderMaterial mat(read_model_file(std::string(NANOPRESS_SOURCE_DIR) + file), o);
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    int checked = 0;
    double worst = 0.0, worst_last_substep = 0.0;
    for (int k = 0; k < 5000 && checked < 5; ++k) {
      const double pz = std::exp(std::log(0.01) + u(rng) * std::log(300.0));
      const MaterialState s = random_loaded_state(mat, rng(), pz, 0.0);
      Vector6 de;
      for (int i = 0; i < 6; ++i) de[i] = 2 * u(rng) - 1;
      de *= 0.1 * u(rng);
      de.head<3>().array() -= 0.05 * u(rng);
      MaterialState n;
      Matrix6 D;
      const UpdateResult r = mat.update(s, de, n, &D);
      if (!r.success || r.substeps == 1 || r.tangent_approximate) continue;
      // the same n substeps by hand (update() alone might choose another n for a perturbed
      // increment: a jump of the discretisation error within h), each a single step
      auto by_hand = [&](const Vector6& d, Vector6& stress) {
        MaterialState t = s, next;
        for (int q = 0; q < r.substeps; ++q) {
          const UpdateResult rq = mat.update(t, Vector6(d / r.substeps), next, nullptr);
          if (!rq.success || rq.substeps != 1) return false;
          t = next;
        }
        stress = to_mandel(t.stress);
        return true;
      };
      Matrix6 F;
      bool ok = true;
      for (int j = 0; j < 6 && ok; ++j) {
        const double h = 1e-6;
        Vector6 p = de, m = de, sp, sm;
        p[j] += h;
        m[j] -= h;
        ok = by_hand(p, sp) && by_hand(m, sm);
        if (ok) F.col(j) = (sp - sm) / (2 * h);
      }
      if (!ok) continue;
      ++checked;
      worst = std::max(worst, (D - F).norm() / F.norm());
      // the last substep's tangent, as before: the substeps by hand, the tangent of the last
      MaterialState t = s, next;
      Matrix6 last;
      for (int q = 0; q < r.substeps; ++q) {
        REQUIRE(mat.update(t, Vector6(de / r.substeps), next, q == r.substeps - 1 ? &last : nullptr).success);
        t = next;
      }
      worst_last_substep = std::max(worst_last_substep, (last - F).norm() / F.norm());
    }
    INFO(file << ": " << checked << " substepped updates, tangent error " << worst << ", the last substep's "
              << worst_last_substep);
    CHECK(checked >= 3);
    CHECK(worst < 1e-4);
    CHECK(worst_last_substep > 10 * worst);  // what the difference tangent improves on
  }
}
