// Each formula of the calibration against a hand-computed case.
#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "nanopress/constitutive/calibration_formulas.hpp"
#include "nanopress/constitutive/elasticity.hpp"

using namespace nanopress::constitutive;
using namespace nanopress::constitutive::calibration;

TEST_CASE("Eq. (9): K = rho dp/drho from the probe", "[calibration][formula]") {
  // step of "1:1" with d eps_ii = -0.001 each: d eps_vol = 0.003, dp = 0.03 GPa -> K = 10 GPa;
  // equivalently rho dp / drho with drho = rho * 0.003.
  CHECK(bulk_modulus_probe_GPa({0.03, 0.03, 0.03}, 0.003) == Approx(10.0));
  // "0:0": only p_z and p_x = p_y differ; K uses the mean.
  CHECK(bulk_modulus_probe_GPa({0.01, 0.01, 0.04}, 0.001) == Approx(20.0));
  CHECK(std::isnan(bulk_modulus_probe_GPa({1, 1, 1}, 0.0)));
}

TEST_CASE("Eq. (11): Poisson's ratio reduces to the paper's forms (11-a), (11-b)", "[calibration][formula]") {
  for (double nu : {0.0, 0.1, 0.25, 0.4}) {
    CHECK(poisson_from_ratio((1 + 3 * nu) / (2 + nu), 0.5, 1.0, 0) == Approx(nu).margin(1e-12));  // "0.5;1"
    CHECK(poisson_from_ratio(2 * nu, 0.0, 1.0, 0) == Approx(nu).margin(1e-12));                  // "0;1"
    CHECK(poisson_from_ratio(nu / (1 - nu), 0.0, 0.0, 0) == Approx(nu).margin(1e-12));           // "0;0"
    CHECK(poisson_from_ratio(3 * nu / (2 - nu), 0.0, 0.5, 0) == Approx(nu).margin(1e-12));       // "0;0.5" x
    CHECK(poisson_from_ratio((1 + nu) / (2 - nu), 0.0, 0.5, 1) == Approx(nu).margin(1e-12));     // "0;0.5" y
  }
  // hand case: "0;0" with dp_x/dp_z = 0.25 gives nu = 0.2
  CHECK(poisson_from_ratio(0.25, 0, 0, 0) == Approx(0.2));
  CHECK(std::isnan(poisson_from_ratio(1.0, 1.0, 1.0, 0)));  // "1;1": undetermined
  CHECK(std::isnan(poisson_from_ratio(1.0, 0.5, 1.0, 1)));  // the y component of "0.5;1"
}

TEST_CASE("Eq. (13): elastic density increment by trapezoids in p", "[calibration][formula]") {
  ElasticParameters K;  // constant K = 10 GPa: k1 = 10/rho would not be constant, so use k2 = 0 and rho = 1
  K.k1_GPa = 10.0;
  K.k2_GPa = 0.0;
  // rho / K = rho / (10 rho) = 0.1 GPa^-1 for any rho: drho_ela = 0.1 p
  const auto d = elastic_density_increment({0.5, 0.6, 0.7}, {0.1, 1.0, 3.0}, K);
  CHECK(d[0] == Approx(0.01));
  CHECK(d[1] == Approx(0.1));
  CHECK(d[2] == Approx(0.3));
  // with the paper's law, one trapezoid by hand
  ElasticParameters paper;
  const double g0 = 0.6 / bulk_modulus_GPa(paper, 0.6), g1 = 0.62 / bulk_modulus_GPa(paper, 0.62);
  const auto e = elastic_density_increment({0.6, 0.62}, {0.0, 0.5}, paper);
  CHECK(e[0] == 0.0);
  CHECK(e[1] == Approx(0.25 * (g0 + g1)));
}

TEST_CASE("Eq. (15): elastic and plastic strain increments", "[calibration][formula]") {
  // d eps = (0, 0, -0.001), dp = (0.01, 0.01, 0.03) GPa, K = 10 GPa:
  // d eps^e = -(1/3000, 1/3000, 1/1000), d eps^p = (1/3000, 1/3000, 0)
  const Vec3 p = plastic_strain_increment({0, 0, -0.001}, {0.01, 0.01, 0.03}, 10.0);
  CHECK(p[0] == Approx(1.0 / 3000));
  CHECK(p[1] == Approx(1.0 / 3000));
  CHECK(p[2] == Approx(0.0).margin(1e-15));
  const auto inv = plastic_invariants({-0.001, -0.001, -0.004});
  CHECK(inv[0] == Approx(0.006));
  CHECK(inv[1] == Approx(std::sqrt(2 * 0.001 * 0.001 + 0.002 * 0.002)));
}

