// Periodic images, the affine step, the Verlet list under deformation, and the stress of a
// lattice whose Love-formula stress is known by hand.
#include <catch2/catch.hpp>

#include "nanopress/dem/random.hpp"
#include "nanopress/dem/stress.hpp"
#include "test_helpers.hpp"

using namespace nanopress::dem;
using namespace nanopress::dem::testing;
using Catch::Detail::Approx;

TEST_CASE("minimum image picks the nearest periodic copy", "[cell]") {
  PeriodicCell c;
  c.length = {10.0, 20.0, 30.0};
  const Vec3 r = c.minimum_image({0.05, 0.9, 0.5}, {0.95, 0.1, 0.2});
  CHECK(r[0] == Approx(1.0));
  CHECK(r[1] == Approx(-4.0));
  CHECK(r[2] == Approx(9.0));
}

TEST_CASE("a uniform strain changes every pair vector exactly as the strain says", "[cell][affine]") {
  PeriodicCell c;
  c.length = {50.0, 60.0, 70.0};
  Random rng(7);
  std::vector<Vec3> s(40);
  for (auto& v : s) v = {rng.uniform(), rng.uniform(), rng.uniform()};
  const Vec3 d_eps{-0.0005 * 0.3, 0.0005 * 0.1, -0.0005};
  std::vector<Vec3> before;
  for (std::size_t i = 0; i < s.size(); ++i)
    for (std::size_t j = 0; j < i; ++j) before.push_back(c.minimum_image(s[i], s[j]));
  c.deform(d_eps);
  std::size_t k = 0;
  for (std::size_t i = 0; i < s.size(); ++i)
    for (std::size_t j = 0; j < i; ++j, ++k) {
      const Vec3 after = c.minimum_image(s[i], s[j]);
      for (int a = 0; a < 3; ++a) CHECK(after[a] == Approx(before[k][a] * (1.0 + d_eps[a])).epsilon(1e-14));
    }
}

TEST_CASE("the Verlet list holds every pair within the cutoff through deformation and motion", "[cell][list]") {
  const Material m;
  Random rng(3);
  std::vector<Vec3> x(300);
  for (auto& v : x) v = {rng.uniform() * 80.0, rng.uniform() * 80.0, rng.uniform() * 80.0};
  System sys = make_system(m, 80.0, x, 0.5);
  const double rc = sys.field().cutoff();
  std::size_t rebuilds = 0;
  for (int step = 0; step < 200; ++step) {
    sys.deform({-0.002, 0.0005, -0.004});
    for (std::size_t i = 0; i < x.size(); ++i) sys.particles.sx[i] += 0.02 * (rng.uniform() - 0.5) / sys.cell.length[0];
    if (sys.list.needs_rebuild(sys.particles, sys.cell)) {
      sys.rebuild_list();
      ++rebuilds;
    }
    // brute force: every pair closer than the cutoff must be listed
    std::size_t missing = 0;
    const Particles& p = sys.particles;
    for (std::size_t i = 0; i < x.size(); ++i)
      for (std::size_t j = i + 1; j < x.size(); ++j) {
        const Vec3 r = sys.cell.minimum_image({p.sx[i], p.sy[i], p.sz[i]}, {p.sx[j], p.sy[j], p.sz[j]});
        if (norm(r) >= rc) continue;
        const bool row_i = NeighborList::row_holds(i, j, x.size());
        const std::size_t owner = row_i ? i : j, partner = row_i ? j : i;
        bool found = false;
        for (int e = sys.list.row_begin[owner]; e < sys.list.row_begin[owner + 1]; ++e)
          found |= sys.list.second[e] == int(partner);
        missing += !found;
      }
    REQUIRE(missing == 0);
  }
  CHECK(rebuilds > 3);    // the criterion does trigger
  CHECK(rebuilds < 150);  // but not at every step
}

TEST_CASE("each pair has exactly one row, and a cell-ordered chain puts half of every particle's pairs in its row",
          "[cell][list]") {
  for (std::size_t n : {2u, 3u, 4u, 7u, 8u, 4000u}) {
    INFO("n = " << n);
    for (std::size_t i = 0; i < std::min<std::size_t>(n, 64); ++i)
      for (std::size_t j = 0; j < n; ++j)
        if (i != j) REQUIRE(NeighborList::row_holds(i, j, n) != NeighborList::row_holds(j, i, n));
  }
  // A periodic chain, each particle touching the three next labels on both sides: with the rule
  // "row min(i, j)" the first three rows held 6, 5 and 4 pairs and the last three none.
  const std::size_t n = 4000;
  for (std::size_t i = 0; i < n; ++i) {
    int held = 0;
    for (std::size_t d = 1; d <= 3; ++d) {
      held += NeighborList::row_holds(i, (i + d) % n, n);
      held += NeighborList::row_holds(i, (i + n - d) % n, n);
    }
    REQUIRE(held == 3);
  }
}

TEST_CASE("Love stress of a compressed simple cubic lattice is f/a^2 on each axis", "[stress]") {
  Material m;
  m.adhesion = false;
  const double a = 9.9;  // overlap 0.1 nm with each of the 6 face neighbours
  const int k = 4;
  std::vector<Vec3> x;
  for (int i = 0; i < k; ++i)
    for (int j = 0; j < k; ++j)
      for (int l = 0; l < k; ++l) x.push_back({(i + 0.5) * a, (j + 0.5) * a, (l + 0.5) * a});
  System sys = make_system(m, k * a, x);
  const EvaluationSummary s = sys.evaluate();
  const StressInvariants inv = invariants(s.stress);
  const double f = laws::elastic_force(laws::ElasticCoefficients(m), 0.1);
  CHECK(s.contacts == std::size_t(3 * k * k * k));
  CHECK(inv.p_x == Approx(f / (a * a)).epsilon(1e-12));
  CHECK(inv.p_y == Approx(f / (a * a)).epsilon(1e-12));
  CHECK(inv.p_z == Approx(f / (a * a)).epsilon(1e-12));
  CHECK(inv.tau == Approx(0.0).margin(1e-12));
  CHECK(f / (a * a) == Approx(0.24945).epsilon(1e-4));
  // the lattice is in equilibrium: no particle feels a net force
  for (std::size_t i = 0; i < x.size(); ++i) CHECK(norm(force(sys, i)) < 1e-9 * f);
}

TEST_CASE("stress invariants: uniaxial example of the model notes", "[stress]") {
  // p_z = 5, p = 3.9 with p_x = p_y gives tau = |dev| = sqrt(2/3) (p_z - p_x)
  const double pz = 5.0, px = (3 * 3.9 - pz) / 2;
  const StressInvariants inv = invariants({-px, 0, 0, 0, -px, 0, 0, 0, -pz});
  CHECK(inv.p == Approx(3.9));
  CHECK(inv.tau == Approx(1.35).margin(0.005));
}
