// A tiny compaction: thread-count independence and checkpoint/resume equality.
#include <catch2/catch.hpp>
#include <omp.h>

#include <hdf5.h>

#include <cmath>
#include <cstdio>
#include <utility>

#include "nanopress/dem/hdf5_io.hpp"
#include "nanopress/dem/run_file.hpp"

using namespace nanopress::dem;
using Catch::Detail::Approx;

namespace {
CompactionSettings tiny() {
  CompactionSettings s;
  s.process = Process{0.5, 1.0};
  s.particles = 300;
  s.seed = 5;
  s.strain_step = 0.01;  // coarse: a few steps reach contact-rich states
  s.max_steps = 12;
  s.relaxation.max_iterations = 3000;
  return s;
}

std::vector<CurveRow> run_steps(const CompactionSettings& s, int threads) {
  omp_set_num_threads(threads);
  CompactionRun run(s);
  run.initialize();
  while (run.advance()) {
  }
  omp_set_num_threads(omp_get_num_procs());
  return run.curve();
}

/// Runs `steps` strain steps of `s` from the start and writes the run file to `path`.
void write_checkpoint_after(const CompactionSettings& s, int steps, const std::string& path) {
  CompactionRun first(s);
  first.initialize();
  for (int k = 0; k < steps; ++k) first.advance();
  write_run_file(path, first, "test");
}

void require_same(const std::vector<CurveRow>& a, const std::vector<CurveRow>& b) {
  REQUIRE(a.size() == b.size());
  const auto& cols = curve_columns();
  for (std::size_t r = 0; r < a.size(); ++r)
    for (std::size_t k = 0; k < cols.size(); ++k) {
      if (std::string(cols[k].name) == "seconds") continue;
      INFO("row " << r << " column " << cols[k].name);
      CHECK(curve_value(a[r], k) == curve_value(b[r], k));
    }
}
}  // namespace

TEST_CASE("a tiny compaction gives the same curve with 1 and 2 threads", "[compaction]") {
  const auto one = run_steps(tiny(), 1);
  const auto two = run_steps(tiny(), 2);
  REQUIRE(one.size() == 13);
  CHECK(one.back().p_z > 0.0);       // it did compress into contact
  CHECK(one.back().density > 0.24);
  require_same(one, two);
}

TEST_CASE("checkpoint and resume reproduce the uninterrupted run", "[compaction][checkpoint]") {
  const CompactionSettings s = tiny();
  const auto whole = run_steps(s, 2);
  const std::string path = "test_checkpoint_resume.h5";
  write_checkpoint_after(s, 5, path);
  CompactionRun resumed(s);
  read_run_file(path, resumed);
  CHECK(resumed.state().step == 5);
  while (resumed.advance()) {
  }
  require_same(whole, resumed.curve());
  std::remove(path.c_str());

  // a checkpoint from other settings is refused, naming the difference
  CompactionSettings other = s;
  other.p_max = 3.0;
  {
    CompactionRun a(s);
    a.initialize();
    write_run_file(path, a, "test");
  }
  CompactionRun b(other);
  CHECK_THROWS_WITH(read_run_file(path, b), Catch::Contains("pmax_GPa"));
  std::remove(path.c_str());
}

TEST_CASE("bad settings are refused before any work", "[compaction][input]") {
  CompactionSettings s = tiny();
  s.particles = 1;
  CHECK_THROWS_WITH(CompactionRun(s), Catch::Contains("particles"));
  s = tiny();
  s.p_max = -1;
  CHECK_THROWS_WITH(CompactionRun(s), Catch::Contains("pmax"));
  s = tiny();
  s.material.poisson = 0.7;
  CHECK_THROWS_WITH(CompactionRun(s), Catch::Contains("material.poisson"));
  CHECK_THROWS_WITH(h5::open_file("does-not-exist.h5"), Catch::Contains("does-not-exist.h5"));
}

