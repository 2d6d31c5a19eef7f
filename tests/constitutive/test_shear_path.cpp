// The shear hardening's path memory (ShearPathMemory, yield.shear_hardening.path): psi follows
// the strain path's ratio whatever the cut, the rates it sets are those of a model with the
// factors built in, the bound on the saturation holds, the tangent and the fuzz, the model file.
#include <catch2/catch.hpp>
#include <cmath>
#include <string>

#include "nanopress/constitutive/material.hpp"
#include "nanopress/constitutive/model_parameters.hpp"
#include "test_helpers_material.hpp"

using namespace nanopress::constitutive;

namespace {

// tests/data/model_shear_hardening.json with a path memory
ModelParameters path_model(double eta_ratio_slope, double eta_lode_slope, double recovery_ratio_slope) {
  ModelParameters m = read_model_file(std::string(NANOPRESS_SOURCE_DIR) + "/tests/data/model_shear_hardening.json");
  m.shear.path.present = true;
  m.shear.path.eta_ratio_slope = eta_ratio_slope;
  m.shear.path.eta_lode_slope = eta_lode_slope;
  m.shear.path.recovery_ratio_slope = recovery_ratio_slope;
  m.validate();
  return m;
}

}  // namespace

TEST_CASE("path memory: psi follows the strain path's ratio, the same however the path is cut", "[shear][path]") {
  const NanopowderMaterial mat(path_model(1.0, -0.2, 0.5));
  // one increment by hand: psi 0.2, uniaxial compression 0.01 (ratio sqrt(2/3)), memory 0.02
  MaterialState s = mat.initial_state(0.32), n;
  s.path_ratio = 0.2;
  REQUIRE(mat.update(s, testing::diagonal_increment(0, 0, 1, -0.01), n, nullptr).success);
  const double r = std::sqrt(2.0 / 3.0), w = 1.0 - std::exp(-0.01 / 0.02);
  CHECK(n.path_ratio == Approx(0.2 + w * (r - 0.2)).epsilon(1e-14));
  // the same compaction in 4 parts leaves the same psi (the weight is exponential in the strain)
  MaterialState q = s;
  for (int k = 0; k < 4; ++k) {
    REQUIRE(mat.update(q, testing::diagonal_increment(0, 0, 1, -0.0025), n, nullptr).success);
    q = n;
  }
  CHECK(q.path_ratio == Approx(0.2 + w * (r - 0.2)).epsilon(1e-13));
  // an opening and a pure shear keep it
  REQUIRE(mat.update(q, testing::diagonal_increment(0, 0, 1, 1e-4), n, nullptr).success);
  CHECK(n.path_ratio == q.path_ratio);
  REQUIRE(mat.update(q, testing::diagonal_increment(1, -1, 0, 1e-4), n, nullptr).success);
  CHECK(n.path_ratio == q.path_ratio);
  // along a process psi is its ratio |dev| / |tr| of (kx, ky, 1) once the powder has compacted
  // over many memory strains: "0:0" sqrt(6) / 3, "0.5:1" 0.5 / (2.5 sqrt 6) sqrt 6 ..., "1:1" 0
  const MaterialState a = testing::process_state(mat, 0, 0, 0.05);
  // (the start's psi = 0 is forgotten as exp(-ln(rho / 0.32) / 0.02): ~1e-5 by rho = 0.40)
  CHECK(a.path_ratio == Approx(std::sqrt(6.0) / 3.0).epsilon(1e-4));
  const MaterialState b = testing::process_state(mat, 0.5, 1, 0.05);
  CHECK(b.path_ratio == Approx(std::sqrt(1.0 / 6.0) / 2.5).epsilon(1e-4));  // dev (-1/3, 1/6, 1/6) / 2.5
  CHECK(testing::process_state(mat, 1, 1, 0.05).path_ratio == 0.0);
  // a path beyond ratio_max (0:-0.5, |dev| / |tr| = 2.16) is held at it
  CHECK(testing::process_state(mat, 0, -0.5, 0.05).path_ratio == Approx(1.5).epsilon(1e-4));
  // a model without the memory keeps psi 0, and refuses a state that has one
  const NanopowderMaterial plain(read_model_file(std::string(NANOPRESS_SOURCE_DIR) + "/tests/data/model_shear_hardening.json"));
  CHECK(testing::process_state(plain, 0, 0, 0.05).path_ratio == 0.0);
  const UpdateResult refused = plain.update(a, testing::diagonal_increment(0, 0, 1, -1e-3), n, nullptr);
  CHECK_FALSE(refused.success);
  CHECK(std::string(refused.reason).find("path ratio") != std::string::npos);
}

