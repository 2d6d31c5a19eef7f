// The predicted start of a return (ReturnStart with its sensitivity, material.hpp): the root's
// sensitivity to the strain increment is the derivative of the roots (central differences), and
// a return started from the prediction ends on the root it would have found without it, in fewer
// Newton iterations than from the root alone. And the return's other shortcut of session 28: along
// the fabric the reverse scale is held instead of solved, continuously with the solved one.
#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "test_helpers_material.hpp"

using namespace nanopress::constitutive;
using namespace nanopress::constitutive::testing;

namespace {

struct Case {
  std::string name;
  ModelParameters model;
  FlowDirection rule;
};

std::vector<Case> cases() {
  const std::string models = std::string(NANOPRESS_SOURCE_DIR) + "/data/models/";
  return {
      {"paper fixture, secant", paper_model(), FlowDirection::secant},
      {"paper fixture, implicit", paper_model(), FlowDirection::implicit},
      // reverse loading with h(p) and shear hardening: the sensitivity's fabric rows and h's chain
      {"calibrated_secant.json, secant", read_model_file(models + "calibrated_secant.json"), FlowDirection::secant},
      {"calibrated.json, implicit", read_model_file(models + "calibrated.json"), FlowDirection::implicit},
  };
}

/// states on the surface along DEM-like processes, each with its next loading increment and, for
/// the sheared ones, an unloading increment that yields in reverse
struct Point {
  MaterialState s;
  Vector6 de;
};

std::vector<Point> points(const NanopowderMaterial& mat) {
  std::vector<Point> out;
  const double kappas[][2] = {{1, 1}, {0.5, 1}, {0, 1}, {0, 0.5}, {0, 0}, {0, -0.3}};
  for (const auto& k : kappas)
    for (double pz : {0.08, 0.5, 2.5}) {
      const MaterialState s = process_state(mat, k[0], k[1], pz);
      out.push_back({s, diagonal_increment(k[0], k[1], 1.0, -0.001)});
      if (k[0] != 1.0) out.push_back({s, diagonal_increment(k[0], k[1], 1.0, 0.003)});
    }
  return out;
}

}  // namespace

TEST_CASE("a root's sensitivity to the strain increment is the derivative of the roots", "[return][start]") {
  for (const Case& c : cases()) {
    UpdateOptions o;
    o.flow_direction = c.rule;
    const NanopowderMaterial mat(c.model, o);
    int checked = 0;
    for (const Point& pt : points(mat)) {
      MaterialState n;
      Matrix6 D;
      const UpdateResult r = mat.update(pt.s, pt.de, n, &D);
      REQUIRE(r.success);
      if (!r.has_root) continue;
      REQUIRE(r.has_root_sensitivity);
      // without a tangent there is no linearisation to give
      MaterialState n2;
      CHECK_FALSE(mat.update(pt.s, pt.de, n2, nullptr).has_root_sensitivity);
      // central differences at h = 1e-7 of the increment: truncation and rounding ~1e-7; where
      // the roots curve strongly (the implicit rule next to its cone edge: 0:1 at 0.08 GPa with
      // data/models/calibrated.json of session 33, d tau / d eps_xx = 17 with a third derivative
      // that leaves 0.7 % at h = 1.4e-7 and 1e-5 at 1.4e-9), at h / 10 and h / 100 too: an error of
      // the sensitivity stays as h falls, truncation does not
      // (a point is skipped where the first h crosses a branch; a smaller h that does is not used)
      bool smooth = true;
      double worst = std::numeric_limits<double>::infinity();
      for (double h : {1e-7 * pt.de.norm() / 0.001, 1e-8 * pt.de.norm() / 0.001, 1e-9 * pt.de.norm() / 0.001}) {
        double worst_h = 0.0;
        for (int j = 0; j < 6 && smooth; ++j) {
          double x[2][3];
          for (int side = 0; side < 2; ++side) {
            Vector6 d = pt.de;
            d[j] += side == 0 ? h : -h;
            MaterialState m;
            const UpdateResult u = mat.update(pt.s, d, m, nullptr);
            smooth = smooth && u.success && u.has_root && u.substeps == 1;
            std::copy(u.root, u.root + 3, x[side]);
          }
          for (int i = 0; i < 3 && smooth; ++i) {
            const double fd = (x[0][i] - x[1][i]) / (2 * h);
            const double scale = std::max({std::fabs(r.root[0]), std::fabs(r.root[1]), 1e-3}) / 0.001;
            worst_h = std::max(worst_h, std::fabs(r.root_sensitivity[i][j] - fd) / scale);
          }
        }
        if (!smooth) {
          if (std::isfinite(worst)) smooth = true;  // the larger h's value stands
          break;
        }
        worst = std::min(worst, worst_h);
        if (worst < 2e-5) break;
      }
      if (!smooth) continue;
      INFO(c.name << ": p " << pressure(pt.s.stress) << " GPa, increment " << pt.de.transpose());
      CHECK(worst < 2e-5);
      ++checked;
    }
    INFO(c.name);
    // the 15 anisotropic loading points, and where the model yields in reverse its sheared
    // unloadings too
    CHECK(checked >= (c.model.reverse.active() ? 20 : 15));
  }
}

