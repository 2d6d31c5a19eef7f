// A tiny compaction: thread-count independence and checkpoint/resume equality.
#include <catch2/catch.hpp>
#include <omp.h>

#include <cstdio>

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
  {
    CompactionRun first(s);
    first.initialize();
    for (int k = 0; k < 5; ++k) first.advance();
    write_run_file(path, first, "test");
  }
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
