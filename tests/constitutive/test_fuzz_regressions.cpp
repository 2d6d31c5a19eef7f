// Regression tests for what fuzz/ found in the model-file reader and the return mapping
// (docs/reliability.md, "Fuzzing"). The crashing inputs are kept in fuzz/regressions/<target>/
// and replayed by scripts/fuzz.sh; here the same inputs run through the plain build.
#include <catch2/catch.hpp>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include "test_helpers_material.hpp"

#include "../fuzz_regression_input.hpp"

using namespace nanopress::constitutive;

namespace {

/// Replays a fuzzer's chain of strain increments (Mandel rows) from s; each must succeed, and
/// `check` sees every result (s ends at the last).
template <std::size_t N, class Check>
void replay(const NanopowderMaterial& mat, MaterialState& s, const double (&de_all)[N][6], Check check) {
  for (const auto& d : de_all) {
    Vector6 de;
    for (int i = 0; i < 6; ++i) de[i] = d[i];
    MaterialState n;
    const UpdateResult r = mat.update(s, de, n, nullptr);
    REQUIRE(r.success);
    check(r, n);
    s = n;
  }
}

}  // namespace

TEST_CASE("fuzz: a number that overflows a double is a clean model-file error, not a json exception", "[model][fuzz]") {
  // fuzz_model_file crash-900965d5...: "1e400008" made nlohmann throw out_of_range.406, which
  // escaped the reader's catch of parse errors (an uncaught exception, not a message)
  const std::string text = regression_input("fuzz_model_file/crash-900965d5ebe78e3d502c9dbfcbf0ea831234ef9f");
  CHECK_THROWS_MATCHES(parse_model_json(text, "m.json"), std::invalid_argument,
                       Catch::Message("m.json: not valid JSON: [json.exception.out_of_range.406] number overflow "
                                      "parsing '1e400008'"));
  CHECK_THROWS_WITH(parse_model_json(R"({"elastic": {"k1_GPa": 1e400}})", "m.json"),
                    Catch::StartsWith("m.json: not valid JSON") && Catch::Contains("1e400"));
}

TEST_CASE("fuzz: elastic.law of the wrong type and an unknown version are refused by key", "[model][fuzz]") {
  // found while checking the reader for the json exceptions above: "law": 5 threw
  // type_error.302 from json::value(); the version was never checked
  CHECK_THROWS_WITH(parse_model_json(regression_input("fuzz_model_file/law_not_a_string.json"), "m.json"),
                    "m.json: elastic.law must be a string (allowed: K_rho_eq15, nu_rho)");
  std::string v2 = regression_input("fuzz_model_file/law_not_a_string.json");
  v2.replace(v2.find("\"law\": 5"), 8, "\"law\": \"nu_rho\"");
  v2.replace(v2.find("\"version\": 1"), 12, "\"version\": 2");
  CHECK_THROWS_WITH(parse_model_json(v2, "m.json"), "m.json: version = 2 is not supported (allowed: 1)");
  v2.replace(v2.find("\"version\": 2"), 12, "\"version\": 1");
  CHECK_NOTHROW(parse_model_json(v2, "m.json"));
}

TEST_CASE("fuzz: a NaN rho_plast is a reported failure, not a read past the p_a table", "[return][fuzz]") {
  // fuzz_return_mapping crash-453ac194...: a state with rho_plast = NaN (and NaN density and
  // shear stresses) sent ApexTable::evaluate's interval search past the end of the table
  // (heap-buffer-overflow under ASan)
  const NanopowderMaterial mat(testing::paper_model());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  CHECK(std::isnan(mat.surface().at(nan).p_a));
  CHECK(std::isnan(mat.surface().f(0.1, 0.0, nan)));

  MaterialState s;  // as decoded by NANOPRESS_FUZZ_PRINT=1 fuzz_return_mapping crash-453ac194...
  Vector6 m;
  m << 9.8162295819023819e-127, -3.7007424117882264e-27, 2.2816539275085368e-306, nan, nan, nan;
  s.stress = from_mandel(m);
  s.density = nan;
  s.density_plast = nan;
  s.path_dp = s.path_dtau = nan;
  Vector6 de;
  de << -1.1425745317040176e-232, -4.5621920302270282e+209, 8.940035989089878e-110, 5.3205098083748736e+62,
      1.2226745401541001e-308, 9.0037948371581005e-210;
  MaterialState out;
  Matrix6 D;
  UpdateResult r = mat.update(s, de, out, &D);
  CHECK_FALSE(r.success);
  CHECK(std::string(r.reason).size() > 0);

  // only rho_plast NaN, everything else an ordinary state and increment
  MaterialState t = mat.initial_state(0.5, 0.1);
  t.density_plast = nan;
  r = mat.update(t, testing::diagonal_increment(0, 0, 1, -1e-3), out, &D);
  CHECK_FALSE(r.success);
  // refused at the door since R1 (before: "non-finite trial state" from the NaN p_a)
  CHECK(std::string(r.reason) == "inadmissible state: rho or rho_plast outside (0, 2)");
}

