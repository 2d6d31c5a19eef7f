// Calibration end to end on synthetic DEM-like data made by the material's own equations
// (the shipped paper model driven along the DEM processes): the coefficients must come back,
// inside the bootstrap intervals; the result must not depend on file order; bad input must
// be refused with a message naming what is missing.
#include <unistd.h>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "nanopress/constitutive/calibration.hpp"
#include "nanopress/constitutive/calibration_output.hpp"
#include "nanopress/constitutive/calibration_validation.hpp"
#include "nanopress/constitutive/elasticity.hpp"
#include "nanopress/constitutive/point_driver.hpp"
#include "test_helpers_material.hpp"

using namespace nanopress::constitutive;
using namespace nanopress::constitutive::calibration;
using Catch::Contains;
namespace fs = std::filesystem;

namespace {

const std::vector<std::pair<double, double>> synthetic_processes = {{1, 1},   {0.5, 1}, {0, 1},    {0, 0.5},
                                                                    {0, 0},   {0, -0.1}, {0, -0.2}};
const std::vector<double> synthetic_levels = {0.5, 0.53, 0.56, 0.58};

/// One realization: the material along kx:ky, stresses scaled by (1 + noise) as a realization's
/// scatter, probe columns from the Eq. (15) elasticity (dp_i = -3 K d eps_ii).
Table synthetic_run(double kx, double ky, double noise, const ModelParameters& model) {
  const NanopowderMaterial mat(model);
  PointSettings s;
  s.process.kappa_x = kx;
  s.process.kappa_y = ky;
  s.density0 = 0.34;
  s.strain_step = 0.0005;  // the material's rho_plast update is first order in the step (see docs/calibration.md)
  s.p_max = 5.0;
  const std::vector<PointRow> rows = run_point(mat, s);
  Table t;
  for (const char* c : {"phase", "eps_xx", "eps_yy", "eps_zz", "density", "p_x", "p_y", "p_z", "p", "tau", "dp_x_ela",
                        "dp_y_ela", "dp_z_ela"})
    t.add(c);
  const double f = 1.0 + noise;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const PointRow& r = rows[i];
    t.columns["phase"].push_back(r.phase);
    t.columns["eps_xx"].push_back(r.eps_xx);
    t.columns["eps_yy"].push_back(r.eps_yy);
    t.columns["eps_zz"].push_back(r.eps_zz);
    t.columns["density"].push_back(r.density);
    t.columns["p_x"].push_back(f * r.p_x);
    t.columns["p_y"].push_back(f * r.p_y);
    t.columns["p_z"].push_back(r.phase == 0 ? r.p_z : f * r.p_z);  // p_max stays where the run stopped
    t.columns["p"].push_back(f * r.p);
    t.columns["tau"].push_back(f * r.tau);
    const double K = bulk_modulus_GPa(model.elastic, r.density) * f;
    const double dx = i ? r.eps_xx - rows[i - 1].eps_xx : 0, dy = i ? r.eps_yy - rows[i - 1].eps_yy : 0,
                 dz = i ? r.eps_zz - rows[i - 1].eps_zz : 0;
    t.columns["dp_x_ela"].push_back(-3 * K * dx);
    t.columns["dp_y_ela"].push_back(-3 * K * dy);
    t.columns["dp_z_ela"].push_back(-3 * K * dz);
  }
  return t;
}

void write_csv(const Table& t, const std::string& path) {
  std::ofstream o(path);
  for (std::size_t k = 0; k < t.names.size(); ++k) o << (k ? "," : "") << t.names[k];
  o << '\n';
  char b[40];
  for (std::size_t i = 0; i < t.rows(); ++i) {
    for (std::size_t k = 0; k < t.names.size(); ++k) {
      const double v = t.columns.at(t.names[k])[i];
      if (t.names[k] == "phase") o << (k ? "," : "") << (v == 0 ? "load" : "unload");
      else std::snprintf(b, sizeof b, "%s%.10g", k ? "," : "", v), o << b;
    }
    o << '\n';
  }
}

