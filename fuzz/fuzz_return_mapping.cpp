// libFuzzer target: the return mapping of constitutive/ (NanopowderMaterial::update) with the
// coefficients of data/models/paper.json (embedded at build time). The bytes choose a state
// and a short chain of strain increments, in one of three modes:
//   0  admissible: rho, rho_plast, p in [p_cut, p_a], tau up to Eq. (14)'s tau(p), a deviator
//      direction and a last path direction; increments of 1e-9 ... 0.2 strain;
//   1  wide: any finite state in a generous box (|sigma_ij| <= 50 GPa, rho and rho_plast in
//      [0.05, 1]), possibly outside the surface; increments up to 0.5;
//   2  bits: the state and increment are raw doubles (NaN, inf, denormals included).
// Properties (the contract in material.hpp / docs/material.md): update never throws and never
// crashes; on success every output (stress, rho, rho_plast, path, tangent) is finite, lambda
// >= 0, rho = rho_old exp(-tr d_eps), rho_plast never decreases, a plastic return ends on the
// surface (|f| <= 1e-9; unless substepped) and any other result inside it (f <= 1e-9); in modes 0 and 1 the
// update may fail only with a reason. Mode 2 checks that it does not crash, trip a sanitizer or
// throw, and that a success has finite results (update() refuses inadmissible states since
// the fix of R1, docs/reliability.md; inputs in fuzz/regressions/fuzz_return_mapping/).
// NANOPRESS_FUZZ_LENIENT=1 restores the old mode-2 check (no crash only).
#include <fuzzer/FuzzedDataProvider.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>

#include "fuzz_check.hpp"
#include "nanopress/constitutive/material.hpp"
#include "paper_model_json.hpp"

using namespace nanopress::constitutive;

