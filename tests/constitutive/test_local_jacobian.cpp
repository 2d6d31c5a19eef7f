// The return's hand-derived residual and Jacobian (constitutive/src/local_jacobian.hpp) against
// the dual-number residual it replaces in the Newton (local_problem.hpp), on every branch.
#include <catch2/catch.hpp>
#include <cmath>
#include <random>
#include <string>

#include "local_jacobian.hpp"
#include "local_jacobian_reverse.hpp"
#include "test_helpers_material.hpp"

using namespace nanopress::constitutive;
using detail::Context;
using detail::History;
using D3 = Dual<3>;
using D9 = Dual<9>;

namespace {

struct Checked {
  long samples = 0;
  unsigned branches = 0;
  double max_residual_error = 0, max_jacobian_error = 0, max_input_error = 0;
};

// With shear hardening, an old offset from 0 to its saturation (a quarter of the draws none),
// applied at the old rho_c = the drawn rho_plast_n as the return leaves it.
void draw_shear_history(const ModelParameters& m, double v, History& h) {
  if (!m.shear.active() || v < 0.25) return;
  h.shear_delta = m.shear.saturation() * (v - 0.25) / 0.75;
  double F, dF;
  m.shear.fade(h.rho_plast_n, F, dF);
  h.shear_applied = h.shear_delta * F;
  h.rho_plast_n += h.shear_applied;
}

// A random evaluation where h follows p (Context::h_of_p): fabric norms, trial directions
// c = n . m across the whole range, reverse limits from 0.005 to twice p_a (the smallest clamp
// the ratio at 0.02), every direction rule, in units of p_a(rho_plast_n).
struct ReverseCase {
  Context c;
  History h;
  double pa0, K, G2, rho_new, p, tau, lam, p_tr, tau_tr, tau_n, rev_c;
};
ReverseCase draw_reverse_case(const ModelParameters& m, const YieldSurface& surface, std::mt19937_64& rng,
                              std::uniform_real_distribution<double>& u) {
  constexpr double pi = 3.14159265358979323846;
  ReverseCase rc{detail::make_context(m, surface), History{}, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  Context& c = rc.c;
  History& h = rc.h;
  const int dir = int(3 * u(rng));
  c.direction = dir == 0 ? Context::Direction::step : dir == 1 ? Context::Direction::held : Context::Direction::state;
  c.h_of_p = true;
  h.rho_plast_n = 0.4 + 0.34 * u(rng);
  draw_shear_history(m, u(rng), h);
  const double pa0 = surface.apex().p_a_GPa(h.rho_plast_n), K = 20 * pa0 * std::pow(100.0, u(rng));
  rc.pa0 = pa0;
  rc.K = K;
  rc.G2 = K * (0.1 + 1.9 * u(rng));
  rc.rho_new = 0.3 + 0.5 * u(rng);
  rc.p = pa0 * (-0.3 + 1.7 * u(rng));
  rc.tau = pa0 * 1.2 * u(rng);
  rc.lam = 0.3 * pa0 / K * u(rng);
  rc.p_tr = rc.p + pa0 * (-0.3 + 1.3 * u(rng));
  rc.tau_tr = rc.tau + pa0 * (0.05 + 1.3 * u(rng));
  const double theta = pi * (2 * u(rng) - 1), r = pa0 * 0.3 * u(rng);
  h.p_n = rc.p - r * std::cos(theta);
  rc.tau_n = std::max(0.0, rc.tau - r * std::sin(theta));
  h.tau_n = rc.tau_n;
  const double held = pi * (2 * u(rng) - 1);
  h.dir_p = std::cos(held);
  h.dir_tau = std::sin(held);
  c.scale = std::max(pa0, std::fabs(rc.p_tr));
  c.rev_m2 = u(rng);
  rc.rev_c = std::sqrt(c.rev_m2) * (2 * u(rng) - 1);
  // down to 0.005 p_a: ratio = limit / tau_f reaches its clamp 0.02 (tau_f <~ 1.4 p_a)
  c.rev_limit = pa0 * 0.005 * std::pow(400.0, u(rng));
  return rc;
}

// Random points (p, tau, lambda) with random inputs and histories, in units of p_a(rho_plast_n):
// p from tension through beyond the apex, stress paths of every angle (and receding ones), e^p
// of both signs, rho_plast_n inside and outside the calibrated range.
Checked compare_on(const ModelParameters& m, std::uint64_t seed, long samples) {
  const YieldSurface surface(m);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  constexpr double pi = 3.14159265358979323846;
  Checked out;
  for (long n = 0; n < samples; ++n) {
    Context c = detail::make_context(m, surface);
    const int dir = int(3 * u(rng));
    c.direction = dir == 0 ? Context::Direction::step : dir == 1 ? Context::Direction::held : Context::Direction::state;
    History h;
    h.rho_plast_n = 0.4 + 0.34 * u(rng);
    draw_shear_history(m, u(rng), h);
    // moduli 20 ... 2000 p_a (a compact is stiff against its apex pressure), so that rho_plast
    // moves by at most a few hundredths
    const double pa0 = surface.apex().p_a_GPa(h.rho_plast_n), K = 20 * pa0 * std::pow(100.0, u(rng));
    const double G2 = K * (0.1 + 1.9 * u(rng)), rho_new = 0.3 + 0.5 * u(rng);
    const double p = pa0 * (-0.3 + 1.7 * u(rng)), tau = pa0 * 1.2 * u(rng), lam = 0.3 * pa0 / K * u(rng);
    const double p_tr = p + pa0 * (-0.3 + 1.3 * u(rng)), tau_tr = tau + pa0 * (-0.3 + 1.3 * u(rng));
    const double theta = pi * (2 * u(rng) - 1), r = pa0 * 0.3 * u(rng);
    h.p_n = p - r * std::cos(theta);
    h.tau_n = tau - r * std::sin(theta);
    const double held = pi * (2 * u(rng) - 1);
    h.dir_p = std::cos(held);
    h.dir_tau = std::sin(held);
    c.scale = std::max(pa0, std::fabs(p_tr));

    const detail::LocalOut<D3> d = detail::residual<D3, double>(c, h, D3::variable(p, 0), D3::variable(tau, 1),
                                                               D3::variable(lam, 2), p_tr, tau_tr, K, G2, rho_new, h.tau_n);
    if (!(std::isfinite(d.R[0].v) && std::isfinite(d.R[1].v) && std::isfinite(d.R[2].v))) continue;
    detail::LocalEval a;
    detail::residual_jacobian(c, h, p, tau, lam, p_tr, tau_tr, K, G2, rho_new, h.tau_n, a);
    // with the input derivatives (the consistent tangent's evaluation): the same R and J, and B
    // against the dual residual with the six inputs as variables too
    detail::LocalEval ai;
    detail::residual_jacobian<true>(c, h, p, tau, lam, p_tr, tau_tr, K, G2, rho_new, h.tau_n, ai);
    // reusing the transcendental values of an evaluation at the same point changes no bit
    detail::LocalEval reused;
    detail::residual_jacobian<true>(c, h, p, tau, lam, p_tr, tau_tr, K, G2, rho_new, h.tau_n, reused, &a);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 6; ++j) CHECK(reused.B[i][j] == ai.B[i][j]);
    CHECK(reused.R[2] == ai.R[2]);
    CHECK(reused.J[2][0] == ai.J[2][0]);
    const detail::LocalOut<D9> d9 = detail::residual<D9>(
        c, h, D9::variable(p, 0), D9::variable(tau, 1), D9::variable(lam, 2), D9::variable(p_tr, 3),
        D9::variable(tau_tr, 4), D9::variable(K, 5), D9::variable(G2, 6), D9::variable(rho_new, 7),
        D9::variable(h.tau_n, 8));
    for (int i = 0; i < 3; ++i) {
      CHECK(ai.R[i] == a.R[i]);
      // the same to the last bit, but where the shear offset's tau column is added to both
      // (instantiations may contract its products differently)
      for (int j = 0; j < 3; ++j)
        CHECK(ai.J[i][j] == Approx(a.J[i][j]).epsilon(m.shear.active() ? 1e-13 : 0.0).margin(0.0));
      // each column in units of its input: dR / d ln y for the moduli and rho_new, dR / (p_a dy)
      // for the stresses, so that columns of very different size are judged alike
      const double unit[6] = {pa0, pa0, K, G2, rho_new, pa0};
      double row = 1.0;
      for (int j = 0; j < 6; ++j) row = std::max(row, std::fabs(d9.R[i].d[3 + j] * unit[j]));
      for (int j = 0; j < 6; ++j) {
        const double ej = std::fabs(ai.B[i][j] - d9.R[i].d[3 + j]) * unit[j] / row;
        out.max_input_error = std::max(out.max_input_error, ej);
        if (!(ej < 1e-9)) {
          INFO("sample " << n << " row " << i << " input " << j << ": hand " << ai.B[i][j] << ", dual "
                         << d9.R[i].d[3 + j] << ", branches " << ai.branches);
          CHECK(ej < 1e-9);
        }
      }
    }
    ++out.samples;
    out.branches |= a.branches;
    CHECK(a.rho_plast == Approx(d.rho_plast.v).epsilon(1e-14));
    CHECK(a.p_a == Approx(d.p_a).epsilon(1e-12));  // FMA contraction differs
    CHECK(a.omega == Approx(d.omega.v).epsilon(1e-12).margin(1e-13));
    for (int i = 0; i < 3; ++i) {
      double row = 1.0;
      for (int j = 0; j < 3; ++j) row = std::max(row, std::fabs(d.R[i].d[j]));
      const double er = std::fabs(a.R[i] - d.R[i].v) / (1.0 + std::fabs(d.R[i].v));
      out.max_residual_error = std::max(out.max_residual_error, er);
      CHECK(er < 1e-12);
      for (int j = 0; j < 3; ++j) {
        const double ej = std::fabs(a.J[i][j] - d.R[i].d[j]) / row;
        out.max_jacobian_error = std::max(out.max_jacobian_error, ej);
        if (!(ej < 1e-9)) {
          INFO("sample " << n << " row " << i << " col " << j << ": hand " << a.J[i][j] << ", dual " << d.R[i].d[j]
                         << ", branches " << a.branches);
          CHECK(ej < 1e-9);
        }
      }
    }
  }
  return out;
}

}  // namespace

