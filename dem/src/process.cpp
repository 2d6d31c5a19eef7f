#include "nanopress/dem/process.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

namespace nanopress::dem {

Process Process::parse(const std::string& text) {
  const auto sep = text.find_first_of(":;,");
  auto fail = [&](const std::string& why) {
    throw std::invalid_argument("process '" + text + "': " + why +
                                " (expected \"kx:ky\" with kx, ky <= 1 and kx + ky > -1, e.g. 1:1, 0:0, 0:-0.3)");
  };
  if (sep == std::string::npos) fail("missing ':' between kx and ky");
  Process pr;
  try {
    std::size_t used = 0;
    const std::string a = text.substr(0, sep), b = text.substr(sep + 1);
    pr.kappa_x = std::stod(a, &used);
    if (used != a.size()) fail("kx is not a number");
    pr.kappa_y = std::stod(b, &used);
    if (used != b.size()) fail("ky is not a number");
  } catch (const std::invalid_argument&) {
    fail("kx or ky is not a number");
  } catch (const std::out_of_range&) {
    fail("kx or ky is out of range");
  }
  if (!std::isfinite(pr.kappa_x) || !std::isfinite(pr.kappa_y)) fail("kx and ky must be finite");
  if (pr.kappa_x > 1.0 || pr.kappa_y > 1.0) fail("Oz must be the axis of largest compression");
  if (pr.kappa_x + pr.kappa_y + 1.0 <= 0.0) fail("the process must reduce the cell volume");
  return pr;
}

static std::string format_kappa(double k) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", k);
  return buf;
}

std::string Process::name() const { return format_kappa(kappa_x) + ":" + format_kappa(kappa_y); }
std::string Process::file_tag() const { return "kx" + format_kappa(kappa_x) + "_ky" + format_kappa(kappa_y); }

double Process::gamma_over_eps() const {
  const Vec3 e = increment(-1.0);
  const double tr = e[0] + e[1] + e[2];
  double g2 = 0.0;
  for (double c : e) g2 += (c - tr / 3.0) * (c - tr / 3.0);
  return std::sqrt(g2) / std::fabs(tr);
}

double Process::third_invariant() const {
  const Vec3 e = increment(-1.0);
  const double tr = e[0] + e[1] + e[2];
  const double det = (e[0] - tr / 3.0) * (e[1] - tr / 3.0) * (e[2] - tr / 3.0);
  return std::cbrt(det) / tr;
}

}  // namespace nanopress::dem