namespace {

/// One increment along the process kx:ky from a state loaded along it, with the path model `mp`
/// and with the model without the memory whose eta and recovery density carry the factors the
/// state's psi and fabric give (the fabric's Lode parameter +-1 by symmetry, times |m|): the same
/// results where the two have the same saturation.
void check_against_built_in_factors(const ModelParameters& mp, double kx, double ky, double pz, double lode) {
  const NanopowderMaterial with(mp);
  const MaterialState s = testing::process_state(with, kx, ky, pz);
  REQUIRE(s.shear_offset > 0.0);
  REQUIRE(s.shear_offset < 0.9 * mp.shear.saturation());
  const double psi = s.path_ratio, l = lode * s.fabric.norm();
  ModelParameters plain = mp;
  plain.shear.path = ShearPathMemory{};
  double fe, fr;
  mp.shear.path.factors(psi, l, fe, fr);
  plain.shear.eta = mp.shear.eta * fe;
  plain.shear.recovery_density = mp.shear.recovery_density * fr;
  REQUIRE(plain.shear.saturation() == Approx(mp.shear.saturation()).epsilon(1e-15));
  const NanopowderMaterial without(plain);
  MaterialState s0 = s;
  s0.path_ratio = 0.0;
  const Vector6 de = testing::diagonal_increment(kx, ky, 1, -0.002);
  MaterialState n1, n0;
  const UpdateResult r1 = with.update(s, de, n1, nullptr), r0 = without.update(s0, de, n0, nullptr);
  REQUIRE(r1.success);
  REQUIRE(r0.success);
  REQUIRE(r1.plastic);
  INFO(kx << ":" << ky << ", slopes " << mp.shear.path.eta_ratio_slope << ", " << mp.shear.path.eta_lode_slope << ", "
          << mp.shear.path.recovery_ratio_slope << ": psi " << psi << ", l " << l << ", offset " << s.shear_offset
          << " -> " << n1.shear_offset);
  CHECK(n1.shear_offset != s.shear_offset);
  CHECK(n1.shear_offset == Approx(n0.shear_offset).epsilon(1e-10));
  CHECK(n1.density_plast == Approx(n0.density_plast).epsilon(1e-12));
  CHECK((n1.stress - n0.stress).norm() <= 1e-10 * n0.stress.norm());
}

}  // namespace

TEST_CASE("path memory: the rates are the file's times exp(slope (psi - reference) + lode slope l)", "[shear][path]") {
  // With no threshold and no recovery slope C does not see the memory's factors of eta (its
  // bound is the recovery's and the fade's): "0:0" (fabric on the compression meridian, l = -1)
  // and "0:1" (extension, +1) update as the model without the memory with eta built in.
  for (const auto& [a, b] : {std::pair{0.8, 0.0}, {0.0, 0.3}, {1.2, -0.25}}) {
    ModelParameters mp = path_model(a, b, 0.0);
    mp.shear.threshold = 0.0;
    check_against_built_in_factors(mp, 0, 0, 0.03, -1.0);
    check_against_built_in_factors(mp, 0, 1, 0.03, +1.0);
  }
  // The recovery's factor, where the threshold's term sets C (eta threshold 0.36, the recovery
  // term above it at every psi): the same with the recovery density built in.
  for (double c : {0.6, -0.6}) {
    ModelParameters mp = path_model(0.0, 0.0, c);
    mp.shear.threshold = 0.36 / mp.shear.eta;
    mp.validate();
    check_against_built_in_factors(mp, 0, -0.3, 0.03, -1.0);
  }
}