TEST_CASE("return residual: the hand-derived Jacobian and input derivatives equal the dual-number ones on every branch",
          "[return]") {
  const std::string src = NANOPRESS_SOURCE_DIR;
  unsigned all = 0;
  long total = 0;
  for (const std::string& file : {src + "/tests/data/paper_model_fixture.json", src + "/data/models/calibrated.json",
                                  src + "/tests/data/model_steep_cap_small.json",
                                  src + "/tests/data/model_odd_calibrated.json",
                                  src + "/tests/data/model_shear_hardening.json"}) {
    const Checked c = compare_on(read_model_file(file), 7, 20000);
    INFO(file << ": " << c.samples << " samples, largest residual error " << c.max_residual_error
              << ", Jacobian error " << c.max_jacobian_error << ", input-derivative error " << c.max_input_error);
    CHECK(c.samples > 19000);
    all |= c.branches;
    total += c.samples;
  }
  // every branch of the residual visited at least once
  for (unsigned bit = 0; bit < 13; ++bit) {
    INFO("branch bit " << bit << " never visited in " << total << " samples");
    CHECK((all & (1u << bit)) != 0);
  }
}

TEST_CASE("return residual where h follows p: the hand-composed Jacobian, input derivatives and h gradient equal the "
          "dual-number ones",
          "[return]") {
  // Context::h_of_p (`yield.reverse.reference = loading`): local_jacobian_reverse.hpp against the
  // template on Dual<9> with (p, tau, lambda, p_tr, tau_tr, K, 2G, rho_new, c) as variables, the
  // way material.cpp used it before, on draw_reverse_case()'s evaluations.
  const std::string src = NANOPRESS_SOURCE_DIR;
  long total = 0, clamped = 0, unit_h = 0;
  double max_error = 0;
  for (const std::string& file : {src + "/data/models/calibrated.json", src + "/tests/data/model_steep_cap_small.json",
                                  src + "/tests/data/paper_model_fixture.json",
                                  src + "/tests/data/model_shear_hardening.json"}) {
    const ModelParameters m = read_model_file(file);
    const YieldSurface surface(m);
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (long n = 0; n < 20000; ++n) {
      ReverseCase rc = draw_reverse_case(m, surface, rng, u);
      Context& c = rc.c;
      History& h = rc.h;
      const double pa0 = rc.pa0, K = rc.K, G2 = rc.G2, rho_new = rc.rho_new, p = rc.p, tau = rc.tau, lam = rc.lam;
      const double p_tr = rc.p_tr, tau_tr = rc.tau_tr, tau_n = rc.tau_n, rev_c = rc.rev_c;
      const detail::LocalOut<D9> d = detail::residual<D9>(
          c, h, D9::variable(p, 0), D9::variable(tau, 1), D9::variable(lam, 2), D9::variable(p_tr, 3),
          D9::variable(tau_tr, 4), D9::variable(K, 5), D9::variable(G2, 6), D9::variable(rho_new, 7), D9(tau_n),
          D9::variable(rev_c, 8));
      if (!(std::isfinite(d.R[0].v) && std::isfinite(d.R[1].v) && std::isfinite(d.R[2].v) && d.h.v > 0)) continue;
      detail::ReverseEval a;
      detail::residual_jacobian_reverse(c, h, p, tau, lam, p_tr, tau_tr, K, G2, rho_new, tau_n, rev_c, a);
      // the Newton's evaluation without the input partials: the same R and J to the last bits
      // (with shear hardening to 1e-10 relative, 1e-11 in R: h's own solve starts from the linear
      // prediction of the last h solved (History::h_start) and stops at a residual at rounding or
      // a settled step of 1e-13 h, so the two evaluations may stop at neighbouring iterates)
      detail::ReverseEval plain;
      detail::residual_jacobian_reverse<false>(c, h, p, tau, lam, p_tr, tau_tr, K, G2, rho_new, tau_n, rev_c, plain);
      const double same = m.shear.active() ? 1e-10 : 1e-14;
      for (int i = 0; i < 3; ++i) {
        CHECK(plain.e.R[i] == Approx(a.e.R[i]).epsilon(same).margin(m.shear.active() ? 1e-11 : 1e-300));
        for (int j = 0; j < 3; ++j)
          CHECK(plain.e.J[i][j] == Approx(a.e.J[i][j]).epsilon(10 * same).margin(same * (1.0 + std::fabs(a.e.J[i][j]))));
      }
      CHECK(plain.e.h == Approx(a.e.h).epsilon(1e-12));  // h solved to ~1e-13 with shear hardening
      ++total;
      if (d.h.v == 1.0) ++unit_h;
      if (std::fabs(d.h.d[0]) == 0.0 && d.h.v != 1.0) ++clamped;
      CHECK(a.e.h == Approx(d.h.v).epsilon(1e-12));  // with shear hardening h is solved to 1e-13 (solve_reverse_h)
      CHECK(a.e.rho_plast == Approx(d.rho_plast.v).epsilon(1e-14));
      CHECK(a.e.omega == Approx(d.omega.v).epsilon(1e-11).margin(1e-12));
      // h's gradient: x = (p, tau, lambda) then the six inputs, in units of each variable
      const double unit[9] = {pa0, pa0, pa0 / K, pa0, pa0, K, G2, rho_new, 1.0};
      const double hg[9] = {a.h_p, a.h_t, 0, a.h_y[0], a.h_y[1], a.h_y[2], a.h_y[3], a.h_y[4], a.h_y[5]};
      for (int j = 0; j < 9; ++j) {
        const double e = std::fabs(hg[j] - d.h.d[j]) * unit[j];
        max_error = std::max(max_error, e);
        if (!(e < 1e-9)) {
          INFO(file << " sample " << n << " dh/d" << j << ": hand " << hg[j] << ", dual " << d.h.d[j]);
          CHECK(e < 1e-9);
        }
      }
      for (int i = 0; i < 3; ++i) {
        const double er = std::fabs(a.e.R[i] - d.R[i].v) / (1.0 + std::fabs(d.R[i].v));
        CHECK(er < 1e-12);
        double row = 1.0;
        for (int j = 0; j < 9; ++j) row = std::max(row, std::fabs(d.R[i].d[j] * unit[j]));
        const double hand[9] = {a.e.J[i][0], a.e.J[i][1], a.e.J[i][2], a.e.B[i][0], a.e.B[i][1],
                                a.e.B[i][2], a.e.B[i][3], a.e.B[i][4], a.e.B[i][5]};
        for (int j = 0; j < 9; ++j) {
          const double e = std::fabs(hand[j] - d.R[i].d[j]) * unit[j] / row;
          max_error = std::max(max_error, e);
          if (!(e < 1e-9)) {
            INFO(file << " sample " << n << " row " << i << " variable " << j << ": hand " << hand[j] << ", dual "
                      << d.R[i].d[j] << ", branches " << a.e.branches);
            CHECK(e < 1e-9);
          }
        }
      }
    }
  }
  INFO(total << " samples, " << unit_h << " with h = 1, " << clamped << " with the ratio clamped, largest error "
             << max_error * 1e12 << "e-12");
  CHECK(total > 50000);
  CHECK(unit_h > 100);   // where phi <= 0 or g <= 0 (beyond the apex, tension)
  CHECK(total - unit_h > 40000);
  CHECK(clamped > 100);  // the ratio's clamp branch (h's partials in p and rho_plast vanish there)
}