/// A synthetic campaign directory (runs/*.csv) with realization scatter `noise` (relative, in
/// stresses and probe); the file list is returned sorted.
std::vector<std::string> make_synthetic(double noise, const std::string& name,
                                        const ModelParameters& model = testing::paper_model()) {
  {
    // one folder per process: ctest -j runs the test cases of this executable side by side,
    // and two of them rewriting the same files raced (a reader saw a half-written table)
    const fs::path dir = fs::temp_directory_path() /
                         ("nanopress_test_calibration_" + std::to_string(::getpid())) / name / "runs";
    fs::remove_all(dir);
    fs::create_directories(dir);
    std::mt19937_64 rng(7);
    std::normal_distribution<double> g(0.0, noise);
    std::vector<std::string> out;
    for (const auto& [kx, ky] : synthetic_processes) {
      char tag[64];
      std::snprintf(tag, sizeof tag, "kx%g_ky%g", kx, ky);
      for (int seed = 1; seed <= 4; ++seed) {
        const std::string path = (dir / (std::string(tag) + "_seed" + std::to_string(seed) + ".csv")).string();
        write_csv(synthetic_run(kx, ky, g(rng), model), path);
        out.push_back(path);
      }
    }
    std::sort(out.begin(), out.end());
    return out;
  }
}

const std::vector<std::string>& synthetic_files() {
  static const std::vector<std::string> f = make_synthetic(0.01, "noisy");
  return f;
}
const std::vector<std::string>& exact_files() {
  static const std::vector<std::string> f = make_synthetic(0.0, "exact");
  return f;
}

/// The paper model with softening inside the surface (elastic.unloading).
const ModelParameters& softened_truth() {
  static const ModelParameters m = [] {
    ModelParameters p = testing::paper_model();
    p.elastic.unload_g0 = 0.3;
    p.elastic.unload_m = 0.45;
    return p;
  }();
  return m;
}
const std::vector<std::string>& softened_files() {
  static const std::vector<std::string> f = make_synthetic(0.0, "softened", softened_truth());
  return f;
}

Settings synthetic_settings() {
  Settings s;
  s.levels = synthetic_levels;
  s.average.density_spacing = 0.0025;
  s.pa_p_min_GPa = 1e-3;
  s.omega_level_min = 0.0;  // the synthetic levels start at 0.5; the material has one omega law at all
  return s;
}

double value(const Result& r, const std::string& name) {
  for (const auto& [k, v] : r.scalars())
    if (k == name) return v;
  FAIL("no scalar " << name);
  return 0;
}

}  // namespace

TEST_CASE("synthetic data without scatter: the model's own coefficients come back", "[calibration]") {
  const CampaignData data = campaign_from_files(exact_files());
  // Eq. (14) as the truth has it: near the apex, where the levels' points lie, a small apex
  // steepness trades against tau2 (k = 0.3 with tau2 0.06 lower fits these points to 3e-5 GPa),
  // so the coefficients are only identifiable with k held at 0 (the capped truth is the next case)
  Settings s = synthetic_settings();
  s.apex_steepness = false;
  const Result r = calibrate(average_campaign(data, s.average), s);
  const ModelParameters& truth = testing::paper_model();
  CHECK(r.K.k1_GPa == Approx(truth.elastic.k1_GPa).epsilon(1e-3));
  CHECK(r.K.k2_GPa == Approx(truth.elastic.k2_GPa).epsilon(1e-2));
  CHECK(r.K.k3 == Approx(truth.elastic.k3).epsilon(1e-3));
  // p_a from 1:1 reproduces the model's table where the levels lie
  const YieldSurface ys(truth);
  for (const LevelFit& l : r.levels) CHECK(l.p_a == Approx(ys.apex().p_a_GPa(l.level)).epsilon(0.02));
  // tau1, tau2 at the levels: a line's two coefficients are strongly correlated over a short range
  // of rho_plast, so the laws are compared where they are used
  for (const LevelFit& l : r.levels) {
    INFO("rho_plast = " << l.level);
    CHECK(r.tau1_law.c0 + r.tau1_law.c1 * l.level == Approx(truth.yield.tau1.at(l.level)).margin(0.04));
    CHECK(r.tau2_law.c0 + r.tau2_law.c1 * l.level == Approx(truth.yield.tau2.at(l.level)).margin(0.06));
    for (const LevelPoint& q : r.points)
      if (q.level == l.level) CHECK(std::abs(q.residual_law) < 0.01 * ys.apex().p_a_GPa(l.level) + 1e-4);
  }
  CHECK_FALSE(r.has_apex_steepness);
  // omega: the material's implicit step direction against slopes along the averaged curve
  CHECK(r.omega_law.c0 == Approx(truth.flow.omega1).margin(0.08));
  CHECK(-r.omega_law.c1 == Approx(truth.flow.omega2).margin(0.15));
  // and the calibrated file is one the material accepts
  REQUIRE_NOTHROW(r.model().validate());
}

