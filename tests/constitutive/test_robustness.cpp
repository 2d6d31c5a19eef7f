// Robustness of the return mapping where it used to fail (docs/material.md, "Robustness:
// small increments, odd models"): a valid but odd calibrated model on the isotropic path, the
// soft low-density states of the die scene where the implicit Newton stalls, and the die path
// "0:0" at decreasing strain steps.
#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "nanopress/constitutive/point_driver.hpp"
#include "test_helpers_material.hpp"

using namespace nanopress::constitutive;

namespace {

const ModelParameters& fixture(const std::string& name) {
  static std::vector<std::pair<std::string, ModelParameters>> cache;
  for (const auto& [n, m] : cache)
    if (n == name) return m;
  cache.emplace_back(name, read_model_file(std::string(NANOPRESS_SOURCE_DIR) + "/tests/data/" + name));
  return cache.back().second;
}

/// density where p_z first reaches `pz` on loading (linear between the rows)
double density_at_pz(const std::vector<PointRow>& rows, double pz) {
  for (std::size_t i = 1; i < rows.size(); ++i)
    if (rows[i].phase == 0 && rows[i].p_z >= pz && rows[i - 1].p_z < pz) {
      const double f = (pz - rows[i - 1].p_z) / (rows[i].p_z - rows[i - 1].p_z);
      return rows[i - 1].density + f * (rows[i].density - rows[i - 1].density);
    }
  return NAN;
}

/// the path "kx:ky" from rho0 = 0.24 to p_z = 5 GPa and back, at strain steps 0.02 ... 0.0025:
/// every run must finish; returns the density at p_z = 5 GPa of each
std::vector<double> step_study(const NanopowderMaterial& mat, const std::string& process, bool tau_zero) {
  std::vector<double> rho;
  for (double h : {0.02, 0.01, 0.005, 0.0025}) {
    PointSettings s;
    s.process = PointProcess::parse(process);
    s.strain_step = h;
    s.density0 = 0.24;
    std::vector<PointRow> rows;
    INFO("process " << process << ", strain step " << h);
    REQUIRE_NOTHROW(rows = run_point(mat, s));
    REQUIRE(rows.back().phase == 1);  // loaded to 5 GPa and unloaded
    if (tau_zero)
      for (const PointRow& r : rows) REQUIRE(r.tau <= 1e-14 * std::max(1.0, std::fabs(r.p)));  // round-off of -p I
    rho.push_back(density_at_pz(rows, 5.0));
    REQUIRE(std::isfinite(rho.back()));
  }
  return rho;
}

/// successive differences of a first-order sequence halve with the step
void check_first_order(const std::vector<double>& v) {
  const double d1 = v[1] - v[0], d2 = v[2] - v[1], d3 = v[3] - v[2];
  INFO("rho(p_z = 5 GPa) at steps 0.02 ... 0.0025: " << v[0] << " " << v[1] << " " << v[2] << " " << v[3]);
  CHECK(d1 / d2 > 1.6);
  CHECK(d1 / d2 < 2.6);
  CHECK(d2 / d3 > 1.6);
  CHECK(d2 / d3 < 2.6);
}

MaterialState state_from(const double stress[6], double density, double density_plast, double dir_p, double dir_tau) {
  Vector6 s;
  for (int i = 0; i < 6; ++i) s[i] = stress[i];
  MaterialState m;
  m.stress = from_mandel(s);
  m.density = density;
  m.density_plast = density_plast;
  m.path_dp = dir_p;
  m.path_dtau = dir_tau;
  return m;
}

/// A quadrature-point state of the die scene near the top outer edge whose implicit return for
/// three_root_increment() has three roots (path angles about 39.8, 42.0 and the associated 42.3
/// degrees), with model_soft_low_density.json.
MaterialState three_root_state() {
  const double stress[6] = {-0.0005101852864901527, -0.00050923932458173636, -0.0019235591616655703, 0,
                            -4.7296998374338675e-05, 0};
  return state_from(stress, 0.31388122216138625, 0.31398946454287097, 0.76991115075546224, 0.6381510949159297);
}
Vector6 three_root_increment() {
  Vector6 de;
  de << 5.4802559917080122e-07, 5.558442054564418e-07, -0.00011504706747878185, 0, -3.9748815578941125e-06, 0;
  return de;
}

}  // namespace

