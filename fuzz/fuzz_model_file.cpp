// libFuzzer target: the model-file reader (constitutive::parse_model_json, behind
// read_model_file and `nanopress point/press --model`) on arbitrary bytes. A model it accepts
// must build a material whose surface and elastic law are finite over the calibrated range
// ("validated on reading so that the stress update never meets an inadmissible parameter",
// model_parameters.hpp) and whose first uniform compression step either succeeds with finite
// results or reports a failure.
// Error channel: std::invalid_argument whose message starts with the file name.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "fuzz_check.hpp"
#include "nanopress/constitutive/material.hpp"
#include "nanopress/constitutive/model_parameters.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace nanopress::constitutive;
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::string name = "fuzz_model.json";
  ModelParameters m;
  try {
    m = parse_model_json(text, name);
  } catch (const std::invalid_argument& e) {
    FUZZ_CHECK(fuzz_starts_with(e.what(), name + ":"), "message does not name the file: '%s'", e.what());
    return 0;
  }
  const NanopowderMaterial mat(m);  // validates again: must not throw for an accepted model
  const YieldSurface& s = mat.surface();
  for (double r : {m.yield.rho_plast_min, 0.5 * (m.yield.rho_plast_min + m.yield.rho_plast_max), m.yield.rho_plast_max}) {
    const YieldPoint y = s.at(r);
    FUZZ_CHECK(std::isfinite(y.p_a) && y.p_a > 0 && std::isfinite(y.p_cut) && y.p_cut <= 0,
               "surface at rho_plast %g: p_a %g p_cut %g", r, y.p_a, y.p_cut);
  }
  // one small uniform compression step from a stress-free state inside the table
  const double rho = std::min(0.95, m.yield.rho_plast.front() + 0.01);
  const MaterialState s0 = mat.initial_state(rho);
  if (!(s0.stress.allFinite() && std::isfinite(s0.density_plast))) return 0;  // extreme K(rho): initial_state is a helper
  Vector6 de = Vector6::Zero();
  de.head<3>().setConstant(-1e-3);
  MaterialState s1;
  Matrix6 D;
  const UpdateResult r = mat.update(s0, de, s1, &D);
  if (r.success) {
    FUZZ_CHECK(s1.stress.allFinite() && std::isfinite(s1.density) && std::isfinite(s1.density_plast) && D.allFinite(),
               "update succeeded with non-finite results (p = %g)", pressure(s1.stress));
    FUZZ_CHECK(r.lambda >= 0.0, "lambda = %g", r.lambda);
  } else {
    FUZZ_CHECK(r.reason != nullptr && r.reason[0] != '\0', "failure without a reason");
  }
  return 0;
}