TEST_CASE("synthetic data from a capped surface: the apex steepness comes back with tau1, tau2", "[calibration][apex]") {
  ModelParameters truth = testing::paper_model();
  truth.yield.has_apex_steepness = true;
  // k = 12 at rho_plast = 0.5 falling to 1 at 0.58
  truth.yield.ln_apex_steepness.c1 = (std::log(1.0) - std::log(12.0)) / 0.08;
  truth.yield.ln_apex_steepness.c0 = std::log(12.0) - truth.yield.ln_apex_steepness.c1 * 0.5;
  truth.yield.rho_plast_min = 0.45;  // k(0.45) = 57; the fixture's 0.31 would give k > 200
  const std::vector<std::string> files = make_synthetic(0.0, "capped", truth);
  const Settings s = synthetic_settings();
  const Result r = calibrate(average_campaign(campaign_from_files(files), s.average), s);
  REQUIRE(r.has_apex_steepness);
  const YieldSurface ys(truth);
  for (const LevelFit& l : r.levels) {
    const double k_true = truth.yield.apex_steepness(l.level);
    INFO("rho_plast = " << l.level << ": k " << r.apex_k(l.level) << " against " << k_true);
    CHECK(r.apex_k(l.level) == Approx(k_true).epsilon(0.25));
    CHECK(r.tau1_law.c0 + r.tau1_law.c1 * l.level == Approx(truth.yield.tau1.at(l.level)).margin(0.05));
    CHECK(r.tau2_law.c0 + r.tau2_law.c1 * l.level == Approx(truth.yield.tau2.at(l.level)).margin(0.08));
    for (const LevelPoint& q : r.points)
      if (q.level == l.level) CHECK(std::abs(q.residual_law) < 0.01 * ys.apex().p_a_GPa(l.level) + 1e-4);
  }
  // Eq. (14) alone cannot draw the cap: its best fit leaves a residual several times larger
  CHECK(r.law_rms_tau_over_pa_eq14 > 3 * r.law_rms_tau_over_pa);
  REQUIRE_NOTHROW(r.model().validate());
}

TEST_CASE("unloading softening: g0 and m come back from the 1:1 unloading of a softened material", "[calibration][unloading]") {
  const Settings s = synthetic_settings();
  {
    const Result r = calibrate(average_campaign(campaign_from_files(softened_files()), s.average), s);
    INFO("g0 = " << r.unloading.g0 << ", m = " << r.unloading.m << ", rms " << r.unloading.rms_rho);
    REQUIRE(r.unloading.fitted);
    CHECK(r.unloading.g0 == Approx(0.3).margin(0.03));
    CHECK(r.unloading.m == Approx(0.45).margin(0.08));
    CHECK(r.unloading.rms_rho < 1e-3);
    CHECK(std::abs(r.unloading.rho_unloaded_model - r.unloading.rho_unloaded_dem) < 1e-3);
    CHECK(r.unloading.rho_unloaded_probe > r.unloading.rho_unloaded_dem + 0.005);  // the probe alone springs back less
    const ModelParameters m = r.model();
    CHECK(m.elastic.unload_g0 == r.unloading.g0);
    // loading is unchanged by the softening (s = 1 on the surface): K and the levels as without it
    CHECK(r.K.k1_GPa == Approx(softened_truth().elastic.k1_GPa).epsilon(1e-3));
  }
  {
    // without softening in the data the fit finds none worth having
    const Result r = calibrate(average_campaign(campaign_from_files(exact_files()), s.average), s);
    CHECK(r.unloading.rms_rho <= r.unloading.rms_rho_probe);
    CHECK(std::abs(r.unloading.rho_unloaded_model - r.unloading.rho_unloaded_dem) < 1e-3);
    CHECK(r.unloading.g0 > 0.85);
  }
}

