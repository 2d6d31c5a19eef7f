#pragma once
// Triply periodic orthorhombic cell. Particles are stored in reduced coordinates s in [0,1)^3
// (x = L s componentwise), so a diagonal affine deformation only changes L.
#include <algorithm>
#include <array>
#include <cmath>

namespace nanopress::dem {

using Vec3 = std::array<double, 3>;

struct PeriodicCell {
  Vec3 length{1.0, 1.0, 1.0};  ///< edge lengths [nm]

  double volume() const { return length[0] * length[1] * length[2]; }
  double min_length() const { return std::min({length[0], length[1], length[2]}); }

  /// Minimum-image vector x_i - x_j from reduced coordinates [nm].
  Vec3 minimum_image(const Vec3& si, const Vec3& sj) const {
    Vec3 r;
    for (int a = 0; a < 3; ++a) {
      double ds = si[a] - sj[a];
      ds -= std::nearbyint(ds);
      r[a] = ds * length[a];
    }
    return r;
  }

  /// Diagonal affine step: every edge (and so every pair vector) is stretched by (1 + d_eps).
  void deform(const Vec3& d_eps) {
    for (int a = 0; a < 3; ++a) length[a] *= 1.0 + d_eps[a];
  }
};

}  // namespace nanopress::dem