TEST_CASE("fuzz (R1): a garbage state is a reported failure, not a success with non-finite results",
          "[return][fuzz]") {
  // fuzz/regressions/fuzz_return_mapping/ (was fuzz/open/): absurd states and increments came
  // back with success = true and a non-finite tangent or state. update() now refuses a
  // non-finite or inadmissible state and turns a non-finite result into a failure.
  const NanopowderMaterial mat(testing::paper_model());
  auto check = [&](const MaterialState& s, const Vector6& de) {
    MaterialState out;
    Matrix6 D = Matrix6::Zero();
    const UpdateResult r = mat.update(s, de, out, &D);
    const bool finite = out.stress.allFinite() && std::isfinite(out.density) && std::isfinite(out.density_plast) &&
                        std::isfinite(out.path_dp) && std::isfinite(out.path_dtau) && D.allFinite();
    CHECK((!r.success || finite));
  };
  const double g = -1.5650083984183526e-209;  // crash-1f42017f...: success, non-finite tangent
  MaterialState a;
  Vector6 m;
  m << 5.6545256187953462e-191, g, g, g, g, g;
  a.stress = from_mandel(m);
  a.density = a.density_plast = a.path_dp = a.path_dtau = g;
  Vector6 de;
  de << -1.5650083977962372e-209, 2.8396262443943004e+238, 2.83962658533945e+238, -5.5159145632895626e-243,
      -1.5470696320609933e+37, 5.4873766599811873e+303;
  check(a, de);
  MaterialState b;  // crash-7b7b3c37...: success, rho = -0 and a NaN path direction passed through
  m << 2.5119545330519459e+47, 11813072666625, 4.2579622959283816e-42, 5.3842730153919757e-123,
      -2.3402665024573664e-260, 3.1651450395600853e-264;
  b.stress = from_mandel(m);
  b.density = -3.8188840409863194e-120;
  b.density_plast = 1.062642529382547e+248;
  b.path_dp = std::numeric_limits<double>::quiet_NaN();
  b.path_dtau = -3.8402868402161668e+304;
  de << 9.1768125693923647e+95, -2.8557812985500175e-246, 1.3449771793745318e-284, 0, 0, 0;
  check(b, de);
}

TEST_CASE("fuzz: a tension cut-off at a tiny extrapolated p_a stays on or inside the surface", "[return][fuzz]") {
  // fuzz_return_mapping crash-186f9649... (session 10): a 50 GPa tension state at rho_plast 0.064
  // (far below the p_a table) put on the cut-off, then two isotropic extensions; the last result
  // was reported with f = 8.1e-9 > 1e-9
  const NanopowderMaterial mat(read_model_file(std::string(NANOPRESS_SOURCE_DIR) + "/data/models/paper.json"));
  MaterialState s;
  Vector6 m;
  m << 50, 50, 50, 49.999999999999993, 49.999999999999993, -49.999999999999993;
  s.stress = from_mandel(m);
  s.density = 0.99999999999999956;
  s.density_plast = 0.063566681762604882;
  s.path_dp = 0.81795603990063215;
  s.path_dtau = -0.57528072867955127;
  const double de_all[4][6] = {
      {0, 0, -3.7706866921680453e-05, 0, 0, 0},
      {3.4688325536893948e-10, 2.3708015389134884e-10, 2.7176699451103026e-10, 3.9990469764435007e-10,
       -7.5495588378893967e-10, 8.8978926945969776e-10},
      {-0.0012988343447363714, -0.0012988343447363714, -0.0012988343447363714, 0, 0, 0},
      {-0.016612690290314761, -0.016612690290314761, -0.016612690290314761, 0, 0, 0}};
  replay(mat, s, de_all, [&](const UpdateResult& r, const MaterialState& n) {
    const YieldPoint y = mat.surface().at(n.density_plast);
    INFO("p " << pressure(n.stress) << " tau " << tau_norm(n.stress) << " p_a " << y.p_a << " p_cut " << y.p_cut
              << " tension " << r.tension_cutoff << " f " << mat.yield_function(n));
    CHECK(mat.yield_function(n) <= 1e-9);
    // the stored stress is the return's own: f as converged (1e-11), not 9.4e-10 off it as when
    // the trial direction was taken from the deviator of the 0.83 GPa trial stress (R3)
    if (r.plastic) CHECK(std::fabs(mat.yield_function(n)) <= 1e-11);
  });
}

TEST_CASE("fuzz: a large isotropic extension onto the cut-off keeps the stress exactly on it", "[return][fuzz]") {
  // fuzz_return_mapping crash-90bcdfa5... (session 11, fuzz/regressions): a wide state (50 GPa
  // components, rho_plast 0.148, p_a ~ 1e-5 GPa), two small increments, then a 0.18 uniform
  // extension onto the tension cut-off. deviator(d_eps) of the extension kept a trace of a few
  // ulp, which 2G carried into the trial direction: the cut-off state ended at f = 1.3e-9.
  const NanopowderMaterial mat(read_model_file(std::string(NANOPRESS_SOURCE_DIR) + "/data/models/paper.json"));
  MaterialState s;
  Vector6 m;
  m << 24.691987945795262, 17.068583890724199, -15.98332584594435, -49.620273654319696, -36.742215049381301,
      15.29180875680801;
  s.stress = from_mandel(m);
  s.density = 0.99708208371260165;
  s.density_plast = 0.14839601358738377;
  s.path_dp = 0.67179833655790433;
  s.path_dtau = -0.74073409196420326;
  const double de_all[3][6] = {{0, 0, -4.2878376369738664e-06, 0, 0, 0},
                               {0.0044192725226918188, 0.005685028149281901, -0.0043992718207714913,
                                0.0058361165480486582, 0.0050386765868478357, 0.0041272158236528482},
                               {0.18375208027033268, 0.18375208027033268, 0.18375208027033268, 0, 0, 0}};
  replay(mat, s, de_all, [&](const UpdateResult& r, const MaterialState& n) {
    const double f = mat.yield_function(n);
    INFO("p " << pressure(n.stress) << " tau " << tau_norm(n.stress) << " tension " << r.tension_cutoff << " f " << f);
    CHECK(f <= 1e-12);
  });
  CHECK(pressure(s.stress) < 0.0);  // it did end on the tension side
}