namespace {

const NanopowderMaterial& material() {
  static const NanopowderMaterial mat(parse_model_json(nanopress_fuzz::paper_model_json, "paper.json"));
  return mat;
}

double raw_double(FuzzedDataProvider& in) {
  std::uint64_t bits = in.ConsumeIntegral<std::uint64_t>();
  double x;
  std::memcpy(&x, &bits, sizeof x);
  return x;
}

Vector6 unit6(FuzzedDataProvider& in) {
  Vector6 v;
  for (int i = 0; i < 6; ++i) v[i] = in.ConsumeFloatingPointInRange(-1.0, 1.0);
  const double n = v.norm();
  if (!(n > 1e-12)) {
    v.setZero();
    v[2] = -1.0;  // uniaxial compression
    return v;
  }
  return v / n;
}

Vector6 deviator_direction(FuzzedDataProvider& in) {
  Vector6 v = deviator(unit6(in));
  const double n = v.norm();
  if (!(n > 1e-12)) {
    v << -1, -1, 2, 0, 0, 0;
    return v / v.norm();
  }
  return v / n;
}

/// A unit stress-path direction of the last plastic step, any angle.
void set_path_direction(FuzzedDataProvider& in, MaterialState& s) {
  const double angle = 6.283185307179586 * in.ConsumeProbability<double>();
  s.path_dp = std::cos(angle);
  s.path_dtau = std::sin(angle);
}

MaterialState admissible_state(FuzzedDataProvider& in, const NanopowderMaterial& mat) {
  MaterialState s;
  s.density = in.ConsumeFloatingPointInRange(0.25, 0.9);
  s.density_plast = in.ConsumeFloatingPointInRange(0.25, 0.75);
  const YieldPoint y = mat.surface().at(s.density_plast);
  const double p = y.p_cut + (y.p_a - y.p_cut) * in.ConsumeProbability<double>();
  const double tau = mat.surface().tau_on_surface(p, s.density_plast) * in.ConsumeProbability<double>();
  s.stress = from_mandel(-p * mandel_identity() + tau * deviator_direction(in));
  set_path_direction(in, s);
  return s;
}

MaterialState wide_state(FuzzedDataProvider& in) {
  MaterialState s;
  Vector6 v;
  for (int i = 0; i < 6; ++i) v[i] = in.ConsumeFloatingPointInRange(-50.0, 50.0);
  s.stress = from_mandel(v);
  s.density = in.ConsumeFloatingPointInRange(0.05, 1.0);
  s.density_plast = in.ConsumeFloatingPointInRange(0.05, 1.0);
  set_path_direction(in, s);
  return s;
}

MaterialState bits_state(FuzzedDataProvider& in) {
  MaterialState s;
  Vector6 v;
  for (int i = 0; i < 6; ++i) v[i] = raw_double(in);
  s.stress = from_mandel(v);
  s.density = raw_double(in);
  s.density_plast = raw_double(in);
  s.path_dp = raw_double(in);
  s.path_dtau = raw_double(in);
  return s;
}

Vector6 increment(FuzzedDataProvider& in, int mode) {
  if (mode == 2) {
    Vector6 v;
    for (int i = 0; i < 6; ++i) v[i] = raw_double(in);
    return v;
  }
  const int kind = in.ConsumeIntegralInRange(0, 7);
  Vector6 dir;
  switch (kind) {
    case 0: dir << -1, -1, -1, 0, 0, 0; break;          // uniform compression
    case 1: dir << 0, 0, -1, 0, 0, 0; break;            // uniaxial ("0;0")
    case 2: dir << 1, 1, 1, 0, 0, 0; break;             // uniform extension
    case 3: dir = deviator_direction(in); break;        // pure shear
    case 4: dir.setZero(); break;                       // no strain at all
    default: dir = unit6(in); break;
  }
  const double lmin = std::log(1e-9), lmax = std::log(mode == 0 ? 0.2 : 0.5);
  const double size = std::exp(lmin + (lmax - lmin) * in.ConsumeProbability<double>());
  if (kind == 4) return dir;
  return (dir.norm() > 0 ? size / dir.norm() : 0.0) * dir;
}

/// NANOPRESS_FUZZ_PRINT=1: print each decoded state and increment (to turn a crashing input
/// into a plain regression test).
void print(const char* what, const MaterialState& s, const Vector6& de) {
  static const bool on = std::getenv("NANOPRESS_FUZZ_PRINT") != nullptr;
  if (!on) return;
  const Vector6 m = to_mandel(s.stress);
  std::fprintf(stderr, "%s: stress (Mandel) %.17g %.17g %.17g %.17g %.17g %.17g rho %.17g rho_plast %.17g path %.17g %.17g\n"
               "   d_eps (Mandel) %.17g %.17g %.17g %.17g %.17g %.17g\n",
               what, m[0], m[1], m[2], m[3], m[4], m[5], s.density, s.density_plast, s.path_dp, s.path_dtau, de[0], de[1],
               de[2], de[3], de[4], de[5]);
}

bool finite_state(const MaterialState& s) {
  return s.stress.allFinite() && std::isfinite(s.density) && std::isfinite(s.density_plast) &&
         std::isfinite(s.path_dp) && std::isfinite(s.path_dtau);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const NanopowderMaterial& mat = material();
  FuzzedDataProvider in(data, size);
  const int mode = in.ConsumeIntegralInRange(0, 2);
  const bool with_tangent = in.ConsumeBool();
  const int steps = in.ConsumeIntegralInRange(1, 6);
  MaterialState s = mode == 0 ? admissible_state(in, mat) : mode == 1 ? wide_state(in) : bits_state(in);
  for (int k = 0; k < steps; ++k) {
    const Vector6 de = increment(in, mode);
    print(k == 0 ? "start" : "next", s, de);
    MaterialState n;
    Matrix6 D = Matrix6::Constant(std::nan(""));
    UpdateResult r;
    try {
      r = mat.update(s, de, n, with_tangent ? &D : nullptr);
    } catch (const std::exception& e) {
      FUZZ_CHECK(false, "update threw: %s", e.what());
    }
    if (!r.success) {
      FUZZ_CHECK(r.reason != nullptr && r.reason[0] != '\0', "failure without a reason");
      return 0;
    }
    static const bool lenient = std::getenv("NANOPRESS_FUZZ_LENIENT") != nullptr;
    if (mode == 2 && lenient) {  // garbage in: only no crash, no UB, no exception (see the header)
      s = n;
      continue;
    }
    FUZZ_CHECK(finite_state(n), "success with a non-finite state: p = %g, rho = %g, rho_plast = %g (mode %d)",
               pressure(n.stress), n.density, n.density_plast, mode);
    FUZZ_CHECK(!with_tangent || D.allFinite(), "success with a non-finite tangent (mode %d)", mode);
    FUZZ_CHECK(std::isfinite(r.lambda) && r.lambda >= 0.0, "lambda = %g", r.lambda);
    if (mode == 2) {
      if (!finite_state(s)) return 0;
      s = n;
      continue;
    }
    const double tr = de[0] + de[1] + de[2];
    FUZZ_CHECK(std::fabs(n.density - s.density * std::exp(-tr)) <= 1e-12 * n.density, "rho %.17g, expected %.17g",
               n.density, s.density * std::exp(-tr));
    FUZZ_CHECK(n.density_plast >= s.density_plast, "rho_plast decreased: %.17g -> %.17g", s.density_plast,
               n.density_plast);
    const double f = mat.yield_function(n);
    // (a substepped update may end with an elastic substep: only "inside" is certain then; a
    // return is on the surface of the reverse-loading history of its start, material.hpp)
    const double f_return = mat.yield_function(n, s);
    if (r.plastic && !r.tension_cutoff && r.substeps == 1)
      FUZZ_CHECK(std::fabs(f_return) <= 1e-9, "plastic return off the surface: f = %g (p = %g, tau = %g, substeps %d)",
                 f_return, pressure(n.stress), tau_norm(n.stress), r.substeps);
    else
      FUZZ_CHECK(f <= 1e-9, "result outside the surface: f = %g (p = %g, tau = %g, tension %d, substeps %d)", f,
                 pressure(n.stress), tau_norm(n.stress), int(r.tension_cutoff), r.substeps);
    s = n;
  }
  return 0;
}