TEST_CASE("a calibrated model with omega1 above its clamp integrates the isotropic path 1:1", "[robustness]") {
  // From `nanopress calibrate --data tests/data/calibration_small` (thinned p_a table):
  // omega1 = 1.25 > 1, so omega = 1 for tau_p < 0.129, the isotropic path included. Its
  // flow direction t was held at the cone edge tau_p = 0.129 there: a deviatoric flow on the
  // hydrostatic axis that tau = 0 cannot satisfy ("return mapping did not converge" at step 1).
  const NanopowderMaterial mat(fixture("model_odd_calibrated.json"));
  check_first_order(step_study(mat, "1:1", true));
  for (const char* process : {"0:0", "0:0.5", "0.5:1"}) {
    PointSettings s;
    s.process = PointProcess::parse(process);
    s.strain_step = 0.005;
    INFO("process " << process);
    CHECK_NOTHROW(run_point(mat, s));
  }
}

TEST_CASE("odd model: near the hydrostatic axis tau follows the deviatoric strain, the tangent is exact", "[robustness]") {
  const NanopowderMaterial mat(fixture("model_odd_calibrated.json"));
  MaterialState s = mat.initial_state(0.45), n;
  const Vector6 iso = testing::diagonal_increment(1, 1, 1, -1e-3);
  for (int k = 0; k < 100; ++k) {
    REQUIRE(mat.update(s, iso, n, nullptr).success);
    s = n;
  }
  REQUIRE(tau_norm(s.stress) == 0.0);
  double tau_prev = 0.0, e_prev = 0.0;
  for (double e : {1e-12, 1e-9, 1e-6, 1e-4}) {
    Vector6 de = iso;
    de[2] += e;
    de[0] -= e;
    Matrix6 D;
    const UpdateResult r = mat.update(s, de, n, &D);
    INFO("deviatoric part " << e << ": " << r.reason);
    REQUIRE(r.success);  // was "return crossed the hydrostatic axis"
    CHECK(r.plastic);
    CHECK_FALSE(r.lagged_direction);
    const double tau = tau_norm(n.stress);
    CHECK(tau > 0.0);
    if (tau_prev > 0.0) CHECK(tau / tau_prev == Approx(e / e_prev).epsilon(0.02));  // tau ~ r tau_tr
    tau_prev = tau;
    e_prev = e;
    if (e >= 1e-6) {
      const Matrix6 F = testing::fd_tangent(mat, s, de, 1e-9);
      CHECK((D - F).norm() / D.norm() < 1e-5);
    }
  }
  // on the axis itself
  Matrix6 D;
  REQUIRE(mat.update(s, iso, n, &D).success);
  CHECK(tau_norm(n.stress) == 0.0);
  CHECK((D - testing::fd_tangent(mat, s, iso, 1e-9)).norm() / D.norm() < 1e-5);
}

TEST_CASE("soft states of the die scene: the implicit return is found where its Newton stalls", "[robustness]") {
  // Two quadrature-point states of examples/die_single_action.prm near the top outer edge
  // (rho_plast ~ 0.31, tau ~ 1.1 p, p ~ 1e-3 GPa << K ~ 4.6 GPa) with strain increments of
  // its Newton iterations. The Newton on (p, tau, lambda) stalls there (its line search finds
  // no descent: the path-angle sensitivity 1/|delta sigma| is huge); it used to fall back to
  // the last step's direction, whose response differs from the implicit one, so that the FE
  // Newton saw the material jump between neighbouring increments.
  const ModelParameters& m = fixture("model_soft_low_density.json");
  const NanopowderMaterial mat(m);
  struct Case {
    double stress[6], density, density_plast, dir_p, dir_tau, de[6];
  };
  const Case cases[] = {
      {{-0.00052288007762302496, -0.00044268855449453563, -0.0015884416421236241, 0, 3.01615688416207e-05, 0},
       0.30860682432761893, 0.30887248724823785, 0.76466501400198816, 0.64442797608525604,
       {-0.00064190075438030946, 1.9620651904285523e-05, -0.0088442212017171597, 0, 0.00023681501413987032, 0}},
      {{-0.00061323212489914594, -0.00061025835388142441, -0.0021996175735221088, 0, 3.1555426430672591e-05, 0},
       0.31732616416237353, 0.31762702240431878, 0.70993029741094349, 0.70427194521577341,
       {-1.0396297500182687e-07, -2.024723605326587e-08, -0.00022799701986341828, 0, 4.485884455594334e-06, 0}},
  };
  for (const Case& cs : cases) {
    const MaterialState s = state_from(cs.stress, cs.density, cs.density_plast, cs.dir_p, cs.dir_tau);
    Vector6 de;
    for (int i = 0; i < 6; ++i) de[i] = cs.de[i];
    MaterialState n;
    Matrix6 D;
    const UpdateResult r = mat.update(s, de, n, &D);
    REQUIRE(r.success);
    REQUIRE(r.plastic);
    CHECK_FALSE(r.lagged_direction);
    CHECK(r.substeps == 1);
    CHECK(std::fabs(mat.yield_function(n)) < 1e-9);
    // the implicit rule holds: omega is Eq. (22) of the returned step's own path slope
    const double slope = (tau_norm(n.stress) - tau_norm(s.stress)) / (pressure(n.stress) - pressure(s.stress));
    const double omega = std::clamp(m.flow.omega1 - m.flow.omega2 * slope, m.flow.omega_min, m.flow.omega_max);
    INFO("path slope " << slope << ", omega " << r.omega);
    CHECK(r.omega == Approx(omega).margin(1e-8));
    // and the tangent is the consistent one of that return
    const Matrix6 F = testing::fd_tangent(mat, s, de, 1e-6 * de.norm());
    CHECK((D - F).norm() / D.norm() < 1e-6);
  }
}

