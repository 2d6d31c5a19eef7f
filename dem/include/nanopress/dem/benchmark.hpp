#pragma once
// Measurement of the engine's speed (`nanopress bench dem`): a packing at a given solid fraction,
// then a fixed number of relaxation iterations and of whole strain steps, timed.
#include <string>

#include "nanopress/dem/compaction.hpp"

namespace nanopress::dem {

struct BenchmarkSettings {
  std::size_t particles = 4000;
  double solid_fraction = 0.62;
  std::uint64_t seed = 1;
  std::string law = "paper";  ///< paper | hertz-mindlin (timed on the same packing)
  Process process{0.0, 0.0};  ///< strain path of the timed steps
  int steps = 5;              ///< timed strain steps
  long iterations = 300;      ///< timed FIRE iterations (run to this count, no convergence stop)
  std::string packing_file;   ///< cache of the prepared packing (HDF5 run file); "" = always prepare
};

struct BenchmarkResult {
  double solid_fraction = 0, coordination = 0, p = 0;
  double preparation_seconds = 0;
  double particle_iterations_per_cpu_second = 0;  ///< per second of process CPU time (all threads)
  double particle_iterations_per_second = 0;
  double median_iterations_per_step = 0;
  double seconds_per_step = 0;
  double final_residual = 0;
};

/// Uniform compression ("1;1") of an aggregated cluster, with coarse steps and a loose
/// equilibrium tolerance, to `target` solid fraction, then a relaxation at the default tolerance.
CompactionRun prepare_packing(std::size_t particles, std::uint64_t seed, double target);

BenchmarkResult run_benchmark(const BenchmarkSettings& s);

}  // namespace nanopress::dem
