// Two- and three-particle checks of the assembled contact model: equilibrium overlap, Newton's
// third law, balance of angular momentum, history rotation, sliding and moment caps.
#include <catch2/catch.hpp>

#include <algorithm>

#include "nanopress/dem/random.hpp"
#include "test_helpers.hpp"

using namespace nanopress::dem;
using namespace nanopress::dem::testing;
using Catch::Detail::Approx;

TEST_CASE("an isolated pair held by f_a,max relaxes to the overlap 0.0845 nm, unbonded", "[pair]") {
  const Material m;
  System sys = make_system(m, 60.0, {{25.0, 30.0, 30.0}, {35.0, 30.0, 30.0}});
  RelaxationSettings rs;
  rs.force_tolerance = 1e-8;
  rs.torque_tolerance = 1e-8;
  const RelaxationResult res = relax(sys, rs, sys.evaluate());
  REQUIRE(res.converged);
  const Vec3 r = sys.cell.minimum_image({sys.particles.sx[0], sys.particles.sy[0], sys.particles.sz[0]},
                                        {sys.particles.sx[1], sys.particles.sy[1], sys.particles.sz[1]});
  const double h = m.diameter - norm(r);
  CHECK(h == Approx(0.0845).margin(5e-5));
  CHECK(res.summary.contacts == 1);
  CHECK(res.summary.bonded == 0);  // 0.0845 < dr_ch = 0.1: touching pairs do not bond at zero load
  // the textbook prefactor would put the pair at 0.114 nm, deep enough to bond
  Material tb;
  tb.normal_law = NormalLaw::paper_textbook;
  tb.bonds = false;  // with bonds, FIRE's overshoot bonds the pair and it rests on the unloading line
  System sys2 = make_system(tb, 60.0, {{25.0, 30.0, 30.0}, {35.0, 30.0, 30.0}});
  REQUIRE(relax(sys2, rs, sys2.evaluate()).converged);
  const Vec3 r2 = sys2.cell.minimum_image({sys2.particles.sx[0], 0.5, 0.5}, {sys2.particles.sx[1], 0.5, 0.5});
  CHECK(tb.diameter - norm(r2) == Approx(0.114).margin(5e-4));
}

namespace {
/// Three overlapping spheres in a big cell, with random rotations applied, so that tangential
/// forces, twisting and rolling moments are all non-zero.
System loaded_triplet(const Material& m, std::uint64_t seed) {
  System sys = make_system(m, 80.0, {{40.0, 40.0, 40.0}, {49.7, 40.3, 40.0}, {44.6, 48.5, 40.4}});
  sys.evaluate();  // creates the contacts
  Random rng(seed);
  Particles& p = sys.particles;
  for (std::size_t i = 0; i < p.size(); ++i) {
    p.dphix[i] = 0.02 * (rng.uniform() - 0.5);
    p.dphiy[i] = 0.02 * (rng.uniform() - 0.5);
    p.dphiz[i] = 0.02 * (rng.uniform() - 0.5);
    p.sx[i] += 0.002 * (rng.uniform() - 0.5) / 80.0;
    p.sy[i] += 0.002 * (rng.uniform() - 0.5) / 80.0;
  }
  sys.evaluate();
  return sys;
}
}  // namespace

TEST_CASE("three particles: Newton's third law and balance of angular momentum", "[pair]") {
  const Material m;
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    System sys = loaded_triplet(m, seed);
    Vec3 total_force{0, 0, 0}, total_moment{0, 0, 0};
    double scale = 0;
    for (std::size_t i = 0; i < 3; ++i) {
      const Vec3 f = force(sys, i), t = torque(sys, i);
      const Vec3 x{sys.particles.sx[i] * 80.0, sys.particles.sy[i] * 80.0, sys.particles.sz[i] * 80.0};
      const Vec3 xf = cross(x, f);
      for (int a = 0; a < 3; ++a) {
        total_force[a] += f[a];
        total_moment[a] += xf[a] + t[a];
      }
      scale = std::max(scale, norm(f));
      CHECK(norm(t) > 0.0);
    }
    CHECK(norm(total_force) < 1e-12 * scale);
    CHECK(norm(total_moment) < 1e-10 * scale * 80.0);
  }
}