TEST_CASE("soft states of the die scene: neighbouring increments give neighbouring returns", "[robustness]") {
  // A state of the same region whose implicit return has three roots (path angles about 39.8,
  // 42.0 and the associated 42.3 degrees). The Newton from the trial took the associated one
  // for this increment but the 39.8-degree one when eps_xx changed by 1e-5 |de|: a jump 13 times
  // the tangent's prediction. The associated (above-cone) root is now taken wherever it is one.
  const NanopowderMaterial mat(fixture("model_soft_low_density.json"));
  const MaterialState s = three_root_state();
  const Vector6 de = three_root_increment();
  MaterialState n, m;
  Matrix6 D;
  const UpdateResult r = mat.update(s, de, n, &D);
  REQUIRE(r.success);
  REQUIRE(r.plastic);
  for (int j = 0; j < 6; ++j)
    for (double rel : {-1e-5, -3e-6, -1e-6, 1e-6, 3e-6, 1e-5}) {
      Vector6 e = Vector6::Zero();
      e[j] = rel * de.norm();
      REQUIRE(mat.update(s, Vector6(de + e), m, nullptr).success);
      const Vector6 ds = to_mandel(m.stress) - to_mandel(n.stress), pred = D * e;
      INFO("component " << j << ", perturbation " << rel << " |de|");
      CHECK((ds - pred).norm() <= 1e-3 * pred.norm() + 1e-16);
    }
}

TEST_CASE("a return started near a root of the implicit rule ends on that root, and on a root", "[robustness]") {
  // The three-root state above. A finite-element Newton starts each point's return from the
  // root of its previous iterate (ReturnStart) so that the point does not swap roots under a
  // small global correction. Every start must end on a root of this step's implicit return (on
  // the surface, omega Eq. (22) of its own path), a root started from itself stays put, and the
  // starts reach more than the one root that the return from the trial takes (its neighbour),
  // but none far from it.
  const ModelParameters& mp = fixture("model_soft_low_density.json");
  const NanopowderMaterial mat(mp);
  const MaterialState s = three_root_state();
  const Vector6 de = three_root_increment();
  MaterialState n;
  const UpdateResult r = mat.update(s, de, n, nullptr);
  REQUIRE(r.success);
  REQUIRE(r.has_root);
  std::vector<Vector6> roots{to_mandel(n.stress)};
  auto is_implicit_root = [&](const MaterialState& m, const UpdateResult& u) {
    if (!u.success || !u.plastic || u.lagged_direction) return false;
    const double slope = (tau_norm(m.stress) - tau_norm(s.stress)) / (pressure(m.stress) - pressure(s.stress));
    const double omega = std::clamp(mp.flow.omega1 - mp.flow.omega2 * slope, mp.flow.omega_min, mp.flow.omega_max);
    return std::fabs(mat.yield_function(m)) < 1e-9 && std::fabs(u.omega - omega) < 1e-8;
  };
  CHECK(is_implicit_root(n, r));
  int started = 0;
  for (double fp : {0.9, 0.97, 1.0, 1.03, 1.1})
    for (double ft : {0.9, 0.97, 1.0, 1.03, 1.1})
      for (double fl : {0.0, 0.5, 1.0, 2.0}) {
        ReturnStart st;
        st.root[0] = fp * r.root[0];
        st.root[1] = ft * r.root[1];
        st.root[2] = fl * r.root[2];
        MaterialState m;
        const UpdateResult u = mat.update(s, de, m, nullptr, &st);
        REQUIRE(u.success);
        INFO("start p x " << fp << ", tau x " << ft << ", lambda x " << fl);
        REQUIRE(is_implicit_root(m, u));
        ++started;
        const Vector6 sm = to_mandel(m.stress);
        bool known = false;
        for (const Vector6& k : roots) known = known || (sm - k).norm() < 1e-9 * k.norm();
        if (!known) roots.push_back(sm);
        // started from its own root, a return stays there
        REQUIRE(u.has_root);
        ReturnStart own;
        std::copy(u.root, u.root + 3, own.root);
        MaterialState again;
        REQUIRE(mat.update(s, de, again, nullptr, &own).success);
        CHECK((to_mandel(again.stress) - sm).norm() <= 1e-12 * sm.norm());
      }
  INFO(started << " starts, " << roots.size() << " distinct roots");
  CHECK(roots.size() >= 2);
  double farthest = 0.0;
  for (const Vector6& k : roots) farthest = std::max(farthest, (k - roots.front()).norm());
  INFO("farthest root from the trial-start one: " << farthest << " GPa");
  // starts within 10 % stay near it: only its neighbour 1.2e-7 GPa away is reached, never the
  // roots 39.8 degrees away in path angle that the trial start swaps to (test above)
  CHECK(farthest <= 1e-4 * roots.front().norm());
  // from near the trial-start root the return stays there, what keeps a finite-element point on
  // its root under small corrections: on it, or on the neighbouring root, 1.2e-7 GPa (6e-5 of
  // |sigma|) away, which the Newton reaches from 0.1 % off (no jump of the response to speak
  // of: the roots 39.8 degrees away in path angle, a jump 13 x the tangent's prediction in the
  // test above, are not reached from here)
  for (double fp : {0.999, 1.001})
    for (double ft : {0.999, 1.001})
      for (double fl : {0.999, 1.001}) {
        ReturnStart st;
        st.root[0] = fp * r.root[0];
        st.root[1] = ft * r.root[1];
        st.root[2] = fl * r.root[2];
        MaterialState m;
        REQUIRE(mat.update(s, de, m, nullptr, &st).success);
        INFO("start p x " << fp << ", tau x " << ft << ", lambda x " << fl);
        CHECK((to_mandel(m.stress) - roots.front()).norm() <= 1e-4 * roots.front().norm());
      }
}

