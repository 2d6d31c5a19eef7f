// Reverse loading (ModelParameters::reverse, docs/material.md "Reverse loading"): the surface
// scaled by h(c) (a circle in the deviatoric plane, shifted along the fabric), the fabric made by compaction, the
// consistent tangent of the scaled return, and the fit that recovers the ratio.
#include <catch2/catch.hpp>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "nanopress/constitutive/calibration.hpp"
#include "nanopress/constitutive/material.hpp"
#include "nanopress/constitutive/point_driver.hpp"
#include "nanopress/constitutive/stress_tests.hpp"
#include "test_helpers_curves.hpp"
#include "test_helpers_material.hpp"

using namespace nanopress::constitutive;

namespace {

/// the point driver's curves of `mat` (from rho0 = 0.34 to 2 GPa and back, d eps 0.001) along
/// the processes (kx, ky), as the averaged DEM curves a reverse-loading fit reads
std::vector<calibration::ProcessCurve> point_curves(const NanopowderMaterial& mat,
                                                    std::initializer_list<std::pair<double, double>> processes) {
  PointSettings st;
  st.density0 = 0.34, st.p_max = 2.0, st.strain_step = 0.001;
  return testing::point_curves(mat, processes, st);
}

ModelParameters reverse_model(double ratio = 0.2, double memory = 0.05) {
  return testing::paper_model_with(1.0, 1.0, ratio, memory);
}

Vector6 unit_deviator(double a, double b, double c) {
  Vector6 v = Vector6::Zero();
  v[0] = a, v[1] = b, v[2] = c;
  v = deviator(v);
  return v / v.norm();
}

/// Unloads kx:ky (strain control, d eps_zz > 0) until p_z <= 0.
MaterialState unload(const NanopowderMaterial& mat, MaterialState s, double kx, double ky) {
  MaterialState next;
  for (int k = 0; k < 100000 && -s.stress(2, 2) > 0.0; ++k) {
    REQUIRE(mat.update(s, testing::diagonal_increment(kx, ky, 1.0, 1e-4), next, nullptr).success);
    s = next;
  }
  return s;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

TEST_CASE("reverse loading: Eq. (14) holds for tau / h, h = 1 forward, ratio at full reversal, a circle", "[reverse]") {
  const double ratio = 0.2;
  const NanopowderMaterial mat(reverse_model(ratio));
  const YieldSurface& ys = mat.surface();
  const double rp = 0.55, p = 0.4 * ys.at(rp).p_a, tau_f = ys.tau_on_surface(p, rp);
  REQUIRE(tau_f > 0.0);
  const Vector6 n = unit_deviator(-1, -1, 2), across = unit_deviator(1, -1, 0);  // across: n . across = 0
  REQUIRE(std::fabs(n.dot(across)) < 1e-15);
  auto state = [&](const Vector6& dir, double tau, const Vector6& fabric) {
    MaterialState s;
    s.density = 0.7;
    s.density_plast = rp;
    s.stress = from_mandel(-p * mandel_identity() + tau * dir);
    s.fabric = fabric;
    return s;
  };
  const double f_forward = mat.yield_function(state(n, tau_f, n));
  // across the fabric: the shifted circle of radius (1 + ratio) / 2 centred at (1 - ratio) / 2
  const double f_across = mat.yield_function(state(across, std::sqrt(ratio) * tau_f, n));
  const double f_reverse = mat.yield_function(state(-n, ratio * tau_f, n));
  // half a fabric: against it the circle reaches 1 - (1 - ratio) / 2, along it still 1
  const double f_half = mat.yield_function(state(-n, (1.0 - (1.0 - ratio) * 0.5) * tau_f, Vector6(0.5 * n)));
  const double f_half_forward = mat.yield_function(state(n, tau_f, Vector6(0.5 * n)));
  CHECK(std::fabs(f_half_forward) < 1e-12);
  // a point of the circle off its axis: centre a = 0.4, radius 0.6 (ratio 0.2); at 60 degrees
  // from the fabric |s|/tau_f = a cos + sqrt(b^2 - a^2 sin^2) = 0.2 + sqrt(0.36 - 0.12)
  const Vector6 at60 = 0.5 * n + std::sqrt(0.75) * across;
  const double f_60 = mat.yield_function(state(at60, (0.2 + std::sqrt(0.24)) * tau_f, n));
  CHECK(std::fabs(f_60) < 1e-12);
  const double f_isotropic = mat.yield_function(state(-n, tau_f, Vector6::Zero()));
  CHECK(std::fabs(f_forward) < 1e-12);
  CHECK(std::fabs(f_across) < 1e-12);
  CHECK(std::fabs(f_reverse) < 1e-12);
  CHECK(std::fabs(f_half) < 1e-12);
  CHECK(std::fabs(f_isotropic) < 1e-12);
  // and the reversed forward stress is far outside
  CHECK(mat.yield_function(state(-n, tau_f, n)) > 0.1);
}

TEST_CASE("reverse loading: the fabric is made by compaction, loading does not see it", "[reverse]") {
  const NanopowderMaterial plain(testing::paper_model()), rev(reverse_model());
  const MaterialState a = testing::process_state(plain, 0, 0, 3.0), b = testing::process_state(rev, 0, 0, 3.0);
  // the same loading (forward, c >= 0 all along)
  CHECK((a.stress - b.stress).norm() < 1e-9);
  CHECK(std::fabs(a.density - b.density) < 1e-12);
  CHECK(a.fabric.norm() == 0.0);
  // the fabric has followed the deviator of the uniaxial compaction (ln rho_plast gained >> 0.05)
  const Vector6 dev = deviator(to_mandel(b.stress));
  CHECK(b.fabric.dot(dev / dev.norm()) > 0.999);
  CHECK(b.fabric.norm() <= 1.0 + 1e-12);
  // isotropic compaction leaves no fabric
  CHECK(testing::process_state(rev, 1, 1, 3.0).fabric.norm() < 1e-12);
}

TEST_CASE("reverse loading: uniaxial unloading loses its lateral stress and springs back further", "[reverse]") {
  const NanopowderMaterial plain(testing::paper_model_with(0.05, 0.3)), rev(testing::paper_model_with(0.05, 0.3, 0.05));
  const MaterialState a = unload(plain, testing::process_state(plain, 0, 0, 3.0), 0, 0);
  const MaterialState b = unload(rev, testing::process_state(rev, 0, 0, 3.0), 0, 0);
  INFO("without: rho " << a.density << " p_x " << -a.stress(0, 0) << "; with: rho " << b.density << " p_x "
                       << -b.stress(0, 0));
  // without reverse loading the reversed deviator is held by the full surface
  CHECK(-b.stress(0, 0) < 0.5 * -a.stress(0, 0));
  CHECK(b.density < a.density - 0.01);
  // the isotropic process is unchanged
  const MaterialState c = unload(plain, testing::process_state(plain, 1, 1, 3.0), 1, 1);
  const MaterialState d = unload(rev, testing::process_state(rev, 1, 1, 3.0), 1, 1);
  CHECK(std::fabs(c.density - d.density) < 1e-12);
}

TEST_CASE("reverse loading: tangent exact on reversed plastic returns, fuzz clean", "[reverse][tangent][fuzz]") {
  for (auto ref : {ReverseParameters::Reference::surface, ReverseParameters::Reference::loading})
  for (FlowDirection dir : {FlowDirection::implicit, FlowDirection::secant}) {
    UpdateOptions o;
    o.flow_direction = dir;
    ModelParameters model = reverse_model(0.2);
    model.reverse.reference = ref;
    const NanopowderMaterial mat(model, o);
    INFO("reference " << (ref == ReverseParameters::Reference::loading ? "loading" : "surface"));
    // along the uniaxial unloading, where the deviator has turned against the fabric
    MaterialState s = testing::process_state(mat, 0, 0, 3.0), next;
    int reversed_plastic = 0;
    for (int k = 0; k < 400 && -s.stress(2, 2) > 0.05; ++k) {
      const Vector6 de = testing::diagonal_increment(0.05, -0.03, 1.0, 2e-4);
      Matrix6 D;
      const UpdateResult r = mat.update(s, de, next, &D);
      REQUIRE(r.success);
      const Vector6 dev = deviator(to_mandel(next.stress));
      if (r.plastic && r.substeps == 1 && dev.norm() > 1e-6 && dev.dot(s.fabric) < -0.5 * dev.norm() && k % 10 == 0) {
        bool branch_changed = false;
        const Matrix6 fd = testing::fd_tangent(mat, s, de, 1e-7, &branch_changed);
        if (!branch_changed) {
          ++reversed_plastic;
          INFO("direction " << int(dir) << " step " << k << "\nanalytic\n" << D << "\nfd\n" << fd);
          CHECK((D - fd).norm() <= 1e-5 * fd.norm());
        }
      }
      s = next;
    }
    CHECK(reversed_plastic >= 5);
    const TangentCheck c = check_tangent(mat, 200, 5, 1e-4);
    INFO("random states: checked " << c.checked << ", skipped " << c.skipped_branch_change << ", max relative error "
                                   << c.max_relative_error);
    CHECK(c.failed == 0);
    CHECK(c.checked > 150);
    testing::check_fuzz_clean(mat, 5000, 40);
  }
}

TEST_CASE("reverse loading with a small ratio and the calibrated model: fuzz clean, tangent exact", "[reverse][fuzz]") {
  // data/models/calibrated.json (ratio 0.036): its scaled return runs with 2G / h^2 up to ~800 x
  // 2G; a compaction with a reversed deviator at low density did not converge (101 of 10^6 fuzz
  // increments) until R1 was measured in the units of R0
  for (FlowDirection dir : {FlowDirection::implicit, FlowDirection::secant}) {
    UpdateOptions o;
    o.flow_direction = dir;
    const NanopowderMaterial mat(read_model_file(std::string(NANOPRESS_SOURCE_DIR) + "/data/models/calibrated.json"), o);
    REQUIRE(mat.parameters().reverse.active());
    testing::check_fuzz_clean(mat, 100000, 400);
  }
}

TEST_CASE("reverse loading: the end weight trades the branch for the unloaded densities", "[reverse][calibration]") {
  // curves of one material fitted with another softening, so that no ratio matches both the
  // branches and their ends: the fit with all the weight on the ends must end nearer the data's
  // unloaded densities than the fit with none, at another ratio
  const NanopowderMaterial truth(testing::paper_model_with(0.05, 0.3, 0.15, 0.1));
  const std::vector<calibration::ProcessCurve> curves = point_curves(truth, {{0.0, 0.0}, {0.0, 1.0}, {0.5, 1.0}});
  ModelParameters start = testing::paper_model_with(0.2, 0.5);
  start.reverse = ReverseParameters{};
  auto end_rms = [](const calibration::ReverseFit& f) {
    double ss = 0;
    for (const auto& q : f.processes) ss += (q.rho_unloaded_model - q.rho_unloaded_dem) * (q.rho_unloaded_model - q.rho_unloaded_dem);
    return std::sqrt(ss / double(f.processes.size()));
  };
  const calibration::ReverseFit rows_only = calibration::fit_reverse(curves, start, 0.001, 0.0);
  const calibration::ReverseFit ends_only = calibration::fit_reverse(curves, start, 0.001, 1.0);
  REQUIRE(rows_only.fitted);
  REQUIRE(ends_only.fitted);
  INFO("ratio " << rows_only.ratio << " / " << ends_only.ratio << ", unloaded RMS " << end_rms(rows_only) << " / "
                << end_rms(ends_only));
  CHECK(end_rms(ends_only) < end_rms(rows_only));
  CHECK(ends_only.ratio != Approx(rows_only.ratio).epsilon(0.01));
  CHECK(ends_only.end_weight == 1.0);
  CHECK_THROWS_WITH(calibration::fit_reverse(curves, start, 0.001, 1.5), Catch::Contains("end weight"));
}

TEST_CASE("reverse loading: the fit recovers the ratio and the memory strain of a material", "[reverse][calibration]") {
  const ModelParameters truth = testing::paper_model_with(0.05, 0.3, 0.15, 0.1);
  const NanopowderMaterial mat(truth);
  const std::vector<calibration::ProcessCurve> curves = point_curves(mat, {{0.0, 0.0}, {0.0, 1.0}, {1.0, 1.0}});
  ModelParameters start = truth;
  start.reverse = ReverseParameters{};
  const calibration::ReverseFit f = calibration::fit_reverse(curves, start, 0.001, 0.5);
  INFO("ratio " << f.ratio << " memory " << f.memory_strain << " rms " << f.rms_rho << " (off " << f.rms_rho_off << ")");
  REQUIRE(f.fitted);
  CHECK(f.processes.size() == 2);  // 1:1 is not a reverse-loading process
  // The memory strain is barely identifiable from these curves (the fabric saturates within the
  // first few % of plastic strain whatever it is): the best misfits over the grid 0.02 / 0.05 /
  // 0.1 / 0.2 are 1.1 / 0.82 / 1.2 / 1.7e-5 (9.5 / 9.3 / 9.7e-6 at 0.05 / 0.1 / 0.2 with one
  // material increment per softened step, which picked 0.1), against 8e-3 at 0.5. The fit must
  // land in that valley and recover the ratio there.
  CHECK(f.memory_strain >= 0.05);
  CHECK(f.memory_strain <= 0.2);
  CHECK(f.ratio == Approx(0.15).epsilon(0.03));
  CHECK(f.rms_rho < 1e-4);
  CHECK(f.rms_rho_off > 0.003);
}

TEST_CASE("reverse loading: an outlier process does not drag the fitted ratio (robust loss in units of 2 SEM)",
          "[reverse][calibration]") {
  // four processes of one material, SEM 5e-4 in density on every row; the unloading of one of
  // them moved by +0.01 (20 SEM, a springback no ratio gives with the others'). The Cauchy loss
  // ln(1 + (d / 2 SEM)^2) keeps the ratio of the other three; least squares (the fit before
  // session 20) moved it to raise all four unloaded densities towards the outlier
  const ModelParameters truth = testing::paper_model_with(0.05, 0.3, 0.15, 0.1);
  const NanopowderMaterial mat(truth);
  std::vector<calibration::ProcessCurve> curves = point_curves(mat, {{0.0, 0.0}, {0.0, 1.0}, {0.5, 1.0}, {0.0, 0.5}});
  for (calibration::ProcessCurve& c : curves) {
    auto& cols = c.avg.columns;
    cols["density_sem"] = std::vector<double>(c.avg.rows(), 5e-4);
    if (c.kx == 0.0 && c.ky == 0.5)
      for (std::size_t i = 0; i < c.avg.rows(); ++i)
        if (cols.at("phase")[i] != 0.0) cols.at("density")[i] += 0.01;
  }
  ModelParameters start = truth;
  start.reverse = ReverseParameters{};
  const calibration::ReverseFit f = calibration::fit_reverse(curves, start, 0.001, 0.9);
  REQUIRE(f.fitted);
  REQUIRE(f.processes.size() == 4);
  INFO("ratio " << f.ratio << " memory " << f.memory_strain);
  CHECK(f.ratio == Approx(0.15).epsilon(0.05));
  for (const auto& q : f.processes) {
    INFO(q.name << ": unloaded model " << q.rho_unloaded_model << ", data " << q.rho_unloaded_dem);
    if (q.name == "0:0.5") CHECK(q.rho_unloaded_dem - q.rho_unloaded_model > 0.008);  // left where it is
    else CHECK(std::abs(q.rho_unloaded_model - q.rho_unloaded_dem) < 1e-3);
  }
}

TEST_CASE("reverse loading, reference = loading: the reversed deviator is held at ratio x the deviator of the last "
          "forward plastic step, on every process", "[reverse]") {
  // the calibrated model with ratio 0.3; "0;0" ends its loading with a deviator 3x that of 0.5:1
  const double ratio = 0.3;
  ModelParameters model = read_model_file(std::string(NANOPRESS_SOURCE_DIR) + "/data/models/calibrated.json");
  model.reverse.ratio = ratio;
  model.reverse.reference = ReverseParameters::Reference::surface;
  const NanopowderMaterial by_surface(model);
  model.reverse.reference = ReverseParameters::Reference::loading;
  const NanopowderMaterial by_loading(model);
  struct Unloading {
    double tau_end = 0, tau_reversed = 0;  // the deviator at the end of loading; the mean reversed one
  };
  auto unload_reversed = [&](const NanopowderMaterial& m, double kx, double ky) {
    MaterialState s = testing::process_state(m, kx, ky, 3.0), next;
    Unloading u;
    u.tau_end = deviator(to_mandel(s.stress)).norm();
    // the end of the loading is a forward plastic step: it sets tau_load
    CHECK(s.tau_load == Approx(u.tau_end).epsilon(1e-12));
    const double tau_load = s.tau_load;
    double sum = 0.0;
    int reversed = 0;
    for (int k = 0; k < 100000 && -s.stress(2, 2) > 0.0; ++k) {
      const UpdateResult r = m.update(s, testing::diagonal_increment(kx, ky, 1.0, 1e-4), next, nullptr);
      REQUIRE(r.success);
      const Vector6 dev = deviator(to_mandel(next.stress));
      if (r.plastic && dev.dot(s.fabric) < -0.9 * dev.norm() * s.fabric.norm()) {
        sum += dev.norm();
        ++reversed;
      }
      s = next;
    }
    CHECK(s.tau_load == tau_load);  // no forward plastic step while unloading
    REQUIRE(reversed > 20);
    u.tau_reversed = sum / reversed;
    return u;
  };
  const Unloading l00 = unload_reversed(by_loading, 0, 0), l05 = unload_reversed(by_loading, 0.5, 1);
  const Unloading s00 = unload_reversed(by_surface, 0, 0), s05 = unload_reversed(by_surface, 0.5, 1);
  INFO("loading: 0;0 " << l00.tau_reversed << " of " << l00.tau_end << ", 0.5;1 " << l05.tau_reversed << " of "
                       << l05.tau_end << "; surface: 0;0 " << s00.tau_reversed << ", 0.5;1 " << s05.tau_reversed);
  REQUIRE(l00.tau_end > 2.0 * l05.tau_end);
  // ratio x tau_load on both (the smooth minimum with tau_f and the fabric's |m| < 1 within 6 %)
  CHECK(l00.tau_reversed / l00.tau_end == Approx(ratio).epsilon(0.06));
  CHECK(l05.tau_reversed / l05.tau_end == Approx(ratio).epsilon(0.06));
  // with `surface` the reversed strength follows tau_f(p), nearly the same for both processes
  CHECK(s00.tau_reversed / s05.tau_reversed < 1.5);
  CHECK(s05.tau_reversed > 1.5 * ratio * s05.tau_end);
}

TEST_CASE("yield.reverse.reference: read, written, and an unknown value refused", "[reverse][model]") {
  nlohmann::json j = nlohmann::json::parse(read_text(std::string(NANOPRESS_SOURCE_DIR) + "/data/models/calibrated.json"));
  j["yield"]["reverse"]["reference"] = "loading";
  CHECK(parse_model_json(j.dump(), "m.json").reverse.reference == ReverseParameters::Reference::loading);
  j["yield"]["reverse"]["reference"] = "surface";
  CHECK(parse_model_json(j.dump(), "m.json").reverse.reference == ReverseParameters::Reference::surface);
  j["yield"]["reverse"].erase("reference");  // model files before session 10
  CHECK(parse_model_json(j.dump(), "m.json").reverse.reference == ReverseParameters::Reference::surface);
  j["yield"]["reverse"]["reference"] = "loaded";
  CHECK_THROWS_WITH(parse_model_json(j.dump(), "m.json"),
                    Catch::Contains("m.json") && Catch::Contains("yield.reverse.reference") &&
                        Catch::Contains("allowed: \"surface\", \"loading\""));
}

TEST_CASE("yield.reverse out of range is refused, read from a file or built in code", "[reverse][model]") {
  ModelParameters p = reverse_model();
  p.reverse.ratio = 0.01;
  CHECK_THROWS_WITH(p.validate(), Catch::Contains("yield.reverse.ratio") && Catch::Contains("[0.02, 1]"));
  p = reverse_model();
  p.reverse.memory_strain = 0.0;
  CHECK_THROWS_WITH(p.validate(), Catch::Contains("yield.reverse.memory_strain"));
}
