// Campaign bookkeeping: the parameter-file reader, the campaign file, and the averaging of
// realizations (hand-computed means and standard errors on synthetic curves).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>

#include "nanopress/dem/campaign.hpp"
#include "nanopress/dem/curve_average.hpp"

using namespace nanopress::dem;

namespace {

std::string write_temp(const std::string& name, const std::string& text) {
  const std::string path = "/tmp/nanopress_test_" + name;
  std::ofstream(path) << text;
  return path;
}

/// A synthetic run: loading p_z = a (rho - 0.24) up to p_max, unloading with slope b.
CurveTable synthetic_run(double a, double b, double p_max) {
  CurveTable t;
  t.names = {"step", "phase", "density", "p_z", "tau", "seconds"};
  for (auto& n : t.names) t.columns[n];
  auto row = [&](double step, double phase, double rho, double pz) {
    t.columns["step"].push_back(step);
    t.columns["phase"].push_back(phase);
    t.columns["density"].push_back(rho);
    t.columns["p_z"].push_back(pz);
    t.columns["tau"].push_back(0.5 * pz);
    t.columns["seconds"].push_back(1.0);
  };
  double rho = 0.24;
  int step = 0;
  row(step++, 0, rho, 0.0);
  while (a * (rho - 0.24) < p_max) {
    rho += 0.001;
    row(step++, 0, rho, a * (rho - 0.24));
  }
  const double rho_top = rho, p_top = a * (rho - 0.24);
  for (double pz = p_top; pz > 0;) {
    rho -= 0.0002;
    pz = p_top - b * (rho_top - rho);
    row(step++, 1, rho, pz);
  }
  return t;
}

}  // namespace

TEST_CASE("parameter files: sections, continuation lines and errors with file and line", "[campaign]") {
  const std::string ok = write_temp("ok.prm",
                                    "# comment\nset a key = 1  # trailing\nsubsection dem run\n  set particles = 40\\\n"
                                    "00\nend\n");
  const ParameterFile f = read_parameter_file(ok);
  REQUIRE(f.entries.size() == 2);
  CHECK(f.entries[0].key == "a key");
  CHECK(f.entries[0].value == "1");
  CHECK(f.entries[1].section == "dem run");
  CHECK(f.entries[1].value == "40 00");  // continuation joins with a blank, as deal.II does
  CHECK(f.entries[1].line == 4);

  CHECK_THROWS_WITH(read_parameter_file(write_temp("bad1.prm", "set x = 1\nfoo bar\n")),
                    Catch::Contains("bad1.prm:2") && Catch::Contains("cannot read 'foo bar'"));
  CHECK_THROWS_WITH(read_parameter_file(write_temp("bad2.prm", "subsection a\nset x = 1\n")),
                    Catch::Contains("not closed"));
  CHECK_THROWS_WITH(read_parameter_file(write_temp("bad3.prm", "set x = 1\nset x = 2\n")),
                    Catch::Contains("bad3.prm:2") && Catch::Contains("set twice"));
}

TEST_CASE("campaign files: processes, ranges, unknown keys", "[campaign]") {
  const CampaignSpec s = read_campaign_file(
      write_temp("c.prm", "set processes = 1:1, 0:-0.3 0.1961524227:0.1961524227\nset realizations = 3\n"
                          "subsection dem run\nset particles = 500\nend\n"));
  REQUIRE(s.processes.size() == 3);
  CHECK(s.processes[2] == "0.1961524227:0.1961524227");  // no digit lost on the way to the run
  CHECK(s.run_options.size() == 1);
  const auto tasks = campaign_tasks(s);
  REQUIRE(tasks.size() == 9);
  // the costliest path first: 0:-0.3 has the smallest volume strain per step
  CHECK(tasks.front().process == "0:-0.3");
  CHECK(tasks.back().process == "1:1");
  CHECK(tasks.front().tag == "kx0_ky-0.3_seed1");

  CHECK_THROWS_WITH(read_campaign_file(write_temp("c2.prm", "set processes = 1:1\nset realisations = 3\n")),
                    Catch::Contains("c2.prm:2") && Catch::Contains("unknown key 'realisations'") &&
                        Catch::Contains("allowed"));
  CHECK_THROWS_WITH(read_campaign_file(write_temp("c3.prm", "set processes = 1:1\nset realizations = 0\n")),
                    Catch::Contains("integer in [1, 1000]"));
  CHECK_THROWS_WITH(read_campaign_file(write_temp("c4.prm", "set processes = 2:1\n")),
                    Catch::Contains("c4.prm:1"));
  CHECK_THROWS_WITH(read_campaign_file(write_temp("c5.prm", "set realizations = 2\n")),
                    Catch::Contains("'set processes = ...' is missing"));
}

TEST_CASE("averaging realizations: means and standard errors on the common grids", "[campaign]") {
  // p_z linear in density with slopes 10 and 14 GPa: at rho = 0.3 the runs have 0.6 and 0.84.
  const std::vector<CurveTable> runs = {synthetic_run(10.0, 50.0, 2.0), synthetic_run(14.0, 70.0, 2.0)};
  AverageSettings st;
  st.p_max = 2.0;
  st.density_spacing = 0.01;
  st.pressure_spacing = 0.5;
  const CurveTable m = average_curves(runs, st);
  const auto& rho = m.at("density");
  const auto& pz = m.at("p_z");
  const auto& pz_sem = m.at("p_z_sem");
  std::size_t i = 0;
  while (std::fabs(rho[i] - 0.30) > 1e-12) ++i;
  CHECK(pz[i] == Approx(0.72).epsilon(1e-9));
  CHECK(pz_sem[i] == Approx(0.12).epsilon(1e-9));  // |0.84 - 0.6| / 2 for two samples
  CHECK(m.at("tau")[i] == Approx(0.36).epsilon(1e-9));
  CHECK(m.at("realizations")[i] == 2.0);
  // loading ends at the smallest density reached at p_max: run 2 reaches 2 GPa at 0.24 + 2/14
  std::size_t last_load = 0;
  for (std::size_t k = 0; k < m.rows(); ++k)
    if (m.at("phase")[k] == 0.0) last_load = k;
  CHECK(pz[last_load] == Approx(2.0).epsilon(1e-12));
  CHECK(rho[last_load] == Approx(0.5 * ((0.24 + 2.0 / 10) + (0.24 + 2.0 / 14))).epsilon(1e-12));
  CHECK(rho[last_load - 1] <= 0.24 + 2.0 / 14 + 1e-12);
  // unloading rows at p_z = 1.5, 1.0, 0.5, 0
  REQUIRE(m.rows() - last_load - 1 == 4);
  CHECK(pz.back() == Approx(0.0).margin(1e-12));
  // unloaded density: each run's unloading line from its last loading row (rho_top, p_top) with
  // slope b reaches p = 0 at rho_top - p_top / b
  double expected = 0;
  const double slopes[2] = {50.0, 70.0};
  for (int k = 0; k < 2; ++k) {
    const auto& ph = runs[std::size_t(k)].at("phase");
    std::size_t top = 0;
    while (ph[top + 1] == 0.0) ++top;
    expected += 0.5 * (runs[std::size_t(k)].at("density")[top] - runs[std::size_t(k)].at("p_z")[top] / slopes[k]);
  }
  CHECK(rho.back() == Approx(expected).epsilon(1e-9));
  CHECK(std::isnan(average_curves({runs[0]}, st).at("p_z_sem")[5]));  // one realization: no SEM
}