TEST_CASE("the die path 0:0 at strain steps 0.02 ... 0.0025 succeeds and converges at first order", "[robustness]") {
  const NanopowderMaterial paper(testing::paper_model());
  check_first_order(step_study(paper, "0:0", false));
  // the soft low-density model of the die scene's hard states as well
  const NanopowderMaterial soft(fixture("model_soft_low_density.json"));
  check_first_order(step_study(soft, "0:0", false));
}

TEST_CASE("sheared paths of a calibrated model: the implicit rule's unloaded density does not jump with the step",
          "[robustness]") {
  // The calibrated model of session 12 (reverse ratio 0.188), where the implicit return has
  // several roots at the start of 0:-0.1 and 0:-0.3. A Newton from the elastic trial picked
  // between them by the increment: unloaded 0:-0.1 0.6271 / 0.6249 / 0.6234 and 0:-0.3
  // 0.6289 / 0.6256 / 0.6240 at d_eps = 0.001 / 0.0005 / 0.00025 (ranges 3.7e-3 and 4.9e-3).
  // Continued from the last step's direction: 0.62356 / 0.62355 / 0.62337 and 0.6249 / 0.6240 /
  // 0.6240, within the first-order error 1;1 shows (8e-4 from 0.001 to 0.0005).
  const NanopowderMaterial mat(fixture("model_calibrated_ratio0188.json"));
  for (const auto& [process, allowed_range] : {std::pair<const char*, double>{"0:-0.1", 4e-4}, {"0:-0.3", 1.2e-3}}) {
    std::vector<double> unloaded;
    for (double h : {0.001, 0.0005, 0.00025}) {
      PointSettings s;
      s.process = PointProcess::parse(process);
      s.strain_step = h;
      const std::vector<PointRow> rows = run_point(mat, s);
      REQUIRE(rows.back().phase == 1);
      unloaded.push_back(rows.back().density);
    }
    INFO(process << ": unloaded density at 0.001 / 0.0005 / 0.00025: " << unloaded[0] << " " << unloaded[1] << " "
                 << unloaded[2]);
    CHECK(*std::max_element(unloaded.begin(), unloaded.end()) - *std::min_element(unloaded.begin(), unloaded.end()) <
          allowed_range);
    CHECK(unloaded[2] == Approx(unloaded[0]).margin(allowed_range));
  }
}