TEST_CASE("return residual where h follows p: a condensed evaluation gives the solved one's residual and Jacobian",
          "[return]") {
  // Context::h_condense_below (material.cpp's kHCondenseBelow, 1e-8, for either flow rule): where
  // the solve of h = H(p, rho_plast(h)) from its linear prediction would take a first step below
  // 1e-8 h, the evaluation stays at the prediction and corrects R by dR/dh times that step. An evaluation at x sets the prediction
  // (History::h_start and its gradient); at x + dx, |dx| from 1e-7 to 1e-3 p_a, the condensed
  // evaluation is compared with the solved one from the same prediction.
  const std::string src = NANOPRESS_SOURCE_DIR;
  long condensed = 0, not_condensed = 0, corrected = 0;
  double largest_correction = 0, largest_error = 0;
  for (const std::string& file : {src + "/data/models/calibrated.json", src + "/tests/data/model_shear_hardening.json"}) {
    const ModelParameters m = read_model_file(file);
    REQUIRE(m.shear.active());
    const YieldSurface surface(m);
    std::mt19937_64 rng(17);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (long n = 0; n < 20000; ++n) {
      ReverseCase rc = draw_reverse_case(m, surface, rng, u);
      if (!detail::shear_hardening_on(rc.c, rc.h)) continue;
      detail::LocalEval first;
      detail::residual_jacobian_reverse<false>(rc.c, rc.h, rc.p, rc.tau, rc.lam, rc.p_tr, rc.tau_tr, rc.K, rc.G2,
                                               rc.rho_new, rc.tau_n, rc.rev_c, first, nullptr);
      if (!(std::isfinite(first.R[0]) && std::isfinite(first.R[1]) && std::isfinite(first.R[2]))) continue;
      const double d = rc.pa0 * 1e-7 * std::pow(1e4, u(rng)), a = 2 * u(rng) - 1, b = 2 * u(rng) - 1;
      const double p = rc.p + d * a, tau = std::max(0.0, rc.tau + d * b), lam = rc.lam * (1 + 1e-3 * d / rc.pa0);
      // both from the prediction the first evaluation left (History::h_start is mutable)
      const History from_first = rc.h;
      History solved_h = from_first, condensed_h = from_first;
      Context condensing = rc.c;
      condensing.h_condense_below = 1e-8;
      History plain_h = from_first;
      detail::ReverseEval solved, cond;
      detail::residual_jacobian_reverse(rc.c, solved_h, p, tau, lam, rc.p_tr, rc.tau_tr, rc.K, rc.G2, rc.rho_new,
                                        rc.tau_n, rc.rev_c, solved);
      detail::residual_jacobian_reverse(condensing, condensed_h, p, tau, lam, rc.p_tr, rc.tau_tr, rc.K, rc.G2,
                                        rc.rho_new, rc.tau_n, rc.rev_c, cond);
      // the Newton's own evaluation (no input partials), into a buffer that held another one
      detail::LocalEval plain = first;
      detail::residual_jacobian_reverse<false>(condensing, plain_h, p, tau, lam, rc.p_tr, rc.tau_tr, rc.K, rc.G2,
                                               rc.rho_new, rc.tau_n, rc.rev_c, plain, nullptr);
      if (!(std::isfinite(solved.e.R[0]) && std::isfinite(solved.e.R[1]) && std::isfinite(solved.e.R[2]))) continue;
      REQUIRE(solved.e.h_step == 0.0);
      CHECK(plain.h_step == cond.e.h_step);
      CHECK(plain.h == cond.e.h);
      for (int i = 0; i < 3; ++i) {
        CHECK(plain.R[i] == Approx(cond.e.R[i]).epsilon(1e-14).margin(1e-15));
        for (int j = 0; j < 3; ++j) CHECK(plain.J[i][j] == Approx(cond.e.J[i][j]).epsilon(1e-12).margin(1e-12));
      }
      // the next prediction starts where the solved one does (its h_start is the root it found)
      CHECK(condensed_h.h_start == Approx(solved_h.h_start).epsilon(1e-13));
      if (cond.e.h_step == 0.0) {
        // not condensed: solved to rounding at the prediction, or by the Newton from its first step
        ++not_condensed;
        CHECK(cond.e.h == Approx(solved.e.h).epsilon(1e-13));
        for (int i = 0; i < 3; ++i) CHECK(cond.e.R[i] == Approx(solved.e.R[i]).epsilon(1e-12).margin(1e-12));
        continue;
      }
      ++condensed;
      CHECK(std::fabs(cond.e.h_step) <= 1e-8 * cond.e.h / (1 - 1e-8));
      // the solved h stops at a residual at rounding or at a settled step whose residual is below
      // 1e-12 (newton_reverse_h): 4e-14 apart at most here
      CHECK(cond.e.h == Approx(solved.e.h).epsilon(1e-13));
      for (int i = 0; i < 3; ++i) {
        // R in units of the scale, as the Newton's test of 1e-11 reads it (2.4e-13 apart at most
        // here, what the solved h's own stop leaves); without the correction the condensed R
        // would be off by dR/dh h_step, steps up to 1e-8 h
        const double e = std::fabs(cond.e.R[i] - solved.e.R[i]);
        largest_error = std::max(largest_error, e);
        CHECK(e < 1e-12 * (1.0 + std::fabs(solved.e.R[i])));
        double row = 1.0;
        for (int j = 0; j < 3; ++j) row = std::max(row, std::fabs(solved.e.J[i][j]));
        // J and B at the predicted h: off by dJ/dh h_step, up to 1e-5 of the row's largest entry
        // on these random states (where the ratio's clamp or the apex is near), which only
        // slows the Newton's quadratic convergence by as much
        for (int j = 0; j < 3; ++j) CHECK(std::fabs(cond.e.J[i][j] - solved.e.J[i][j]) < 1e-4 * row);
        for (int j = 0; j < 6; ++j) CHECK(std::fabs(cond.e.B[i][j] - solved.e.B[i][j]) < 1e-4 * row);
      }
      for (int j = 0; j < 6; ++j) CHECK(std::fabs(cond.h_y[j] - solved.h_y[j]) < 1e-4 * (1 + std::fabs(solved.h_y[j])));
      const double step = std::fabs(cond.e.h_step);
      largest_correction = std::max(largest_correction, step);
      if (step > 1e-10) ++corrected;
    }
  }
  INFO(condensed << " condensed evaluations, " << not_condensed << " not, " << corrected
                 << " with a step above 1e-10 h (largest "
                 << largest_correction << "), largest residual difference " << largest_error);
  CHECK(condensed > 2000);
  CHECK(not_condensed > 100);
  CHECK(corrected > 200);
  CHECK(largest_correction > 1e-10);
}
