#include "nanopress/dem/process.hpp"

#include "nanopress/common/strain_path.hpp"

#include <cmath>

namespace nanopress::dem {

Process Process::parse(const std::string& text) {
  const common::StrainPath path = common::parse_strain_path(text);
  Process pr;
  pr.kappa_x = path.kappa_x;
  pr.kappa_y = path.kappa_y;
  return pr;
}

std::string Process::name() const { return common::strain_path_name(kappa_x, kappa_y); }
std::string Process::file_tag() const { return "kx" + common::format_kappa(kappa_x) + "_ky" + common::format_kappa(kappa_y); }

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