TEST_CASE("random small increments from soft low-density states: no failure, exact tangent", "[robustness]") {
  const NanopowderMaterial mat(fixture("model_soft_low_density.json"));
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  int updates = 0, plastic = 0, checked = 0, bad = 0;
  for (int k = 0; k < 60; ++k) {
    MaterialState s = testing::loaded_state(mat, rng, std::exp(std::log(3e-4) + u(rng) * std::log(10.0)));
    for (int j = 0; j < 20; ++j) {
      Vector6 de;
      for (int i = 0; i < 6; ++i) de[i] = g(rng);
      de /= de.norm();
      de.head<3>().array() -= 0.5;  // mostly compressive
      de *= std::exp(std::log(1e-6) + u(rng) * std::log(1e3)) / de.norm();
      MaterialState n;
      Matrix6 D;
      const UpdateResult r = mat.update(s, de, n, &D);
      ++updates;
      REQUIRE(r.success);
      plastic += r.plastic;
      if (r.plastic) CHECK(std::fabs(mat.yield_function(n)) < 1e-9);
      if (r.plastic && r.substeps == 1 && j % 4 == 0) {
        bool changed = false;
        const Matrix6 F = testing::fd_tangent(mat, s, de, 1e-6 * de.norm(), &changed);
        if (!changed) {
          ++checked;
          if ((D - F).norm() / D.norm() > 1e-4) ++bad;
        }
      }
      if (u(rng) < 0.5) s = n;
    }
  }
  INFO(updates << " updates, " << plastic << " plastic, tangent checked at " << checked);
  CHECK(plastic > updates / 2);
  CHECK(checked > 100);
  CHECK(bad == 0);
}

namespace {

/// bench material's kind of state: loaded along a process at d eps_zz = -0.001 from rho = 0.32
/// to p_z = 0.05 ... 4 GPa (21 levels, log-uniform; `level` 0 ... 20), with that increment `de`
struct LoadedState {
  MaterialState s;
  Vector6 de;
  int level;
};
std::vector<LoadedState> bench_like_states(const NanopowderMaterial& mat) {
  const double kappas[][2] = {{1, 1}, {0.5, 1}, {0, 1}, {0, 0.5}, {0, 0}, {0, -0.3}};
  std::vector<LoadedState> out;
  for (const auto& k : kappas)
    for (int i = 0; i <= 20; ++i) {
      const double pz = 0.05 * std::pow(80.0, i / 20.0);
      MaterialState s = mat.initial_state(0.32), next;
      const Vector6 de = testing::diagonal_increment(k[0], k[1], 1.0, -0.001);
      for (int n = 0; n < 5000 && -s.stress(2, 2) < pz; ++n) {
        REQUIRE(mat.update(s, de, next, nullptr).success);
        s = next;
      }
      out.push_back({s, de, i});
    }
  return out;
}

}  // namespace

TEST_CASE("implicit rule: a Newton that crawls at a kink fails early so continued loading stays cheap", "[robustness][implicit]") {
  // The bench's kind of update: a state loaded along a process at d eps_zz = -0.001 to a p_z
  // between 0.05 and 4 GPa, then one more such increment. On 0.5:1 below 0.12 GPa the implicit
  // Newton from the held root crawls (steps accepted only after >= 8 halvings) and fails, and
  // the angle search finds the root. Before the crawl limit (material.cpp, kCrawlSteps) the
  // Newton crawled on to 40 iterations first: on this pinned model 1215 iterations over the 126
  // updates, 98 at most; with it 1148 and 78 (1061 and 76 with session 25's plastic-multiplier
  // start of the held return, 1053 and 73 with its polish in the angle search, 1006 and 71 with
  // session 26's start scaled by the compaction's growth of p_a, 848 and 70 with session 29's
  // Newton for that scale, the start's tau along the last path and the held return stopped at
  // 1e-5 as a start). Iterations, not time: a cost that could regress.
  UpdateOptions o;
  o.flow_direction = FlowDirection::implicit;
  const NanopowderMaterial mat(fixture("model_refine_truth.json"), o);
  long total = 0;
  int worst = 0;
  for (const LoadedState& ls : bench_like_states(mat)) {
    MaterialState next;
    const UpdateResult r = mat.update(ls.s, ls.de, next, nullptr);
    REQUIRE(r.success);
    CHECK(r.plastic);
    total += r.iterations;
    worst = std::max(worst, r.iterations);
  }
  INFO("iterations: " << total << " in all, " << worst << " at most");
  CHECK(total <= 930);
  CHECK(worst <= 80);
}

