#pragma once
// Symmetric 3x3 tensors as Mandel 6-vectors: components ordered (xx, yy, zz, yz, xz, xy) with
// the three shear components multiplied by sqrt(2). For a strain this means tensorial shear
// eps_yz times sqrt(2) (= engineering gamma_yz / sqrt(2)). With this convention the double
// contraction is the plain dot product and a 6x6 Mandel matrix maps tensor to tensor without
// factors of 2, so the tangent d sigma / d eps is an ordinary matrix.
#include <Eigen/Dense>
#include <cmath>

namespace nanopress::constitutive {

using Vector6 = Eigen::Matrix<double, 6, 1>;
using Matrix6 = Eigen::Matrix<double, 6, 6>;

inline constexpr double sqrt2 = 1.41421356237309504880;

inline Vector6 to_mandel(const Eigen::Matrix3d& t) {
  Vector6 v;
  v << t(0, 0), t(1, 1), t(2, 2), sqrt2 * t(1, 2), sqrt2 * t(0, 2), sqrt2 * t(0, 1);
  return v;
}

inline Eigen::Matrix3d from_mandel(const Vector6& v) {
  Eigen::Matrix3d t;
  const double a = v[3] / sqrt2, b = v[4] / sqrt2, c = v[5] / sqrt2;
  t << v[0], c, b, c, v[1], a, b, a, v[2];
  return t;
}

inline Vector6 mandel_identity() {
  Vector6 v;
  v << 1, 1, 1, 0, 0, 0;
  return v;
}

/// p = -tr(sigma)/3, compression positive.
inline double pressure(const Vector6& s) { return -(s[0] + s[1] + s[2]) / 3.0; }
inline Vector6 deviator(const Vector6& s) {
  Vector6 d = s;
  const double m = (s[0] + s[1] + s[2]) / 3.0;
  d[0] -= m;
  d[1] -= m;
  d[2] -= m;
  return d;
}
/// tau = |dev sigma|, the plain Frobenius norm (not von Mises).
inline double tau_norm(const Vector6& s) { return deviator(s).norm(); }

inline double pressure(const Eigen::Matrix3d& s) { return -s.trace() / 3.0; }
inline double tau_norm(const Eigen::Matrix3d& s) { return tau_norm(to_mandel(s)); }

}  // namespace nanopress::constitutive
