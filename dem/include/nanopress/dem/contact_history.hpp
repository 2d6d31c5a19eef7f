#pragma once
// Per-pair memory, stored beside the neighbour list entry it belongs to (no maps in the hot loop).
#include <cstdint>

namespace nanopress::dem {

struct ContactHistory {
  double r_prev[3];      ///< pair vector x_i - x_j at the last evaluation [nm]
  double slide[3];       ///< tangential displacement delta, in the current tangent plane [nm]
  double roll[3];        ///< rolling (bending) angle vector, in the current tangent plane [rad]
  double twist;          ///< twisting angle about the normal [rad]
  double r_min;          ///< smallest centre distance reached [nm]
  std::uint32_t flags;   ///< bit 0: touching, bit 1: strong bond
  std::uint32_t pad;

  static constexpr std::uint32_t touching = 1u, bonded = 2u;
  bool is_touching() const { return flags & touching; }
  bool is_bonded() const { return flags & bonded; }
  void reset() { *this = ContactHistory{}; }
};

/// Force and moments of one pair on its first particle i; particle j gets -force, torque_common - moment.
struct PairForce {
  double force[3];          ///< on i from j [nN]
  double torque_common[3];  ///< torque of the tangential force, equal on i and j [nN nm]
  double moment[3];         ///< twisting + rolling moment on i (-moment on j) [nN nm]
};

}  // namespace nanopress::dem