TEST_CASE("secant rule: a cold return from the old stress converges in two or three iterations", "[robustness][secant]") {
  // The crawl test's states (loaded along a process at d eps_zz = -0.001 to p_z in 0.05 ... 4 GPa)
  // with the secant rule: the next increment as it is and changed by up to 1 % per component
  // (off the fabric, as a pressing's first updates are). The start scales the old pressure by the
  // growth of p_a (material.cpp, hardened_old_start): with session 26's fixed point for that
  // scale, which does not contract on dense states, 401 / 409 iterations over the 126 updates
  // each, 5 / 5 at most; with session 29's Newton for it and tau along the last path 281 / 320,
  // 3 / 3 at most; with session 30's tau split at the apex for the "1:1" states, whose old stress
  // has no deviator, 281 / 296. Iterations, not time: a cost that could regress.
  UpdateOptions o;
  o.flow_direction = FlowDirection::secant;
  const NanopowderMaterial mat(fixture("model_refine_truth.json"), o);
  long total[2] = {0, 0};
  int worst[2] = {0, 0};
  for (const LoadedState& ls : bench_like_states(mat)) {
    Vector6 off = ls.de;
    for (int j = 0; j < 6; ++j) off[j] *= 1.0 + 0.01 * std::sin(1.0 + 7.0 * j + 3.0 * ls.level);
    const Vector6 increments[2] = {ls.de, off};
    for (int v = 0; v < 2; ++v) {
      MaterialState next;
      const UpdateResult r = mat.update(ls.s, increments[v], next, nullptr);
      REQUIRE(r.success);
      CHECK(r.plastic);
      total[v] += r.iterations;
      worst[v] = std::max(worst[v], r.iterations);
    }
  }
  INFO("iterations along the path: " << total[0] << " in all, " << worst[0] << " at most; off it: " << total[1]
                                      << ", " << worst[1]);
  CHECK(total[0] <= 310);
  CHECK(total[1] <= 310);
  CHECK(worst[0] <= 4);
  CHECK(worst[1] <= 4);
}

TEST_CASE("returns with h condensed end on the solved return, either flow rule", "[robustness][secant]") {
  // UpdateOptions::condense_reverse_h: the evaluations of a sheared, reverse-loaded return (the
  // crawl test's states with their increments changed by up to 1 % per component, off the
  // fabric) take h at its prediction where its solve is within 1e-8 of it (material.cpp,
  // kHCondenseBelow). Against the returns with h solved to rounding at every evaluation: the
  // same stress, rho_plast, shear offset and tangent, and no more iterations. The implicit rule
  // condenses too since session 31.
  const FlowDirection rule = GENERATE(FlowDirection::secant, FlowDirection::implicit);
  CAPTURE(rule == FlowDirection::secant ? "secant" : "implicit");
  UpdateOptions solved_o, condensed_o;
  solved_o.flow_direction = condensed_o.flow_direction = rule;
  solved_o.condense_reverse_h = false;
  const NanopowderMaterial solved(fixture("model_refine_truth.json"), solved_o);
  const NanopowderMaterial condensed(fixture("model_refine_truth.json"), condensed_o);
  // Off the fabric by 1 % per component, and with the deviator of the increment reversed (a
  // reverse loading, where h leaves 1 and follows the return's own pressure).
  long iterations[2] = {0, 0};
  int sheared = 0, differing = 0, plastic = 0;
  double largest = 0;
  for (const LoadedState& ls : bench_like_states(solved)) {
    Vector6 off = ls.de;
    for (int j = 0; j < 6; ++j) off[j] *= 1.0 + 0.01 * std::sin(2.0 + 5.0 * j + 3.0 * ls.level);
    const double third = (ls.de[0] + ls.de[1] + ls.de[2]) / 3.0;
    Vector6 reversed = -ls.de;
    for (int j = 0; j < 3; ++j) reversed[j] += 2.0 * third;  // the same trace, the deviator turned
    if (ls.s.shear_offset > 0.0 && ls.s.density_plast < 0.54) ++sheared;
    for (const Vector6& de : {off, reversed}) {
      MaterialState a, b;
      Matrix6 Da, Db;
      const UpdateResult ra = solved.update(ls.s, de, a, &Da);
      const UpdateResult rb = condensed.update(ls.s, de, b, &Db);
      REQUIRE(ra.success);
      REQUIRE(rb.success);
      iterations[0] += ra.iterations;
      iterations[1] += rb.iterations;
      plastic += ra.plastic;
      // where no evaluation was condensed the two updates are the same to the bit
      differing += !(b.stress == a.stress && b.density_plast == a.density_plast);
      const double scale = std::max(1e-3, a.stress.norm());
      const double e = (b.stress - a.stress).norm() / scale;
      largest = std::max(largest, e);
      CHECK(e < 1e-10);
      CHECK(b.density_plast == Approx(a.density_plast).epsilon(1e-12));
      CHECK(b.shear_offset == Approx(a.shear_offset).epsilon(1e-9).margin(1e-13));
      CHECK((Db - Da).norm() < 1e-7 * Da.norm());
    }
  }
  INFO("sheared states " << sheared << ", plastic updates " << plastic << ", differing in their last bits "
                         << differing << ", iterations solved / condensed " << iterations[0] << " / "
                         << iterations[1] << ", largest stress difference " << largest);
  CHECK(sheared > 20);
  CHECK(differing > 10);  // the condensed evaluations were taken (18 here with the secant rule)
  CHECK(iterations[1] <= iterations[0]);
}

