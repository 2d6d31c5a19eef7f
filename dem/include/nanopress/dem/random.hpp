#pragma once
// Portable random numbers: std::mt19937_64 is specified bit-exactly by the standard, the
// distributions are not, so the few we need are written here.
#include <cmath>
#include <cstdint>
#include <random>

namespace nanopress::dem {

class Random {
 public:
  explicit Random(std::uint64_t seed) : engine_(seed) {}
  /// Uniform in [0, 1).
  double uniform() { return double(engine_() >> 11) * 0x1.0p-53; }
  /// Uniform integer in [0, n).
  std::uint64_t below(std::uint64_t n) { return static_cast<std::uint64_t>(uniform() * double(n)) % n; }
  /// Isotropic unit vector.
  void direction(double& x, double& y, double& z) {
    const double c = 2.0 * uniform() - 1.0, phi = 2.0 * M_PI * uniform();
    const double s = std::sqrt(std::max(0.0, 1.0 - c * c));
    x = s * std::cos(phi);
    y = s * std::sin(phi);
    z = c;
  }

 private:
  std::mt19937_64 engine_;
};

}  // namespace nanopress::dem
