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
  /// The same memory seen from the other member (i and j swapped): the pair vector, the slide
  /// and the rolling angle change sign; the twist does not (relative rotation and normal both
  /// flip). Exact, so a swapped pair evaluates to the same forces.
  ContactHistory reversed() const {
    ContactHistory h = *this;
    for (int a = 0; a < 3; ++a) {
      h.r_prev[a] = -r_prev[a];
      h.slide[a] = -slide[a];
      h.roll[a] = -roll[a];
    }
    return h;
  }
};

/// Force and torque of one pair as the gather reads them for particle j (the second member);
/// particle i gets +force and, when the law has moments, its own torque (ForceField keeps it
/// apart, so a law without moments stores and reads 48 bytes per entry).
struct PairForce {
  double force[3];     ///< on i from j [nN]; j gets -force
  double torque_j[3];  ///< on j: torque of the tangential force (equal on i and j) - moment on i [nN nm]
};

}  // namespace nanopress::dem