TEST_CASE("secant rule: a return from the old stress of a loose state converges in a few iterations", "[robustness][secant]") {
  // The start at the old stress carries the whole increment as its plastic multiplier
  // (material.cpp, hardened_old_start). With lambda = 0 there the first Newton steps overshot on
  // soft states: on this pinned model along "0:0" from the fill to rho = 0.45 at d eps_zz =
  // -0.001, 5490 iterations over the 629 plastic steps (8.7 each, 35 at most); with it 2579 (4.1
  // each, 11 at most); with the old stress also scaled by the compaction's growth of p_a
  // (session 26) 1959 (3.1 each, 11 at most). Iterations, not time: a cost that could regress.
  UpdateOptions o;
  o.flow_direction = FlowDirection::secant;
  const NanopowderMaterial mat(fixture("model_refine_truth.json"), o);
  MaterialState s = mat.initial_state(0.24), next;
  const Vector6 de = testing::diagonal_increment(0.0, 0.0, 1.0, -0.001);
  long total = 0;
  int plastic = 0, worst = 0;
  for (int n = 0; n < 5000 && s.density < 0.45; ++n) {
    const UpdateResult r = mat.update(s, de, next, nullptr);
    REQUIRE(r.success);
    if (r.plastic) {
      ++plastic;
      total += r.iterations;
      worst = std::max(worst, r.iterations);
    }
    s = next;
  }
  INFO("iterations: " << total << " over " << plastic << " plastic steps, " << worst << " at most");
  REQUIRE(plastic > 150);
  CHECK(double(total) / plastic <= 3.5);
  CHECK(worst <= 14);
}

TEST_CASE("mixed control is a triaxial test: consolidation then the lateral stress held to a critical state", "[robustness][point]") {
  // Before session 22 the lateral stress was imposed in the first axial step (26 % lateral
  // compaction of the fill in one increment at 0.01 GPa), and with this model the next step's
  // lateral Newton cycled across the elastic/plastic kink: every --lateral run failed at step 1 or 2.
  for (FlowDirection d : {FlowDirection::implicit, FlowDirection::secant}) {
    UpdateOptions o;
    o.flow_direction = d;
    const NanopowderMaterial mat(fixture("model_refine_truth.json"), o);
    for (double lat : {0.05, 0.3}) {
      INFO("flow direction " << int(d) << ", lateral " << lat << " GPa");
      PointSettings s;
      s.control = PointControl::mixed;
      s.lateral_GPa = lat;
      s.stress_steps = 50;
      s.strain_step = 0.001;
      std::string note;
      const std::vector<PointRow> rows = run_point(mat, s, nullptr, &note);
      REQUIRE(rows.size() > 60);
      // consolidation: isostatic, p rising in equal steps to the lateral stress
      for (int k = 1; k <= 50; ++k) {
        CHECK(rows[k].p_x == Approx(lat * k / 50).epsilon(1e-9));
        CHECK(rows[k].p_z == Approx(lat * k / 50).epsilon(1e-9));
      }
      // then the lateral stress held while p_z rises above it, to a critical state before p_max
      for (std::size_t k = 51; k < rows.size(); ++k) {
        CHECK(rows[k].p_x == Approx(lat).epsilon(1e-9));
        CHECK(rows[k].p_y == Approx(lat).epsilon(1e-9));
      }
      CHECK(rows.back().p_z > 1.5 * lat);
      CHECK(rows.back().p_z < s.p_max);
      CHECK(note.find("critical state") != std::string::npos);
    }
  }
}

