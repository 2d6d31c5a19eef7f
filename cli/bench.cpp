// `nanopress bench dem`: speed of the DEM engine, printed as `key: value` lines.
#include <omp.h>

#include <cstdio>
#include <memory>

#include "commands.hpp"
#include "nanopress/dem/benchmark.hpp"

namespace nanopress::cli {

void add_bench_commands(CLI::App& app) {
  CLI::App* bench = app.add_subcommand("bench", "benchmarks (timings, not tests)");
  bench->require_subcommand(1);
  add_bench_material_command(*bench);
  CLI::App* dem = bench->add_subcommand("dem", "particle-iterations per second and iterations per strain step");
  auto b = std::make_shared<dem::BenchmarkSettings>();
  auto threads = std::make_shared<int>(1);
  auto process = std::make_shared<std::string>("0:0");
  dem->add_option("--particles", b->particles, "number of particles")->capture_default_str()->check(non_negative_integer());
  dem->add_option("--solid-fraction", b->solid_fraction, "density of the timed packing")->capture_default_str();
  dem->add_option("--threads", *threads, "OpenMP threads")->capture_default_str();
  dem->add_option("--law", b->law, "paper | hertz-mindlin")->capture_default_str();
  dem->add_option("--steps", b->steps, "timed strain steps")->capture_default_str();
  dem->add_option("--iterations", b->iterations, "timed FIRE iterations")->capture_default_str();
  dem->add_option("--seed", b->seed, "seed of the packing")->capture_default_str()->check(non_negative_integer());
  dem->add_option("--process", *process, "strain path of the timed steps")->capture_default_str();
  dem->add_option("--packing", b->packing_file,
                  "cache the prepared packing in this HDF5 file and reuse it when its settings match");
  dem->callback([b, threads, process]() {
    if (*threads < 1) throw std::invalid_argument("--threads must be >= 1");
    omp_set_num_threads(*threads);
    b->process = dem::Process::parse(*process);
    const dem::BenchmarkResult r = dem::run_benchmark(*b);
    std::printf("particles: %zu\nsolid_fraction: %.4f\ncoordination: %.3f\npressure_GPa: %.4f\nthreads: %d\n"
                "law: %s\nprocess: %s\nparticle_iterations_per_second: %.4g\nparticle_iterations_per_cpu_second: %.4g\n"
                "iterations_per_step: %.0f\n"
                "seconds_per_step: %.4g\nfinal_residual: %.3g\npreparation_seconds: %.1f\n",
                b->particles, r.solid_fraction, r.coordination, r.p, *threads, b->law.c_str(),
                b->process.name().c_str(), r.particle_iterations_per_second, r.particle_iterations_per_cpu_second,
                r.median_iterations_per_step,
                r.seconds_per_step, r.final_residual, r.preparation_seconds);
  });
}

}  // namespace nanopress::cli
