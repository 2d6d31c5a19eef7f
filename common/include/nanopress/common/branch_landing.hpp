#pragma once
// The last strain step of a loading or unloading branch, shared by the DEM driver and the
// material point driver: both end a branch at the first step past its target (p_z >= p_max on
// loading, p_z <= 0 on unloading), and both shorten that step so that it passes the target by a
// little instead of by up to a whole step.
#include <algorithm>

namespace nanopress::common {

/// Length of the next step, `h` when the target is more than a step away. `h_last` and
/// `dpz_last` are the length and the change of p_z of the last step of this branch, `remaining`
/// is target - p_z now. The step aims 10 % past the target at the last step's slope: one that
/// falls short (the slope flattened) is followed by another, one that passes ends the branch.
/// Never below `floor_fraction` * h, nor when the last step moved away from the target (noise).
inline double landing_step(double h, double h_last, double dpz_last, double remaining, double floor_fraction) {
  if (!(h_last > 0) || !(dpz_last * remaining > 0)) return h;
  return std::clamp(1.1 * h_last * remaining / dpz_last, floor_fraction * h, h);
}

}  // namespace nanopress::common