TEST_CASE("Eq. (16): coaxial p_y", "[calibration][formula]") {
  // d eps^p = (0, -0.5, -1): p_y = (0.5/1) p_x + (0.5/1) p_z
  CHECK(coaxial_p_y({0, -0.5, -1}, 2.0, 4.0) == Approx(3.0));
  // equal rates along y and z: p_y = p_z
  CHECK(coaxial_p_y({0, -1, -1}, 2.0, 4.0) == Approx(4.0));
  // a stress state exactly coaxial with the rates: dev p proportional to dev rates
  const Vec3 r{-0.2, -0.5, -1.0};
  const double m = (r[0] + r[1] + r[2]) / 3, pm = 3.0, c = -2.0;  // p_i = pm + c (r_i - m)
  CHECK(coaxial_p_y(r, pm + c * (r[0] - m), pm + c * (r[2] - m)) == Approx(pm + c * (r[1] - m)));
}

TEST_CASE("Eq. (21): omega from v, n, t", "[calibration][formula]") {
  const double s = std::sqrt(0.5);
  // n along tau, t along p, v at 45 degrees: v = (n + t)/|.| with omega = 1/2
  CHECK(omega_eq21({s, s}, {0, 1}, {1, 0}) == Approx(0.5));
  // v = n: associated, omega = 0; v = t: omega = 1
  CHECK(omega_eq21({0.6, 0.8}, {0.6, 0.8}, {1, 0}) == Approx(0.0).margin(1e-15));
  CHECK(omega_eq21({1, 0}, {0.6, 0.8}, {1, 0}) == Approx(1.0));
  // v parallel to 0.3 n + 0.7 t for arbitrary unit n, t
  const std::array<double, 2> n{0.8, 0.6}, t{0.9805806756909202, 0.19611613513818404};
  const double vx = 0.3 * n[0] + 0.7 * t[0], vy = 0.3 * n[1] + 0.7 * t[1], h = std::hypot(vx, vy);
  CHECK(omega_eq21({vx / h, vy / h}, n, t) == Approx(0.7));
  CHECK(std::isnan(omega_eq21({1, 0}, {1, 0}, {1, 0})));  // uniform compression: 0/0
}

TEST_CASE("Eq. (22) from flow directions: exact recovery, and an outside-the-cone point does not drag it",
          "[calibration][formula]") {
  // Points made by the material's rule from omega = 0.7 - 0.8 tau_p (inside the clamp), with
  // n and t at 10 to 40 degrees apart, as on the DEM's iso-levels.
  std::vector<FlowDirectionPoint> pts;
  for (int k = 0; k < 12; ++k) {
    FlowDirectionPoint q;
    q.tau_p = 0.05 + 0.05 * k;
    const double an = 0.9 + 0.04 * k, at = std::atan(q.tau_p);  // normal steeper than the path
    q.n = {std::cos(an), std::sin(an)};
    q.t = {std::cos(at), std::sin(at)};
    const double w = 0.7 - 0.8 * q.tau_p;
    const double m0 = (1 - w) * q.n[0] + w * q.t[0], m1 = (1 - w) * q.n[1] + w * q.t[1], h = std::hypot(m0, m1);
    q.v = {m0 / h, m1 / h};
    CHECK(flow_direction_misfit(q, 0.7, 0.8) == Approx(0.0).margin(1e-14));
    pts.push_back(q);
  }
  LineFit start;
  start.c0 = 0.3;
  start.c1 = -0.2;
  const LineFit f = fit_omega_to_flow_directions(pts, start, 0.05);
  CHECK(f.c0 == Approx(0.7).margin(1e-5));
  CHECK(-f.c1 == Approx(0.8).margin(1e-5));
  CHECK(f.rms < 1e-4);  // degrees
  CHECK(f.points == 12);
  // One more point whose n and t nearly coincide (2 degrees) and whose v lies 5 degrees outside
  // the cone: Eq. (21) gives it omega = -1.5, and a line through the omegas goes with it.
  FlowDirectionPoint out;
  out.tau_p = 0.15;
  const double at = std::atan(out.tau_p), an = at + 2.0 * M_PI / 180.0, av = an + 3.0 * M_PI / 180.0;
  out.n = {std::cos(an), std::sin(an)};
  out.t = {std::cos(at), std::sin(at)};
  out.v = {std::cos(av), std::sin(av)};
  CHECK(omega_eq21(out.v, out.n, out.t) == Approx(-1.5).epsilon(0.02));
  // the law's omega = 0.58 there puts m 1.2 degrees inside n: v is 4.2 degrees off
  CHECK(std::fabs(flow_direction_misfit(out, 0.7, 0.8)) * 180.0 / M_PI == Approx(4.16).margin(0.05));
  pts.push_back(out);
  const LineFit g = fit_omega_to_flow_directions(pts, start, 0.05);
  CHECK(g.c0 == Approx(0.7).margin(0.02));
  CHECK(-g.c1 == Approx(0.8).margin(0.05));
  // omega2 keeps its lower bound when the directions ask for omega rising with tau_p
  for (FlowDirectionPoint& q : pts) {
    const double w = std::clamp(0.2 + 0.8 * q.tau_p, 0.0, 1.0);
    const double m0 = (1 - w) * q.n[0] + w * q.t[0], m1 = (1 - w) * q.n[1] + w * q.t[1], h = std::hypot(m0, m1);
    q.v = {m0 / h, m1 / h};
  }
  CHECK(-fit_omega_to_flow_directions(pts, start, 0.05).c1 == Approx(0.05));
  CHECK_THROWS_WITH(fit_omega_to_flow_directions({pts[0]}, start, 0.05), Catch::Contains("at least 2 points"));
}