TEST_CASE("the branches end close past p_max and 0, without landing up to a step past", "[compaction]") {
  // a short load-unload cycle to 0.2 GPa at a coarse step: the unloading passes 0 by a large
  // margin unless its last step is shortened
  CompactionSettings s = tiny();
  s.process = Process{1.0, 1.0};
  s.p_max = 0.2;
  s.strain_step = 0.004;
  s.dense_step_factor = 1.0;  // one step length throughout: the check below compares with it
  s.max_steps = 2000;
  s.relaxation.force_tolerance = s.relaxation.torque_tolerance = 1e-3;
  const auto landed = run_steps(s, 1);
  s.land_on_ends = false;
  const auto past = run_steps(s, 1);
  REQUIRE(landed.back().phase == 1);
  REQUIRE(past.back().phase == 1);
  // both end past their target (the consumers' rule), the landed one much closer
  CHECK(landed.back().p_z <= 0.0);
  CHECK(past.back().p_z <= 0.0);
  CHECK(landed.back().p_z > 0.2 * past.back().p_z);
  std::size_t last_load = 0;
  for (std::size_t i = 0; i < landed.size(); ++i)
    if (landed[i].phase == 0) last_load = i;
  CHECK(landed[last_load].p_z >= s.p_max);
  CHECK(landed[last_load].p_z < s.p_max * 1.05);
  // the shortened step is shorter than the step, never below 5 % of it
  const double last = std::fabs(landed.back().eps_zz - landed[landed.size() - 2].eps_zz);
  CHECK(last < s.strain_step * (1 - 1e-9));
  CHECK(last >= 0.05 * s.strain_step * (1 - 1e-9));
}

TEST_CASE("steps from dense_density on are dense_step_factor times longer, below dilute_density dilute_step_factor", "[compaction]") {
  CompactionSettings s = tiny();
  s.process = Process{1.0, 1.0};
  s.p_max = 0.2;
  s.strain_step = 0.004;
  s.dense_step_factor = 2.0;
  s.dense_density = 0.45;
  s.dilute_step_factor = 3.0;
  s.dilute_density = s.initial_density + 0.03;
  s.unload = false;
  s.max_steps = 2000;
  s.relaxation.force_tolerance = s.relaxation.torque_tolerance = 1e-3;
  const auto rows = run_steps(s, 1);
  int dense = 0, loose = 0, dilute = 0;
  // eps_zz is ln(L / L0) and a loading step scales L by (1 - h): |d eps_zz| = -ln(1 - h)
  for (std::size_t i = 1; i < rows.size(); ++i) {
    // the last steps may be landing steps (shortened onto p_max: 110 % of the strain to it at
    // the last slope, once or, where the slope steepens, twice)
    if (rows[i - 1].p_z + 2.5 * (rows[i - 1].p_z - (i >= 2 ? rows[i - 2].p_z : 0.0)) >= s.p_max) break;
    const double d = std::fabs(rows[i].eps_zz - rows[i - 1].eps_zz);
    if (rows[i - 1].density >= s.dense_density) {
      CHECK(d == Approx(-std::log1p(-2 * s.strain_step)).epsilon(1e-9));
      ++dense;
    } else if (rows[i - 1].density < s.dilute_density) {
      CHECK(d == Approx(-std::log1p(-3 * s.strain_step)).epsilon(1e-9));
      ++dilute;
    } else {
      CHECK(d == Approx(-std::log1p(-s.strain_step)).epsilon(1e-9));
      ++loose;
    }
  }
  CHECK(dense > 0);
  CHECK(loose > 0);
  CHECK(dilute > 0);
}

TEST_CASE("a run file written with every pair in row min(i, j) (before the cyclic rule) resumes exactly",
          "[compaction][checkpoint]") {
  // The reader moves such pairs to the row that holds them now, with the history seen from
  // there (ContactHistory::reversed): the resumed run must equal the uninterrupted one bit for bit.
  const CompactionSettings s = tiny();
  const auto whole = run_steps(s, 2);
  const std::string path = "test_checkpoint_legacy_rows.h5";
  write_checkpoint_after(s, 5, path);
  {
    h5::Object file(H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), 1);
    h5::Object g = h5::open_group(file, "state");
    std::vector<std::int32_t> pairs = h5::read_ints(g, "contact_pairs");
    std::vector<double> hist = h5::read_doubles(g, "contact_history");
    int flipped = 0;
    for (std::size_t c = 0; 2 * c < pairs.size(); ++c) {
      if (pairs[2 * c] < pairs[2 * c + 1]) continue;
      std::swap(pairs[2 * c], pairs[2 * c + 1]);
      for (int a = 0; a < 9; ++a) hist[11 * c + std::size_t(a)] = -hist[11 * c + std::size_t(a)];  // r_prev, slide, roll
      ++flipped;
    }
    REQUIRE(flipped > 0);  // pairs across the periodic boundary of the cell-ordered labels
    REQUIRE(H5Ldelete(g.id(), "contact_pairs", H5P_DEFAULT) >= 0);
    REQUIRE(H5Ldelete(g.id(), "contact_history", H5P_DEFAULT) >= 0);
    h5::write(g, "contact_pairs", pairs, 2);
    h5::write(g, "contact_history", hist, 11);
  }
  CompactionRun resumed(s);
  read_run_file(path, resumed);
  while (resumed.advance()) {
  }
  require_same(whole, resumed.curve());
  std::remove(path.c_str());
}