TEST_CASE("stress-ratio control stops at the limit state it cannot pass", "[robustness][point]") {
  // p_x = p_y = 0.5 p_z: tau / p = 0.61 lies above the top of the iso-levels of this model's
  // loose powder from p_z ~ 0.3 GPa on; no state carries it there, the path ends with a note
  const NanopowderMaterial mat(fixture("model_refine_truth.json"));
  PointSettings s;
  s.control = PointControl::stress_ratio;
  s.stress_ratio = 0.5;
  s.p_max = 1.0;
  std::string note;
  const std::vector<PointRow> rows = run_point(mat, s, nullptr, &note);
  INFO(note);
  REQUIRE(rows.size() > 10);
  CHECK(note.find("limit state") != std::string::npos);
  CHECK(rows.back().p_z < s.p_max);
  // every row on the imposed ratio: to 1e-11 where the Newton converges, to 1e-3 of the step's
  // largest target where the implicit rule's response jumps between roots (p_z 0.02-0.05 GPa here)
  int exact = 0;
  for (std::size_t k = 1; k < rows.size(); ++k) {
    CHECK(std::fabs(rows[k].p_x - 0.5 * rows[k].p_z) <= 2e-3 * std::max(rows[k].p_z, 1e-3));  // p_x and p_z each within 1e-3
    exact += std::fabs(rows[k].p_x - 0.5 * rows[k].p_z) <= 1e-9 * rows[k].p_z;
  }
  CHECK(exact > int(rows.size()) / 2);
  // the isostatic path of the same model has no such limit
  s.stress_ratio = 1.0;
  s.unload = false;
  note.clear();
  CHECK(run_point(mat, s, nullptr, &note).back().p_z == Approx(1.0).epsilon(1e-9));
  CHECK(note.empty());
}

TEST_CASE("a nearly isotropic compaction makes a weak fabric: noise deviators give smooth returns", "[robustness][reverse]") {
  // An isostatic finite-element part compacts with deviators of its rounding, tau ~ 1e-10 p. The
  // fabric followed their unit direction: a random unit fabric, and tau_load ~ 0. The next noise
  // deviator against it put the state on the reverse surface (h near its floor): with the
  // implicit rule, from this state with increments perturbed by 1e-4, 650 iterations per update,
  // 180 of 200 in the lagged fallback, the stress jumping by 4.7 % (the isostatic cylinder's Newton
  // stalled at p = 0.085 GPa). The fabric now follows q n with q = tau / (1e-4 p) below 1
  // (material.cpp, kFabricFullDeviator). Model: calibrated.json (reverse loading, `loading`).
  const std::string src = NANOPRESS_SOURCE_DIR;
  const ModelParameters model = read_model_file(src + "/data/models/calibrated.json");
  REQUIRE(model.reverse.active());
  const FlowDirection rule = GENERATE(FlowDirection::implicit, FlowDirection::secant);
  CAPTURE(rule == FlowDirection::secant ? "secant" : "implicit");
  UpdateOptions options;
  options.flow_direction = rule;
  const NanopowderMaterial mat(model, options);
  // isotropic compaction by d eps = -0.02 / 3 per component, each increment perturbed by 1e-10
  // of its size (a deterministic pattern) to rho = 0.47, as the cylinder's quadrature points
  MaterialState s = mat.initial_state(0.24), next;
  const Vector6 iso = (Vector6() << 1, 1, 1, 0, 0, 0).finished() * (-0.02 / 3.0);
  auto perturbed = [&](double size, int k) {
    Vector6 d = iso;
    for (int j = 0; j < 6; ++j) d[j] += size * 0.02 * std::sin(1.0 + 7.3 * k + 2.1 * j);
    return d;
  };
  for (int k = 0; s.density < 0.47; ++k) {
    REQUIRE(mat.update(s, perturbed(1e-10, k), next, nullptr).success);
    s = next;
  }
  const Vector6 sigma = to_mandel(s.stress);
  CHECK(tau_norm(sigma) < 1e-8 * pressure(sigma));
  CHECK(s.fabric.norm() < 1e-2);  // (1 before: a unit vector in the noise's direction)
  MaterialState base;
  REQUIRE(mat.update(s, iso, base, nullptr).success);
  long iterations = 0;
  int lagged = 0;
  double largest = 0.0;
  for (int k = 0; k < 100; ++k) {
    MaterialState out;
    Matrix6 D;
    const UpdateResult r = mat.update(s, perturbed(1e-4, 1000 + k), out, &D);
    REQUIRE(r.success);
    iterations += r.iterations;
    lagged += r.lagged_direction;
    largest = std::max(largest, (out.stress - base.stress).norm() / base.stress.norm());
  }
  INFO("iterations " << iterations << ", lagged " << lagged << ", largest relative stress change " << largest);
  CHECK(iterations <= 100 * 10);  // 6.0 per update measured (650 before)
  CHECK(lagged == 0);
  CHECK(largest < 1e-3);  // the perturbation's own size: 1.0e-4 (4.7e-2 before)
}