TEST_CASE("yield normal and Eq. (14)", "[calibration][formula]") {
  // at the apex the normal is along p; on the tau axis side it tilts up
  const auto n0 = yield_normal(1.0, 0.0, 1.0, 0.4, 0.2);
  CHECK(n0[0] == Approx(1.0));
  CHECK(n0[1] == Approx(0.0).margin(1e-15));
  // tau at x = 0.5: p_a (t1 + t2/2) sqrt(1/2)
  CHECK(yield_tau_GPa(0.5, 1.0, 0.4, 0.2) == Approx(0.5 * std::sqrt(0.5)));
  // the normal is perpendicular to the iso-line: finite-difference tangent
  const double p = 0.6, h = 1e-6, ta = yield_tau_GPa(p, 1.0, 0.4, 0.2), tb = yield_tau_GPa(p + h, 1.0, 0.4, 0.2);
  const auto n = yield_normal(p, ta, 1.0, 0.4, 0.2);
  CHECK(n[0] * h + n[1] * (tb - ta) == Approx(0.0).margin(1e-9));
}

TEST_CASE("fits: line, K(rho) law, isotonic", "[calibration][formula]") {
  const LineFit f = fit_line({1, 2, 3}, {3, 5, 7}, "test");
  CHECK(f.c0 == Approx(1.0));
  CHECK(f.c1 == Approx(2.0));
  CHECK_THROWS_WITH(fit_line({1}, {1}, "tau1(rho_plast)"),
                    "tau1(rho_plast): a straight-line fit needs at least 2 points, got 1");
  ElasticParameters e;  // paper law
  std::vector<double> rho, K;
  for (double r = 0.3; r <= 0.75; r += 0.01) rho.push_back(r), K.push_back(bulk_modulus_GPa(e, r));
  const BulkLawFit b = fit_bulk_law(rho, K);
  CHECK(b.k1_GPa == Approx(10.987).epsilon(1e-4));
  CHECK(b.k2_GPa == Approx(0.638).epsilon(1e-3));
  CHECK(b.k3 == Approx(5.744).epsilon(1e-4));
  const auto iso = isotonic_increasing({1, 3, 2, 4});
  CHECK(iso == std::vector<double>{1, 2.5, 2.5, 4});
}

TEST_CASE("Nelder-Mead finds the minimum of the Rosenbrock valley, of a shifted quadratic and on a bound",
          "[calibration][formula]") {
  int used = 0;
  auto rosenbrock = [](const std::vector<double>& x) {
    return 100 * std::pow(x[1] - x[0] * x[0], 2) + std::pow(1 - x[0], 2);
  };
  const auto [x, v] = nelder_mead_min(rosenbrock, {-1.2, 1.0}, {0.1, 0.1}, 2000, 1e-14, 1e-8, &used);
  CHECK(x[0] == Approx(1.0).margin(1e-5));
  CHECK(x[1] == Approx(1.0).margin(1e-5));
  CHECK(v < 1e-10);
  CHECK(used < 2000);  // stopped on its tolerances
  // four unknowns, different scales; the budget is respected exactly
  auto quadratic = [](const std::vector<double>& y) {
    const double c[4] = {0.3, -2.0, 5.0, 0.01}, w[4] = {1, 10, 0.1, 1000};
    double s = 0;
    for (int i = 0; i < 4; ++i) s += w[i] * (y[i] - c[i]) * (y[i] - c[i]);
    return s;
  };
  const auto [y, fy] = nelder_mead_min(quadratic, {0, 0, 0, 0}, {0.5, 0.5, 0.5, 0.05}, 3000, 1e-16, 1e-9, &used);
  CHECK(y[0] == Approx(0.3).margin(1e-5));
  CHECK(y[1] == Approx(-2.0).margin(1e-5));
  CHECK(y[2] == Approx(5.0).margin(1e-4));
  CHECK(y[3] == Approx(0.01).margin(1e-6));
  CHECK(fy < 1e-9);
  const auto [z, fz] = nelder_mead_min(quadratic, {0, 0, 0, 0}, {0.5, 0.5, 0.5, 0.05}, 37, 0, 0, &used);
  CHECK(used == 37);
  CHECK(fz < quadratic({0, 0, 0, 0}));
  // +inf outside x0 >= 0.5: the minimum on the bound
  auto bounded = [&](const std::vector<double>& p) {
    return p[0] < 0.5 ? std::numeric_limits<double>::infinity() : quadratic({p[0], -2, 5, 0.01});
  };
  const auto [b, fb] = nelder_mead_min(bounded, {1.0, 0, 0, 0}, {0.2, 0, 0, 0}, 500, 1e-14, 1e-9, &used);
  CHECK(b[0] == Approx(0.5).margin(1e-4));
  CHECK(std::isfinite(fb));
}