TEST_CASE("path memory: the same in rotated axes (the fabric's Lode parameter from its shear components too)",
          "[shear][path]") {
  const NanopowderMaterial mat(path_model(1.0, 0.3, 0.5));
  const MaterialState s = testing::process_state(mat, 0, 0.3, 0.03);  // l between the meridians (0:0.5 has l = 0)
  const Eigen::Matrix3d Q = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, -0.5).normalized()).toRotationMatrix();
  auto rotated = [&](const Vector6& v) { return Vector6(to_mandel(Eigen::Matrix3d(Q * from_mandel(v) * Q.transpose()))); };
  MaterialState r = s;
  r.stress = Q * s.stress * Q.transpose();
  r.fabric = rotated(s.fabric);
  const Vector6 de = testing::diagonal_increment(0, 0.3, 1, -0.002);
  MaterialState n, nr;
  REQUIRE(mat.update(s, de, n, nullptr).success);
  REQUIRE(mat.update(r, rotated(de), nr, nullptr).success);
  CHECK(nr.shear_offset == Approx(n.shear_offset).epsilon(1e-11));
  CHECK(nr.path_ratio == Approx(n.path_ratio).epsilon(1e-13));
  CHECK((nr.stress - Q * n.stress * Q.transpose()).norm() <= 1e-11 * n.stress.norm());
  // and the Lode parameter matters here: without its slope the offset grows otherwise
  const NanopowderMaterial no_lode(path_model(1.0, 0.0, 0.5));
  MaterialState m;
  REQUIRE(no_lode.update(s, de, m, nullptr).success);
  CHECK(std::fabs(m.shear_offset - n.shear_offset) > 1e-6 * n.shear_offset);
}

TEST_CASE("path memory: a more sheared path hardens faster, 1:1 is untouched", "[shear][path]") {
  ModelParameters m = path_model(1.0, 0.0, 0.0);
  m.shear.threshold = 0.0;  // C then does not depend on eta: the memory's factor alone differs
  const NanopowderMaterial with(m);
  ModelParameters flat = m;
  flat.shear.path.eta_ratio_slope = 0.0;
  REQUIRE(flat.shear.saturation() == m.shear.saturation());
  const NanopowderMaterial same_c(flat);
  // "0:-0.2" (psi 1.14 > 0.5): more offset and a less dense compact at equal p_z than at slope 0;
  // "0.75:1" (psi 0.074 < 0.5): less offset
  const MaterialState a = testing::process_state(with, 0, -0.2, 0.05), b = testing::process_state(same_c, 0, -0.2, 0.05);
  CHECK(a.shear_offset > b.shear_offset);
  CHECK(a.density < b.density);
  const MaterialState c = testing::process_state(with, 0.75, 1, 0.05), d = testing::process_state(same_c, 0.75, 1, 0.05);
  CHECK(c.shear_offset < d.shear_offset);
  // uniform compression: psi stays 0 (no deviator in the increments)
  const MaterialState e = testing::process_state(with, 1, 1, 0.5), f = testing::process_state(same_c, 1, 1, 0.5);
  CHECK(e.density == f.density);
  CHECK(e.shear_offset == 0.0);
}

TEST_CASE("path memory: the saturation bound holds at every psi and l, compaction never shrinks the surface",
          "[shear][path]") {
  // C is taken at the largest eta and the least recovery density psi in [0, ratio_max] and
  // l in [-1, 1] give: at each of them the bound of ShearHardening holds
  for (const auto& [a, b, c] : {std::tuple{1.2, -0.2, 0.5}, {-1.0, 0.3, -0.8}, {0.0, 0.0, 2.0}}) {
    const ModelParameters m = path_model(a, b, c);
    const ShearHardening& sh = m.shear;
    const double C = sh.saturation(), w = sh.fade_end - sh.fade_start;
    for (double psi : {0.0, 0.25, 0.5, 1.0, 1.5})
      for (double l : {-1.0, 0.0, 1.0}) {
        const double eta = sh.eta * std::exp(a * (psi - 0.5) + b * l);
        const double rec = sh.recovery_density * std::exp(c * (psi - 0.5));
        INFO("slopes " << a << ", " << b << ", " << c << " at psi " << psi << ", l " << l);
        CHECK(std::max(C / rec, eta * sh.threshold) + 1.5 * C / w <= 1.0 - sh.hardening_floor + 1e-12);
      }
  }
}

