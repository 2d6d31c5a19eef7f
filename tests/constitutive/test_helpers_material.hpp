#pragma once
// Shared fixtures of the constitutive tests: the shipped paper model and random states.
#include <random>
#include <string>

#include "nanopress/constitutive/material.hpp"
#include "nanopress/constitutive/model_parameters.hpp"

namespace nanopress::constitutive::testing {

inline const ModelParameters& paper_model() {
  static const ModelParameters m = read_model_file(std::string(NANOPRESS_SOURCE_DIR) + "/data/models/paper.json");
  return m;
}

inline Vector6 diagonal_increment(double ex, double ey, double ez) {
  Vector6 v = Vector6::Zero();
  v[0] = ex;
  v[1] = ey;
  v[2] = ez;
  return v;
}

/// A state reached by a compressive diagonal strain path from a loose packing: random
/// kx, ky in [-0.3, 1], loaded until p_z reaches pz_max, then optionally partly unloaded.
inline MaterialState loaded_state(const NanopowderMaterial& mat, std::mt19937_64& rng, double pz_max,
                                  double unload_fraction = 0.0) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double kx = -0.3 + 1.3 * u(rng), ky = -0.3 + 1.3 * u(rng);
  MaterialState s = mat.initial_state(0.32), next;
  const Vector6 de = diagonal_increment(kx, ky, 1.0) * -0.002;
  for (int k = 0; k < 2000 && -s.stress(2, 2) < pz_max; ++k) {
    mat.update(s, de, next, nullptr);
    s = next;
  }
  const double target = -s.stress(2, 2) * (1.0 - unload_fraction);
  for (int k = 0; k < 2000 && -s.stress(2, 2) > target; ++k) {
    mat.update(s, Vector6(-de * 0.05), next, nullptr);
    s = next;
  }
  return s;
}

}  // namespace nanopress::constitutive::testing