TEST_CASE("synthetic data with realization scatter: the true coefficients lie inside the intervals", "[calibration]") {
  const CampaignData data = campaign_from_files(synthetic_files());
  const Settings s = synthetic_settings();
  const Result r = calibrate(average_campaign(data, s.average), s);
  const ModelParameters& truth = testing::paper_model();
  const BootstrapResult b = bootstrap(data, s, 40, 3);
  CHECK(b.succeeded == 40);
  auto inside = [&](const std::string& name, double t) {
    const Interval& iv = b.intervals.at(name);
    INFO(name << ": true " << t << ", interval [" << iv.lo << ", " << iv.hi << "], fit " << value(r, name));
    CHECK((iv.lo <= t && t <= iv.hi));
  };
  inside("k1_GPa", truth.elastic.k1_GPa);
  inside("k2_GPa", truth.elastic.k2_GPa);
  inside("k3", truth.elastic.k3);
  inside("tau1.c0", truth.yield.tau1.c0);
  inside("tau1.c1", truth.yield.tau1.c1);
  inside("tau2.c0", truth.yield.tau2.c0);
  inside("tau2.c1", truth.yield.tau2.c1);
  inside("omega1", truth.flow.omega1);
  inside("omega2", truth.flow.omega2);
}

TEST_CASE("the whole calibration bootstrapped: intervals of the model file's own numbers", "[calibration][bootstrap]") {
  const CampaignData data = campaign_from_files(synthetic_files());
  Settings s = synthetic_settings();
  s.refine_evaluations = 40;  // the joint refinement runs in every replicate
  const int n = 3;
  const std::uint64_t seed = 5;
  const Result r = calibrate(average_campaign(data, s.average), s);
  const BootstrapResult whole = bootstrap_model(data, s, n, seed), sequential = bootstrap(data, s, n, seed);
  CHECK(whole.succeeded == n);
  // the same realizations as the sequential bootstrap's replicates: K(rho), which no later fit
  // moves, gets the same intervals to the bit
  for (const char* k : {"k1_GPa", "k2_GPa", "k3"}) {
    INFO(k);
    const Interval &a = whole.intervals.at(std::string("model.elastic.") + k), &b = sequential.intervals.at(k);
    CHECK(a.lo == b.lo);
    CHECK(a.hi == b.hi);
  }
  // each number is the model file's, under its key there (calibrate writes that file), and has
  // an interval over all the replicates
  RunInfo info;
  info.settings = s;
  const nlohmann::json file = nlohmann::json::parse(model_json(r, sequential, info));
  const auto numbers = r.model_scalars();
  for (const auto& [name, value] : numbers) {
    INFO(name << " = " << value);
    REQUIRE(name.rfind("model.", 0) == 0);
    const nlohmann::json* node = &file;
    std::string rest = name.substr(6);
    while (!rest.empty()) {
      const std::size_t dot = rest.find('.');
      std::string key = rest.substr(0, dot);
      rest = dot == std::string::npos ? "" : rest.substr(dot + 1);
      int index = -1;
      if (const std::size_t b = key.find('['); b != std::string::npos) {
        index = std::stoi(key.substr(b + 1));
        key = key.substr(0, b);
      }
      REQUIRE(node->contains(key));
      node = &node->at(key);
      if (index >= 0) node = &node->at(std::size_t(index));
    }
    CHECK(node->get<double>() == Approx(value).epsilon(1e-12));
    REQUIRE(whole.intervals.count(name) == 1);
    CHECK(whole.intervals.at(name).samples == n);
  }
  // the refined numbers are the model's, not the sequential fit's
  const ModelParameters m = r.model();
  REQUIRE(r.refine.fitted);
  CHECK(m.yield.tau1.c0 != r.tau1_law.c0);
  // ... and so are the replicates': their interval is not the sequential fit's
  CHECK(whole.intervals.at("model.yield.tau1.c0").lo != sequential.intervals.at("tau1.c0").lo);
}