TEST_CASE("path memory: tangent exact and fuzz clean for both flow rules", "[shear][path][tangent][fuzz]") {
  // the rates are the old state's, fixed over an increment: the tangent keeps its form
  testing::check_tangent_and_fuzz_both_rules(path_model(1.2, -0.2, 0.5), 300, 17, 200, 20000, 100);
}

TEST_CASE("yield.shear_hardening.path in a model file: read, and out of range refused by key", "[shear][path][model]") {
  auto with = [](const std::string& path) {
    return testing::model_text_with_shear(
        R"({"eta": 0.1, "threshold": 1, "recovery_density": 0.1, "fade_rho_plast": [0.45, 0.55], "path": )" + path + "}");
  };
  const ModelParameters m = parse_model_json(
      with(R"({"eta_ratio_slope": 1.1, "eta_lode_slope": -0.2, "recovery_ratio_slope": 0.4, "memory_strain": 0.03})"),
      "p.json");
  CHECK(m.shear.path.present);
  CHECK(m.shear.path.eta_ratio_slope == 1.1);
  CHECK(m.shear.path.eta_lode_slope == -0.2);
  CHECK(m.shear.path.recovery_ratio_slope == 0.4);
  CHECK(m.shear.path.memory_strain == 0.03);
  CHECK(m.shear.path.reference_ratio == 0.5);  // defaults
  CHECK(m.shear.path.ratio_max == 1.5);
  // the largest eta: exp(1.1 x 1.0 + 0.2); the least recovery density: 0.1 exp(-0.4 x 0.5)
  CHECK(m.shear.path.eta_factor_max() == Approx(std::exp(1.3)).epsilon(1e-15));
  CHECK(m.shear.path.recovery_factor_min() == Approx(std::exp(-0.2)).epsilon(1e-15));
  const double rmin = 0.1 * std::exp(-0.2);
  // C = min(0.5 / (1 / rmin + 15), (0.5 - eta_max threshold) w / 1.5): here the threshold's, 0.0089
  CHECK(m.shear.saturation() ==
        Approx(std::min(0.5 / (1.0 / rmin + 15.0), (0.5 - 0.1 * std::exp(1.3)) * 0.1 / 1.5)).epsilon(1e-14));
  CHECK(m.shear.saturation() < 0.5 * 0.02);  // the file's eta alone would give 0.02
  const ModelParameters empty = parse_model_json(with("{}"), "p.json");  // the block alone: psi tracked, slopes 0
  CHECK(empty.shear.path.present);
  CHECK(empty.shear.path.eta_factor_max() == 1.0);
  const std::string k = "yield.shear_hardening.path";
  for (auto [block, key] : {std::pair{R"({"eta_ratio_slope": 6})", k + ".eta_ratio_slope"},
                            {R"({"eta_lode_slope": -3})", k + ".eta_lode_slope"},
                            {R"({"recovery_ratio_slope": 5.5})", k + ".recovery_ratio_slope"},
                            {R"({"memory_strain": 0})", k + ".memory_strain"},
                            {R"({"ratio_max": 20})", k + ".ratio_max"},
                            {R"({"reference_ratio": 2})", k + ".reference_ratio"},
                            // eta 0.1 exp(1.4 x 1.0) x threshold 1 = 0.41 > 0.4
                            {R"({"eta_ratio_slope": 1.4})", k + ".eta_ratio_slope"},
                            {R"({"rate": 1})", k}}) {
    INFO(block);
    testing::check_model_refused(with(block), "p.json", key);
  }
}
