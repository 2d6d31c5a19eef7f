#pragma once
// The diagonal strain path "kx:ky" of the DEM point tests (dem::Process) and of the material
// point driver (constitutive::PointProcess): one parser and one spelling for both, so that a
// process name means the same to `nanopress dem` and `nanopress point` and their errors read alike.
// d eps_x = kx d eps_z, d eps_y = ky d eps_z, Oz the axis of largest compression.
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

namespace nanopress::common {

struct StrainPath {
  double kappa_x = 1.0, kappa_y = 1.0;
};

/// Parses "kx:ky" (also "kx;ky" or "kx,ky"); throws std::invalid_argument with the text, the
/// reason and the allowed range.
inline StrainPath parse_strain_path(const std::string& text) {
  const auto sep = text.find_first_of(":;,");
  auto fail = [&](const std::string& why) {
    throw std::invalid_argument("process '" + text + "': " + why +
                                " (expected \"kx:ky\" with kx, ky <= 1 and kx + ky > -1, e.g. 1:1, 0:0, 0:-0.3)");
  };
  if (sep == std::string::npos) fail("missing ':' between kx and ky");
  StrainPath pr;
  // one coefficient: the whole text must be the number (the check outside the try, whose catch
  // would otherwise replace its message)
  auto number = [&](const std::string& part, const char* name) {
    std::size_t used = 0;
    double v = 0.0;
    try {
      v = std::stod(part, &used);
    } catch (const std::invalid_argument&) {
      fail(std::string(name) + " is not a number");
    } catch (const std::out_of_range&) {
      fail(std::string(name) + " is out of range");
    }
    if (used != part.size()) fail(std::string(name) + " is not a number");
    return v;
  };
  pr.kappa_x = number(text.substr(0, sep), "kx");
  pr.kappa_y = number(text.substr(sep + 1), "ky");
  if (!std::isfinite(pr.kappa_x) || !std::isfinite(pr.kappa_y)) fail("kx and ky must be finite");
  if (pr.kappa_x > 1.0 || pr.kappa_y > 1.0) fail("Oz must be the axis of largest compression");
  if (pr.kappa_x + pr.kappa_y + 1.0 <= 0.0) fail("the process must reduce the cell volume");
  return pr;
}

/// One coefficient as process names write it (%.6g: "0:-0.3", "-0.103582:-0.103582").
inline std::string format_kappa(double k) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", k);
  return buf;
}

/// "kx:ky", the name the curves and the data files carry.
inline std::string strain_path_name(double kappa_x, double kappa_y) {
  return format_kappa(kappa_x) + ":" + format_kappa(kappa_y);
}

}  // namespace nanopress::common