namespace {
/// The list of `sys` with every entry held by the other member, its history seen from there.
NeighborList swapped_list(const System& sys) {
  struct Entry {
    std::int32_t i, j;
    ContactHistory h;
  };
  std::vector<Entry> entries;
  for (std::size_t e = 0; e < sys.list.size(); ++e)
    entries.push_back({sys.list.second[e], sys.list.first[e], sys.list.history[e].reversed()});
  std::sort(entries.begin(), entries.end(),
            [](const Entry& a, const Entry& b) { return a.i != b.i ? a.i < b.i : a.j < b.j; });
  const std::size_t n = sys.size();
  NeighborList l;
  l.row_begin.assign(n + 1, 0);
  l.as_second_begin.assign(n + 1, 0);
  for (const Entry& en : entries) {
    ++l.row_begin[std::size_t(en.i) + 1];
    ++l.as_second_begin[std::size_t(en.j) + 1];
    l.first.push_back(en.i);
    l.second.push_back(en.j);
    l.history.push_back(en.h);
  }
  for (std::size_t k = 0; k < n; ++k) {
    l.row_begin[k + 1] += l.row_begin[k];
    l.as_second_begin[k + 1] += l.as_second_begin[k];
  }
  l.as_second_entry.resize(entries.size());
  std::vector<std::int32_t> fill(l.as_second_begin.begin(), l.as_second_begin.end() - 1);
  for (std::size_t e = 0; e < entries.size(); ++e) l.as_second_entry[std::size_t(fill[std::size_t(l.second[e])]++)] = std::int32_t(e);
  return l;
}
}  // namespace

TEST_CASE("a pair held by the other member, with its history reversed, gives the same forces to the bit",
          "[pair][history]") {
  // What lets a run file written with another ownership rule resume exactly (run_file.cpp).
  for (std::uint64_t seed : {1u, 2u}) {
    System a = loaded_triplet(Material{}, seed);  // tangential, twisting and rolling history set
    NeighborList flipped = swapped_list(a);
    System b = a;
    Random rng(seed + 10);
    for (std::size_t k = 0; k < a.size(); ++k) {  // one more increment on the stored history
      const double d[4] = {0.004 * (rng.uniform() - 0.5), 0.004 * (rng.uniform() - 0.5), 0.004 * (rng.uniform() - 0.5),
                           0.002 * (rng.uniform() - 0.5) / 80.0};
      for (System* s : {&a, &b}) {
        s->particles.dphix[k] = d[0];
        s->particles.dphiy[k] = d[1];
        s->particles.dphiz[k] = d[2];
        s->particles.sz[k] += d[3];
      }
    }
    const EvaluationSummary ea = a.field().evaluate(a.particles, a.cell, a.list);
    const EvaluationSummary eb = b.field().evaluate(b.particles, b.cell, flipped);
    REQUIRE(ea.contacts == 3);
    CHECK(eb.contacts == 3);
    for (std::size_t k = 0; k < a.size(); ++k)
      for (int c = 0; c < 3; ++c) {
        CHECK(force(a, k)[c] == force(b, k)[c]);
        CHECK(torque(a, k)[c] == torque(b, k)[c]);
        CHECK(std::fabs(torque(a, k)[c]) > 0.0);
      }
    for (int c = 0; c < 9; ++c) CHECK(eb.stress[c] == Approx(ea.stress[c]).epsilon(1e-14).margin(1e-18));
  }
}

TEST_CASE("tangential history follows a rigid rotation of the pair", "[pair][history]") {
  Material m;
  m.twisting = m.rolling = false;
  m.friction = 10.0;  // stay elastic
  System sys = make_system(m, 60.0, {{25.1, 30.0, 30.0}, {34.9, 30.0, 30.0}});
  sys.evaluate();
  Particles& p = sys.particles;
  p.sy[0] += 0.01 / 60.0;  // tangential displacement 0.01 nm along y
  sys.evaluate();
  const auto tangential_force = [&]() {
    const Vec3 r = sys.cell.minimum_image({p.sx[0], p.sy[0], p.sz[0]}, {p.sx[1], p.sy[1], p.sz[1]});
    const Vec3 n{r[0] / norm(r), r[1] / norm(r), r[2] / norm(r)};
    const Vec3 f = force(sys, 0);
    const double fn = dot(f, n);
    return Vec3{f[0] - fn * n[0], f[1] - fn * n[1], f[2] - fn * n[2]};
  };
  const double ft0 = norm(tangential_force());
  REQUIRE(ft0 > 0.0);
  // rotate the pair rigidly by 30 degrees about z through its centre, in small increments
  const double angle = M_PI / 6.0;
  const int parts = 300;
  for (int k = 0; k < parts; ++k) {
    const double d = angle / parts;
    const double cx = 0.5 * (p.sx[0] + p.sx[1]) * 60.0, cy = 0.5 * (p.sy[0] + p.sy[1]) * 60.0;
    for (int i = 0; i < 2; ++i) {
      const double x = p.sx[i] * 60.0 - cx, y = p.sy[i] * 60.0 - cy;
      p.sx[i] = (cx + std::cos(d) * x - std::sin(d) * y) / 60.0;
      p.sy[i] = (cy + std::sin(d) * x + std::cos(d) * y) / 60.0;
      p.dphiz[i] = d;
    }
    sys.evaluate();
  }
  const Vec3 ft = tangential_force();
  // first-order update of the relative motion: the error is O(angle^3) per increment, 3e-4 here
  CHECK(norm(ft) == Approx(ft0).epsilon(1e-3));
  // the tangential force turned with the pair: it is still along the rotated y direction
  CHECK(std::fabs(ft[2]) < 1e-9 * ft0);
}