TEST_CASE("a return from the predicted root ends on the root, in fewer iterations than from the root alone",
          "[return][start]") {
  for (const Case& c : cases()) {
    UpdateOptions o;
    o.flow_direction = c.rule;
    const NanopowderMaterial mat(c.model, o);
    long from_root = 0, from_prediction = 0;
    int compared = 0;
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (const Point& pt : points(mat)) {
      MaterialState n;
      Matrix6 D;
      const UpdateResult r = mat.update(pt.s, pt.de, n, &D);
      REQUIRE(r.success);
      ReturnStart predicted, root_only;
      if (!predicted.set_from(r, pt.de)) continue;
      REQUIRE(predicted.has_sensitivity);
      std::copy(r.root, r.root + 3, root_only.root);
      for (int trial = 0; trial < 4; ++trial) {
        // a global Newton's correction: every component changed by up to 1 %
        Vector6 changed = pt.de;
        for (int j = 0; j < 6; ++j) changed[j] *= 1.0 + 0.01 * u(rng);
        MaterialState a, b;
        const UpdateResult ra = mat.update(pt.s, changed, a, &D, &root_only);
        const UpdateResult rb = mat.update(pt.s, changed, b, &D, &predicted);
        REQUIRE(ra.success);
        REQUIRE(rb.success);
        INFO(c.name << ": p " << pressure(pt.s.stress) << " GPa, increment " << pt.de.transpose());
        const Vector6 sa = to_mandel(a.stress), sb = to_mandel(b.stress);
        CHECK((sa - sb).norm() <= 1e-9 * std::max(sa.norm(), 1e-6));
        CHECK(std::fabs(a.density_plast - b.density_plast) <= 1e-12);
        from_root += ra.iterations;
        from_prediction += rb.iterations;
        ++compared;
      }
    }
    INFO(c.name << ": " << compared << " returns, Newton iterations from the root " << from_root
                << ", from the prediction " << from_prediction);
    CHECK(compared >= 60);
    CHECK(double(from_prediction) < 0.85 * double(from_root));
  }
}

TEST_CASE("a predicted start without a sensitivity is the root, and a non-finite prediction leaves the root",
          "[return][start]") {
  ReturnStart s;
  s.root[0] = 0.3;
  s.root[1] = 0.1;
  s.root[2] = 0.002;
  Vector6 de = Vector6::Zero();
  de[2] = -0.001;
  double x[3];
  s.predicted(de, x);
  CHECK(x[0] == 0.3);
  CHECK(x[1] == 0.1);
  CHECK(x[2] == 0.002);
  // hand values: S = rows (1, 0, ...), (0, 2, ...), (0, 0, 3, ...) at d_eps_root = 0
  s.has_sensitivity = true;
  s.sensitivity[0][0] = 1.0;
  s.sensitivity[1][1] = 2.0;
  s.sensitivity[2][2] = 3.0;
  de << 0.01, 0.02, 0.03, 0.0, 0.0, 0.0;
  s.predicted(de, x);
  CHECK(x[0] == Approx(0.31));
  CHECK(x[1] == Approx(0.14));
  CHECK(x[2] == Approx(0.092));
  s.sensitivity[0][0] = std::numeric_limits<double>::infinity();
  s.predicted(de, x);  // non-finite: the root itself
  CHECK(x[0] == 0.3);
  CHECK(x[2] == 0.002);
}

TEST_CASE("a return along the fabric (h held) and one a hair off it (h(p) solved) agree", "[return][reverse]") {
  // material.cpp skips the reverse scale's solve where the trial deviator lies along the fabric
  // (gap |m|^2 - c^2 below 1e-14 |m|^2, c >= 0), where h = 1 at every pressure. A fabric turned
  // by 1e-6 rad off the trial direction (gap 1e-12 |m|^2) takes the full return with h(p): the
  // response must be continuous across that switch, stress and tangent. Against the fabric
  // (unloading, c < 0) the gap vanishes too but h follows p: no shortcut there, the same check.
  const std::string models = std::string(NANOPRESS_SOURCE_DIR) + "/data/models/";
  for (const FlowDirection rule : {FlowDirection::secant, FlowDirection::implicit}) {
    UpdateOptions o;
    o.flow_direction = rule;
    const NanopowderMaterial mat(read_model_file(models + (rule == FlowDirection::secant ? "calibrated_secant.json"
                                                                                             : "calibrated.json")),
                                 o);
    int compared = 0;
    const double kappas[][2] = {{0.5, 1}, {0, 1}, {0, 0}, {0, -0.3}};
    for (const auto& k : kappas)
      for (double pz : {0.1, 1.0})
        for (const double sign : {-1.0, 1.0}) {  // loading along the fabric, unloading against it
          const MaterialState s = process_state(mat, k[0], k[1], pz);
          const Vector6 de = diagonal_increment(k[0], k[1], 1.0, sign < 0 ? -0.001 : 0.003);
          const Vector6 m = s.fabric;
          REQUIRE(m.norm() > 0.0);
          // a deviatoric direction across the fabric, turned about by 1e-6 rad
          Vector6 q = Vector6::Zero();
          q[3] = 1.0;  // a shear component: across the diagonal fabric
          MaterialState turned = s;
          turned.fabric = m + 1e-6 * m.norm() * q;
          MaterialState a, b;
          Matrix6 Da, Db;
          const UpdateResult ra = mat.update(s, de, a, &Da), rb = mat.update(turned, de, b, &Db);
          REQUIRE(ra.success);
          REQUIRE(rb.success);
          if (!ra.plastic || !rb.plastic) continue;
          INFO("process " << k[0] << ":" << k[1] << ", p_z " << pz << (sign < 0 ? ", loading" : ", unloading"));
          const Vector6 sa = to_mandel(a.stress), sb = to_mandel(b.stress);
          CHECK((sa - sb).norm() <= 1e-9 * sa.norm());
          CHECK(std::fabs(a.density_plast - b.density_plast) <= 1e-10);
          CHECK((Da - Db).norm() <= 1e-6 * Da.norm());
          ++compared;
        }
    CHECK(compared >= 10);
  }
}
