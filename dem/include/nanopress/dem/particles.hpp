#pragma once
// Structure-of-arrays particle data: 6 degrees of freedom per sphere.
#include <cstddef>
#include <vector>

namespace nanopress::dem {

struct Particles {
  // reduced positions (x = L s); may leave [0,1) between neighbour-list rebuilds
  std::vector<double> sx, sy, sz;
  std::vector<double> vx, vy, vz;        ///< velocities [nm / time unit]
  std::vector<double> wx, wy, wz;        ///< angular velocities [rad / time unit]
  std::vector<double> fx, fy, fz;        ///< total force [nN]
  std::vector<double> tx, ty, tz;        ///< total torque [nN nm]
  std::vector<double> dphix, dphiy, dphiz;  ///< rotation since the last force evaluation [rad]
  std::vector<double> phix, phiy, phiz;     ///< accumulated rotation vector (small-increment sum) [rad]

  std::size_t size() const { return sx.size(); }
  void resize(std::size_t n) {
    for (auto* v : {&sx, &sy, &sz, &vx, &vy, &vz, &wx, &wy, &wz, &fx, &fy, &fz, &tx, &ty, &tz, &dphix, &dphiy,
                    &dphiz, &phix, &phiy, &phiz})
      v->assign(n, 0.0);
  }
  void zero_motion() {
    for (auto* v : {&vx, &vy, &vz, &wx, &wy, &wz}) std::fill(v->begin(), v->end(), 0.0);
  }
};

}  // namespace nanopress::dem