TEST_CASE("the fit does not depend on the order of the input files", "[calibration]") {
  std::vector<std::string> files = synthetic_files();
  const Settings s = synthetic_settings();
  const CampaignData a = campaign_from_files(files);
  std::reverse(files.begin(), files.end());
  std::rotate(files.begin(), files.begin() + 5, files.end());
  const CampaignData b = campaign_from_files(files);
  const auto sa = calibrate(average_campaign(a, s.average), s).scalars();
  const auto sb = calibrate(average_campaign(b, s.average), s).scalars();
  REQUIRE(sa.size() == sb.size());
  for (std::size_t i = 0; i < sa.size(); ++i) {
    CHECK(sa[i].first == sb[i].first);
    CHECK(sa[i].second == sb[i].second);
  }
  const BootstrapResult ba = bootstrap(a, s, 5, 11), bb = bootstrap(b, s, 5, 11);
  for (const auto& [name, iv] : ba.intervals) {
    CHECK(iv.lo == bb.intervals.at(name).lo);
    CHECK(iv.hi == bb.intervals.at(name).hi);
  }
}

TEST_CASE("bad or incomplete input is named, never a silent NaN", "[calibration]") {
  const Settings s = synthetic_settings();
  std::vector<std::string> files;
  for (const std::string& f : synthetic_files())
    if (f.find("kx1_ky1_") == std::string::npos) files.push_back(f);
  SECTION("process 1:1 missing") {
    const CampaignData d = campaign_from_files(files);
    CHECK_THROWS_WITH(calibrate(average_campaign(d, s.average), s), Contains("process 1:1") &&
                                                                        Contains("missing"));
  }
  SECTION("a level never reached") {
    Settings t = s;
    t.levels = {0.5, 0.95};
    const CampaignData d = campaign_from_files(synthetic_files());
    CHECK_THROWS_WITH(calibrate(average_campaign(d, t.average), t),
                      Contains("0.95") && Contains("never reached by process 1:1"));
  }
  SECTION("no unloading branch") {
    Table t = synthetic_run(0, 0, 0, testing::paper_model());
    Table cut;
    const auto& ph = t.at("phase");
    for (const std::string& n : t.names) {
      auto& c = cut.add(n);
      for (std::size_t i = 0; i < ph.size(); ++i)
        if (ph[i] == 0.0) c.push_back(t.columns[n][i]);
    }
    const fs::path dir = fs::temp_directory_path() / "nanopress_test_calibration" / "cut";
    fs::create_directories(dir);
    write_csv(cut, (dir / "kx0_ky0_seed1.csv").string());
    const CampaignData d = campaign_from_files({(dir / "kx0_ky0_seed1.csv").string()});
    CHECK_THROWS_WITH(average_campaign(d, s.average), Contains("process 0:0") &&
                                                          Contains("no unloading branch"));
  }
  SECTION("a column missing, a bad number, a bad name") {
    const fs::path dir = fs::temp_directory_path() / "nanopress_test_calibration" / "bad";
    fs::create_directories(dir);
    { std::ofstream(dir / "kx0_ky0_seed1.csv") << "phase,density\nload,0.3\n"; }
    CHECK_THROWS_WITH(campaign_from_files({(dir / "kx0_ky0_seed1.csv").string()}),
                      Contains("column 'eps_xx' is missing"));
    { std::ofstream(dir / "kx0_ky0_seed2.csv") << "phase,density\nload,abc\n"; }
    CHECK_THROWS_WITH(read_csv((dir / "kx0_ky0_seed2.csv").string()),
                      Contains(":2: column 'density': 'abc' is not a number"));
    CHECK_THROWS_WITH(campaign_from_files({(dir / "whatever.csv").string()}), Contains("is not named"));
    CHECK_THROWS_WITH(read_campaign((dir / "nonexistent").string()), Contains("does not exist"));
  }
}

TEST_CASE("the default-accuracy campaign calibrates: Eq. (22) from the flow directions where the omega line fails",
          "[calibration][omega]") {
  // data/dem_defaults (examples/campaign_defaults.prm): the weighted line through the measured
  // omega comes out omega = -0.32 + 2.24 tau_p there (omega2 < 0, a model the material refuses),
  // pulled by points whose v lies outside the cone between n and t; data/dem keeps its line.
  Settings s;
  s.levels = {0.50, 0.53, 0.55, 0.58, 0.60, 0.61, 0.617, 0.622, 0.626};
  const std::string src = NANOPRESS_SOURCE_DIR;
  const Result d = calibrate(average_campaign(read_campaign(src + "/data/dem_defaults"), s.average), s);
  CHECK(-d.omega_line.c1 < 0.0);
  CHECK(d.omega_from_directions);
  CHECK(-d.omega_law.c1 >= s.omega2_min);
  CHECK(d.omega_law.c0 > 0.2);
  CHECK(d.omega_law.c0 < 0.9);
  CHECK(d.omega_directions.rms < 10.0);  // degrees
  REQUIRE_NOTHROW(d.model().validate());
  const Result c = calibrate(average_campaign(read_campaign(src + "/data/dem"), s.average), s);
  CHECK_FALSE(c.omega_from_directions);
  CHECK(c.omega_law.c0 == c.omega_line.c0);
  // the two fits agree where the line is well posed
  CHECK(c.omega_directions.c0 == Approx(c.omega_line.c0).margin(0.05));
  CHECK(-c.omega_directions.c1 == Approx(-c.omega_line.c1).margin(0.1));
}

