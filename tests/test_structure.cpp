// The initial structure: density, no overlaps, one connected cluster spanning the cell, isotropy.
#include <catch2/catch.hpp>

#include "nanopress/dem/aggregation.hpp"
#include "nanopress/dem/compaction.hpp"
#include "nanopress/dem/structure_analysis.hpp"
#include "test_helpers.hpp"

using namespace nanopress::dem;
using namespace nanopress::dem::testing;
using Catch::Detail::Approx;

TEST_CASE("aggregation builds one isotropic, homogeneous cluster at rho0", "[structure]") {
  const Material m;
  AggregationSettings a;
  a.particles = 1000;
  a.seed = 11;
  System sys(m, 0.5);
  const AggregationResult res = aggregate(a, sys.particles, sys.cell);
  CHECK(res.bonds.size() == a.particles - 1);  // a tree of sticking events
  CHECK(sys.density() == Approx(0.24).epsilon(1e-12));
  sys.rebuild_list();
  const EvaluationSummary s = sys.evaluate();
  // no pair overlaps by more than rounding: the walk stops exactly at contact
  CHECK(s.max_overlap < 1e-9);
  const StructureReport rep = analyse_structure(sys.particles, sys.cell, res.bonds);
  CHECK(rep.clusters == 1);
  CHECK(rep.largest_cluster == a.particles);
  // a tree has no loop, so it cannot wrap around the cell; the loops that make the cluster span
  // appear when relaxation closes further contacts (next test)
  CHECK(rep.spanning_dimensions == 0);
  CHECK(rep.coordination == Approx(2.0 * 999 / 1000));
  // isotropy: every diagonal fabric component near 1/3; the statistical error with ~1000
  // contacts is about 0.01 per component
  for (int k : {0, 4, 8}) CHECK(rep.fabric[k] == Approx(1.0 / 3.0).margin(0.04));
  for (int k : {1, 2, 5}) CHECK(std::fabs(rep.fabric[k]) < 0.04);
  // homogeneity: particle counts per 1/64 of the cell scatter like a random (Poisson) placement
  CHECK(rep.density_cv < 2.0 / std::sqrt(1000.0 / 64));
}

TEST_CASE("structure analysis finds separate clusters and non-spanning chains", "[structure]") {
  Material m;
  m.adhesion = false;
  // a straight chain along x that closes on itself through the boundary, and an isolated pair
  std::vector<Vec3> x;
  const double box = 49.5;
  for (int i = 0; i < 5; ++i) x.push_back({i * 9.9 + 1.0, 10.0, 10.0});
  x.push_back({10.0, 30.0, 30.0});
  x.push_back({19.9, 30.0, 30.0});
  System sys = make_system(m, box, x);
  sys.evaluate();
  const StructureReport rep = analyse_structure(sys.particles, sys.cell, sys.list);
  CHECK(rep.clusters == 2);
  CHECK(rep.largest_cluster == 5);
  CHECK(rep.spanning_dimensions == 1);
  CHECK(rep.fabric[0] == Approx(1.0));
}

TEST_CASE("the relaxed initial structure is still one spanning cluster", "[structure]") {
  CompactionSettings s;
  s.particles = 300;
  s.seed = 2;
  CompactionRun run(s);
  run.initialize();
  const StructureReport& rep = run.state().initial_structure;
  CHECK(rep.clusters == 1);
  CHECK(rep.spanning_dimensions == 3);
  CHECK(rep.coordination >= 2.0 * 299 / 300);
  CHECK(run.curve().front().residual <= s.relaxation.force_tolerance);
  CHECK(run.system().density() == Approx(0.24));
  CHECK(run.curve().front().bonded_fraction < 0.5);
}
