// Each contact law against values computed by hand from Eqs. (3)-(7) and the model notes.
#include <catch2/catch.hpp>

#include "nanopress/dem/contact_laws.hpp"
#include "nanopress/dem/strong_bond.hpp"

using namespace nanopress::dem;
using Catch::Detail::Approx;

TEST_CASE("Hamaker attraction (3) matches the model notes", "[laws]") {
  const Material m;
  CHECK(laws::hamaker_raw(m, 10.0) == Approx(18.889).epsilon(1e-4));
  CHECK(laws::hamaker_raw(m, 11.0) == Approx(0.1067).epsilon(1e-3));
  CHECK(laws::hamaker_raw(m, 12.0) == Approx(0.02061).epsilon(1e-3));
  CHECK(laws::hamaker_raw(m, 15.0) == Approx(0.001394).epsilon(1e-3));
  CHECK(m.epsilon == Approx(0.016899).epsilon(1e-4));
}

TEST_CASE("attraction is capped inside contact and switched off smoothly at the cutoff", "[laws]") {
  Material m;
  m.adhesion_cutoff = 12.0;
  m.adhesion_switch_width = 1.0;
  const laws::Attraction fa(m);
  CHECK(fa(9.95) == Approx(fa(10.0)));
  CHECK(fa(9.0) == Approx(18.889).epsilon(1e-4));
  CHECK(fa(11.0) == Approx(laws::hamaker_raw(m, 11.0)));           // switch starts at 11 nm
  CHECK(fa(11.5) == Approx(0.5 * laws::hamaker_raw(m, 11.5)));     // S(1/2) = 1/2
  CHECK(fa(12.0 - 1e-9) == Approx(0.0).margin(1e-12));             // continuous at the cutoff
  CHECK(fa(12.5) == 0.0);
  m.adhesion = false;
  CHECK(laws::Attraction(m)(10.0) == 0.0);
}

TEST_CASE("elastic repulsion (4): printed law, textbook prefactor, plain Hertz", "[laws]") {
  Material m;
  const laws::ElasticCoefficients paper(m);
  CHECK(laws::elastic_force(paper, 0.1) == Approx(24.449).epsilon(2e-5));
  CHECK(laws::elastic_force(paper, 1.0) == Approx(908.84).epsilon(2e-5));
  CHECK(laws::elastic_force(paper, 0.0) == 0.0);
  CHECK(laws::elastic_force(paper, -0.5) == 0.0);
  m.normal_law = NormalLaw::paper_textbook;
  const laws::ElasticCoefficients textbook(m);
  CHECK(laws::elastic_force(textbook, 0.1) == Approx(15.394).margin(5e-4));
  CHECK(laws::elastic_force(textbook, 1.0) == Approx(622.50).margin(5e-3));
  m.normal_law = NormalLaw::hertz;
  const laws::ElasticCoefficients hertz(m);
  // E d^2 (h/d)^{3/2} / (3 (1 - nu^2)) = 38200 * 0.001 / 2.8125
  CHECK(laws::elastic_force(hertz, 0.1) == Approx(13.5822).epsilon(1e-5));
}

TEST_CASE("normal stiffness is the derivative of (4)", "[laws]") {
  const laws::ElasticCoefficients c{Material{}};
  for (double h : {0.01, 0.0845, 0.3, 1.0, 2.0}) {
    const double dh = 1e-6 * h;
    const double fd = (laws::elastic_force(c, h + dh) - laws::elastic_force(c, h - dh)) / (2 * dh);
    CHECK(laws::elastic_stiffness(c, h) == Approx(fd).epsilon(1e-6));
  }
}

TEST_CASE("tangential (5), twisting (6) and rolling (7) stiffnesses and limits by hand", "[laws]") {
  Material m;
  const double h = 0.1, a = laws::contact_radius(h, m.diameter);
  REQUIRE(a == Approx(0.5));
  const double fe = 24.449;
  // 4 E a / ((2 - nu)(1 + nu)) = 4 * 382 * 0.5 / (1.75 * 1.25)
  CHECK(laws::tangential_stiffness(m, a) == Approx(349.2571).epsilon(1e-6));
  CHECK(laws::tangential_limit(m, a, fe, false) == Approx(2.4449));               // mu f_e
  CHECK(laws::tangential_limit(m, a, fe, true) == Approx(M_PI * 0.25 * 7.64));     // pi a^2 sigma_b
  CHECK(laws::tangential_limit(m, a, 1e4, false) == Approx(M_PI * 0.25 * 7.64));  // strength caps first
  // 8 E a^3 / (3 (1 + nu)) = 8 * 382 * 0.125 / 3.75
  CHECK(laws::twisting_stiffness(m, a) == Approx(101.8667).epsilon(1e-6));
  CHECK(laws::twisting_limit(m, a, fe, false) == Approx(0.1 * 3 * M_PI / 16 * fe * a));
  CHECK(laws::twisting_limit(m, a, fe, true) == Approx(0.5 * M_PI * 0.125 * 7.64));
  // (4/3) E a^3 / (1 - nu^2) = 4/3 * 382 * 0.125 / 0.9375
  CHECK(laws::rolling_stiffness(m, a) == Approx(67.9111).epsilon(1e-6));
  CHECK(laws::rolling_limit(a, fe) == Approx(a * fe / 3));
  m.tangential_law = TangentialLaw::mindlin;
  CHECK(laws::tangential_stiffness(m, a) == Approx(0.5 * 349.2571).epsilon(1e-6));
}