TEST_CASE("hold-out: a process left out of synthetic data from the model itself is predicted as the fitted ones are",
          "[calibration][hold_out]") {
  CampaignData data = campaign_from_files(exact_files());
  const std::size_t n = data.processes.size();
  {
    CampaignData copy = data;
    CHECK_THROWS_WITH(hold_out_processes(copy, {"1:1"}, "--hold-out"), Catch::Contains("1:1 cannot be held out"));
    CHECK_THROWS_WITH(hold_out_processes(copy, {"0.3:0.3"}, "--hold-out"),
                      Catch::Contains("0.3:0.3 is not a process of") && Catch::Contains("it has 0.5:1, 0:-0.1"));
    CHECK_THROWS_WITH(hold_out_processes(copy, {"0:0", "0;0"}, "--hold-out"), Catch::Contains("0:0 is named twice"));
    CHECK_THROWS_WITH(hold_out_processes(copy, {"zero"}, "--hold-out"), Catch::Contains("'zero' is not a process"));
  }
  CampaignData held{data.directory, data.version_line, hold_out_processes(data, {"0;-0.1", "kx0_ky0.5"}, "--hold-out")};
  REQUIRE(held.processes.size() == 2);
  CHECK(held.processes[0].name() == "0:-0.1");
  CHECK(held.processes[1].name() == "0:0.5");
  REQUIRE(data.processes.size() == n - 2);
  for (const ProcessRuns& p : data.processes) CHECK((p.name() != "0:-0.1" && p.name() != "0:0.5"));

  Settings s = synthetic_settings();
  s.apex_steepness = false;
  const Result r = calibrate(average_campaign(data, s.average), s);
  const ModelParameters m = r.model();
  REQUIRE_NOTHROW(m.validate());
  const ModelParameters& truth = testing::paper_model();
  CHECK(r.omega_law.c0 == Approx(truth.flow.omega1).margin(0.08));
  CHECK(-r.omega_law.c1 == Approx(truth.flow.omega2).margin(0.15));
  // the model fitted without them runs along the held-out processes as close to the synthetic
  // truth as along the fitted neighbours 0:-0.2 and 0:1
  const std::vector<ValidationRow> out = validate_against_dem(m, average_campaign(held, s.average), s.average.p_max_GPa, 0.0005);
  const std::vector<ValidationRow> in = validate_against_dem(m, average_campaign(data, s.average), s.average.p_max_GPa, 0.0005);
  double worst_in = 0;
  for (const ValidationRow& v : in)
    if (v.process == "0:-0.2" || v.process == "0:1") {
      REQUIRE(v.error.empty());
      worst_in = std::max({worst_in, std::abs(v.rho_pmax_model - v.rho_pmax_dem), std::abs(v.rho_unloaded_model - v.rho_unloaded_dem)});
    }
  for (const ValidationRow& v : out) {
    INFO(v.process << ": rho(p_max) " << v.rho_pmax_model << " against " << v.rho_pmax_dem << ", unloaded "
                   << v.rho_unloaded_model << " against " << v.rho_unloaded_dem << "; fitted neighbours within " << worst_in);
    REQUIRE(v.error.empty());
    // measured: 0:-0.1 -0.0013 / -0.0015, 0:0.5 -0.0009 / -0.0012, the neighbours within 0.0016
    CHECK(std::abs(v.rho_pmax_model - v.rho_pmax_dem) <= worst_in + 5e-4);
    CHECK(std::abs(v.rho_unloaded_model - v.rho_unloaded_dem) <= worst_in + 5e-4);
  }
}