TEST_CASE("sliding caps |f_t| at mu f_e and keeps only the elastic part", "[pair][history]") {
  Material m;
  m.twisting = m.rolling = false;
  System sys = make_system(m, 60.0, {{25.04, 30.0, 30.0}, {34.96, 30.0, 30.0}});  // h = 0.08: unbonded
  sys.evaluate();
  Particles& p = sys.particles;
  p.sy[0] += 0.05 / 60.0;  // ten times the elastic limit
  const EvaluationSummary s = sys.evaluate();
  REQUIRE(s.bonded == 0);
  const auto tangential_force = [&]() {
    const Vec3 r = sys.cell.minimum_image({p.sx[0], p.sy[0], p.sz[0]}, {p.sx[1], p.sy[1], p.sz[1]});
    const Vec3 n{r[0] / norm(r), r[1] / norm(r), r[2] / norm(r)};
    const Vec3 f = force(sys, 0);
    const double fn = dot(f, n);
    return norm({f[0] - fn * n[0], f[1] - fn * n[1], f[2] - fn * n[2]});
  };
  const double h = m.diameter - std::hypot(9.92, 0.05);
  const double fe = laws::elastic_force(laws::ElasticCoefficients(m), h);
  CHECK(tangential_force() == Approx(m.friction * fe).epsilon(1e-9));
  // moving back by the elastic displacement only brings the tangential force to (nearly) zero
  const double elastic = m.friction * fe / laws::tangential_stiffness(m, laws::contact_radius(h, m.diameter));
  p.sy[0] -= elastic / 60.0;
  sys.evaluate();
  CHECK(tangential_force() < 1e-3 * m.friction * fe);
}

TEST_CASE("twisting and rolling moments saturate at their limits, bonds lift the mu-limit", "[pair][moments]") {
  Material m;
  m.tangential = false;
  System sys = make_system(m, 60.0, {{25.04, 30.0, 30.0}, {34.96, 30.0, 30.0}});  // h = 0.08: unbonded
  sys.evaluate();
  Particles& p = sys.particles;
  const double h = 0.08, a = laws::contact_radius(h, m.diameter);
  const double fe = laws::elastic_force(laws::ElasticCoefficients(m), h);
  p.dphix[0] = 1.0;  // large twist about the normal (x)
  sys.evaluate();
  CHECK(std::fabs(p.tx[0]) == Approx(laws::twisting_limit(m, a, fe, false)).epsilon(1e-9));
  CHECK(p.tx[1] == Approx(-p.tx[0]));
  p.dphiy[0] = 1.0;  // large bending about y
  sys.evaluate();
  CHECK(std::fabs(p.ty[0]) == Approx(laws::rolling_limit(a, fe)).epsilon(1e-9));
  // small twist stays elastic: M = k_p theta
  System small = make_system(m, 60.0, {{25.04, 30.0, 30.0}, {34.96, 30.0, 30.0}});
  small.evaluate();
  small.particles.dphix[0] = 1e-4;
  small.evaluate();
  CHECK(-small.particles.tx[0] == Approx(laws::twisting_stiffness(m, a) * 1e-4).epsilon(1e-9));
  // a bonded contact twists up to the strength limit (pi/2) a^3 sigma_b instead of mu M(a)
  System bonded = make_system(m, 60.0, {{25.1, 30.0, 30.0}, {34.9, 30.0, 30.0}});  // h = 0.2: bonds
  const EvaluationSummary s = bonded.evaluate();
  REQUIRE(s.bonded == 1);
  bonded.particles.dphix[0] = 1.0;
  bonded.evaluate();
  const double ab = laws::contact_radius(0.2, m.diameter);
  CHECK(std::fabs(bonded.particles.tx[0]) == Approx(laws::twisting_limit(m, ab, 0.0, true)).epsilon(1e-9));
}