TEST_CASE("strong bond: formation, linear unloading, partial and complete destruction", "[laws][bond]") {
  Material m;
  m.bond_unloading = BondUnloading::to_zero;
  const laws::BondParameters b(m);
  const auto fe = [&](double h) { return laws::elastic_force(b.elastic, h); };
  laws::NormalMemory mem{10.0, false};

  SECTION("a shallow contact stays unbonded and elastic") {
    CHECK(laws::normal_elastic_force(b, 9.95, mem) == Approx(fe(0.05)));
    CHECK_FALSE(mem.bonded);
    CHECK(laws::normal_elastic_force(b, 9.98, mem) == Approx(fe(0.02)));  // reversible Hertz
    CHECK(mem.r_min == Approx(9.95));
  }
  SECTION("compression to d_g - dr_ch bonds; stretching unloads linearly to zero at r_min + dr_ch") {
    CHECK(laws::normal_elastic_force(b, 9.9, mem) == Approx(fe(0.1)));
    CHECK(mem.bonded);
    CHECK(laws::normal_elastic_force(b, 9.8, mem) == Approx(fe(0.2)));   // further compression: (4)
    CHECK(mem.r_min == Approx(9.8));
    CHECK(laws::normal_elastic_force(b, 9.85, mem) == Approx(0.5 * fe(0.2)));
    CHECK(mem.r_min == Approx(9.8));
    // beyond r' = r_min + dr_ch: partial destruction, r - r_min stays dr_ch, force zero
    CHECK(laws::normal_elastic_force(b, 9.95, mem) == Approx(0.0).margin(1e-12));
    CHECK(mem.r_min == Approx(9.85));
    CHECK(mem.bonded);
    // back in: the linear branch now starts at the new r_min
    CHECK(laws::normal_elastic_force(b, 9.86, mem) == Approx(0.9 * fe(0.15)));
  }
  SECTION("alternative: unloading with the slope of (4) at r_min carries tension") {
    Material alt;
    alt.bond_unloading = BondUnloading::hertz_slope;
    const laws::BondParameters ba(alt);
    laws::NormalMemory m2{10.0, false};
    laws::normal_elastic_force(ba, 9.9, m2);
    REQUIRE(m2.bonded);
    const double k = laws::elastic_stiffness(ba.elastic, 0.1);
    CHECK(laws::normal_elastic_force(ba, 9.95, m2) == Approx(fe(0.1) - k * 0.05));
    CHECK(laws::normal_elastic_force(ba, 9.98, m2) < 0.0);  // a shallow bond carries tension
  }
  SECTION("third reading: r_min stays at the bond point, deeper compression is reversible") {
    Material alt;
    alt.bond_unloading = BondUnloading::reversible;
    const laws::BondParameters br(alt);
    laws::NormalMemory m4{10.0, false};
    laws::normal_elastic_force(br, 9.9, m4);  // bonds here
    REQUIRE(m4.bonded);
    CHECK(laws::normal_elastic_force(br, 9.5, m4) == Approx(fe(0.5)));
    CHECK(m4.r_min == Approx(9.9));
    CHECK(laws::normal_elastic_force(br, 9.7, m4) == Approx(fe(0.3)));  // back along (4)
    CHECK(laws::normal_elastic_force(br, 9.95, m4) == Approx(0.5 * fe(0.1)));
    CHECK(laws::normal_elastic_force(br, 9.99, m4) == Approx(0.1 * fe(0.1)));
    CHECK(m4.r_min == Approx(9.9));  // the bond point only moves beyond r_min + dr_ch = d_g
  }
  SECTION("bonds switched off: never bonded") {
    Material off;
    off.bonds = false;
    const laws::BondParameters bo(off);
    laws::NormalMemory m3{10.0, false};
    laws::normal_elastic_force(bo, 9.5, m3);
    CHECK_FALSE(m3.bonded);
    CHECK(laws::normal_elastic_force(bo, 9.7, m3) == Approx(fe(0.3)));
  }
}

TEST_CASE("bulk term of Eq. (4): the series matches -(x + ln(1 - x)) on both sides of its switch", "[laws]") {
  // reference: the series itself in long double, 200 terms (the closed form cancels badly at small x)
  for (double x : {1e-8, 1e-4, 0.01, 0.03, 0.049999, 0.05, 0.050001, 0.1, 0.3}) {
    long double sum = 0, power = (long double)x;
    for (int k = 2; k <= 200; ++k) {
      power *= x;
      sum += power / k;
    }
    CHECK(nanopress::dem::laws::bulk_term(x) == Approx(double(sum)).epsilon(1e-14));
  }
}
