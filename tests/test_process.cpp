// Kinematics of the processes: gamma/|eps| and I_3 of the model notes' table; parsing errors.
#include <catch2/catch.hpp>

#include "nanopress/dem/process.hpp"

using namespace nanopress::dem;
using Catch::Detail::Approx;

TEST_CASE("gamma/|eps| and I_3 of every process in the model notes", "[process]") {
  struct Row {
    double kx, ky, gamma, i3;
  };
  const double k2 = (std::sqrt(3.0) - 1) / (std::sqrt(3.0) + 2);
  const double k3 = -0.5 * (std::sqrt(31.0) - 4) / (std::sqrt(31.0) + 2);
  const Row rows[] = {
      {1, 1, 0, 0},          {0.9, 1, 0.0281551, -0.014482}, {0.75, 1, 0.0742270, -0.038179},
      {0.5, 1, 0.1632993, -0.083995}, {0.25, 1, 0.2721655, -0.139991}, {0, 1, 0.4082483, -0.209987},
      {0, 0.5, 0.4714045, 0},   {0, 0, 0.816497, 0.419974},     {0, -0.1, 0.955814, 0.486613},
      {0, -0.2, 1.136515, 0.562776}, {0, -0.3, 1.375193, 0.652774}, {0.25, 0.25, 0.408248, 0.209987},
      {k2, k2, 0.471405, 0.242472}, {k3, k3, 1.136515, 0.584579},
  };
  for (const Row& r : rows) {
    const Process p{r.kx, r.ky};
    INFO(p.name());
    CHECK(p.gamma_over_eps() == Approx(r.gamma).margin(2e-6));
    CHECK(p.third_invariant() == Approx(r.i3).margin(2e-6));
  }
  // the paper's closed forms of section 2
  CHECK(Process{0.9, 1}.gamma_over_eps() == Approx(std::sqrt(6.0) / 87));
  CHECK(Process{0, -0.3}.gamma_over_eps() == Approx(std::sqrt(278.0 / 147)));
  CHECK(k2 == Approx(0.196).margin(5e-4));
  CHECK(k3 == Approx(-0.103).margin(1e-3));
}

TEST_CASE("process syntax and range errors are explained", "[process]") {
  CHECK(Process::parse("0:-0.3").kappa_y == Approx(-0.3));
  CHECK(Process::parse("0.5;1").kappa_x == Approx(0.5));
  CHECK(Process::parse("0:-0.3").file_tag() == "kx0_ky-0.3");
  CHECK_THROWS_WITH(Process::parse("11"), Catch::Contains("missing ':'"));
  CHECK_THROWS_WITH(Process::parse("a:1"), Catch::Contains("not a number"));
  CHECK_THROWS_WITH(Process::parse("1.5:1"), Catch::Contains("largest compression"));
  CHECK_THROWS_WITH(Process::parse("-1:-0.5"), Catch::Contains("reduce the cell volume"));
  CHECK_THROWS_WITH(Process::parse("1:2x"), Catch::Contains("ky is not a number"));
  CHECK_THROWS_WITH(Process::parse("1e:1"), Catch::Contains("kx is not a number"));
  CHECK_THROWS_WITH(Process::parse("1:1e999"), Catch::Contains("ky is out of range"));
}