TEST_CASE("contact history survives neighbour-list rebuilds unchanged", "[pair][history]") {
  const Material m;
  System sys = make_system(m, 60.0, {{25.1, 30.0, 30.0}, {34.9, 30.0, 30.0}, {30.0, 38.6, 30.0}});
  sys.evaluate();
  Particles& p = sys.particles;
  p.sy[0] += 0.004 / 60.0;
  p.dphiz[2] = 0.003;
  p.dphix[1] = 0.002;
  sys.evaluate();
  std::vector<std::pair<std::pair<int, int>, ContactHistory>> before;
  for (std::size_t e = 0; e < sys.list.size(); ++e)
    if (sys.list.history[e].flags) before.push_back({{sys.list.first[e], sys.list.second[e]}, sys.list.history[e]});
  REQUIRE(before.size() == 3);
  const Vec3 f_before = force(sys, 0);
  sys.rebuild_list();
  sys.rebuild_list();
  std::size_t found = 0;
  for (std::size_t e = 0; e < sys.list.size(); ++e)
    for (const auto& [pair, h] : before)
      if (pair.first == sys.list.first[e] && pair.second == sys.list.second[e]) {
        ++found;
        const ContactHistory& g = sys.list.history[e];
        CHECK(g.flags == h.flags);
        CHECK(g.r_min == h.r_min);
        CHECK(g.twist == h.twist);
        for (int a = 0; a < 3; ++a) {
          CHECK(g.slide[a] == h.slide[a]);
          CHECK(g.roll[a] == h.roll[a]);
        }
      }
  CHECK(found == 3);
  sys.evaluate();  // nothing moved: same forces
  for (int a = 0; a < 3; ++a) CHECK(force(sys, 0)[a] == Approx(f_before[a]).epsilon(1e-12));
}

TEST_CASE("pulling a bonded pair apart ends bond and contact at r = d_g", "[pair][bond]") {
  Material m;
  m.adhesion = false;  // isolate the elastic/bond law
  m.bond_unloading = BondUnloading::to_zero;  // the reading whose force vanishes at r_min + dr_ch
  System sys = make_system(m, 60.0, {{25.1, 30.0, 30.0}, {34.9, 30.0, 30.0}});  // h = 0.2: bonds
  EvaluationSummary s = sys.evaluate();
  REQUIRE(s.bonded == 1);
  Particles& p = sys.particles;
  const double fe = laws::elastic_force(laws::ElasticCoefficients(m), 0.2);
  p.sx[1] += 0.05 / 60.0;  // stretch by half of dr_ch: linear branch
  sys.evaluate();
  CHECK(-p.fx[0] == Approx(0.5 * fe));
  p.sx[1] += 0.1 / 60.0;  // past r_min + dr_ch: partial destruction, no force, still bonded
  s = sys.evaluate();
  CHECK(p.fx[0] == Approx(0.0).margin(1e-9));
  CHECK(s.bonded == 1);
  p.sx[1] += 0.06 / 60.0;  // r = 10.01 > d_g: complete destruction
  s = sys.evaluate();
  CHECK(s.contacts == 0);
  CHECK(s.bonded == 0);
  p.sx[1] -= 0.11 / 60.0;  // back into contact at h = 0.1: a fresh contact with its own memory
  s = sys.evaluate();
  CHECK(s.contacts == 1);
  CHECK(-p.fx[0] == Approx(laws::elastic_force(laws::ElasticCoefficients(m), 0.1)).epsilon(1e-9));
}

TEST_CASE("default bond reading (hertz-slope): a stretched bond unloads with the slope of (4) at r_min", "[pair][bond]") {
  Material m;
  m.adhesion = false;
  REQUIRE(m.bond_unloading == BondUnloading::hertz_slope);
  System sys = make_system(m, 60.0, {{25.1, 30.0, 30.0}, {34.9, 30.0, 30.0}});  // h = 0.2: bonds
  REQUIRE(sys.evaluate().bonded == 1);
  const laws::ElasticCoefficients c(m);
  const double fe = laws::elastic_force(c, 0.2), k = laws::elastic_stiffness(c, 0.2);
  Particles& p = sys.particles;
  p.sx[1] += 0.05 / 60.0;
  sys.evaluate();
  CHECK(-p.fx[0] == Approx(fe - 0.05 * k).epsilon(1e-9));
  p.sx[1] -= 0.05 / 60.0;  // back to r_min: the Hertz force again
  sys.evaluate();
  CHECK(-p.fx[0] == Approx(fe).epsilon(1e-9));
}
