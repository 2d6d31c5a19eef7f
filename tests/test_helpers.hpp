#pragma once
#include <vector>

#include "nanopress/dem/system.hpp"

namespace nanopress::dem::testing {

/// A system with particles at absolute positions [nm] in a cubic periodic cell of edge `box`.
inline System make_system(const Material& m, double box, const std::vector<Vec3>& x, double skin = 0.5) {
  System sys(m, skin);
  sys.cell.length = {box, box, box};
  sys.particles.resize(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) {
    sys.particles.sx[i] = x[i][0] / box;
    sys.particles.sy[i] = x[i][1] / box;
    sys.particles.sz[i] = x[i][2] / box;
  }
  sys.rebuild_list();
  return sys;
}

inline Vec3 force(const System& s, std::size_t i) { return {s.particles.fx[i], s.particles.fy[i], s.particles.fz[i]}; }
inline Vec3 torque(const System& s, std::size_t i) { return {s.particles.tx[i], s.particles.ty[i], s.particles.tz[i]}; }
inline double norm(const Vec3& v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }
inline double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
inline Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

}  // namespace nanopress::dem::testing
