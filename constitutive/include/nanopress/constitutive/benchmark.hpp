#pragma once
// Speed of the stress update (`nanopress bench material`).
#include <cstdint>

#include "nanopress/constitutive/material.hpp"

namespace nanopress::constitutive {

struct MaterialBenchmark {
  long updates = 0;
  double elastic_per_second = 0, elastic_tangent_per_second = 0;
  double plastic_per_second = 0, plastic_tangent_per_second = 0;
  double mean_plastic_iterations = 0;
  /// Cold updates of the changed increments below (each component changed by up to 1 %): their
  /// deviator leaves the direction the state was loaded in (its fabric), where a proportional
  /// path's next increment stays on it, and the reverse-loading scale h(p) of a `loading` model
  /// is then solved inside the return (docs/material.md, "Stress tests and speed"): most of a
  /// finite-element pressing's returns are of this kind.
  double plastic_off_path_per_second = 0, plastic_off_path_tangent_per_second = 0;
  double mean_plastic_off_path_iterations = 0;
  /// The same plastic increments changed by up to 1 % and started from the root of the
  /// unchanged one (ReturnStart): what the finite-element solver's later Newton iterations of an
  /// increment ask (the implicit rule keeps its root by it; the secant rule, with one root, only
/// saves iterations).
  double plastic_started_per_second = 0, plastic_started_tangent_per_second = 0;
  double mean_plastic_started_iterations = 0;
  /// ... and from that root's first-order prediction for the changed increment (ReturnStart
  /// with its sensitivity, as the finite-element solver passes it)
  double plastic_predicted_per_second = 0, plastic_predicted_tangent_per_second = 0;
  double mean_plastic_predicted_iterations = 0;
};

/// Times updates from 256 states on the surface (DEM-like processes at 0.05-4 GPa): the
/// next loading increment (plastic) and an unloading one (elastic), each with and without
/// the tangent, single thread; then the plastic ones again from a ReturnStart (above).
MaterialBenchmark run_material_benchmark(const NanopowderMaterial& mat, long updates, std::uint64_t seed);

}  // namespace nanopress::constitutive
