#pragma once
// Invariants of the Love stress (Eq. 2). sigma is tension positive; p_i = -sigma_ii and
// p = -tr(sigma)/3 are compression positive; tau is the plain norm of the deviator.
#include <cmath>

#include "nanopress/dem/force_field.hpp"

namespace nanopress::dem {

struct StressInvariants {
  double p_x = 0, p_y = 0, p_z = 0, p = 0, tau = 0;
};

inline StressInvariants invariants(const Tensor3& s) {
  StressInvariants inv;
  inv.p_x = -s[0];
  inv.p_y = -s[4];
  inv.p_z = -s[8];
  inv.p = (inv.p_x + inv.p_y + inv.p_z) / 3.0;
  double t2 = 0.0;  // sum tau_ij tau_ji, Eq. (2), with tau = sigma + p I
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) {
      const double tab = s[3 * a + b] + (a == b ? inv.p : 0.0);
      const double tba = s[3 * b + a] + (a == b ? inv.p : 0.0);
      t2 += tab * tba;
    }
  inv.tau = std::sqrt(std::max(t2, 0.0));
  return inv;
}

}  // namespace nanopress::dem
