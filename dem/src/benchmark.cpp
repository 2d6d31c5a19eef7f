#include "nanopress/dem/benchmark.hpp"
#include "nanopress/dem/run_file.hpp"

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cmath>
#include <stdexcept>

namespace nanopress::dem {

namespace {
double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

namespace {
CompactionSettings packing_settings(std::size_t particles, std::uint64_t seed, double target) {
  if (!(target > 0.24 && target < 0.8)) throw std::invalid_argument("--solid-fraction must lie in (0.24, 0.8)");
  CompactionSettings s;
  s.process = Process{1.0, 1.0};
  s.particles = particles;
  s.seed = seed;
  s.unload = false;
  s.p_max = 1e9;  // the density, not the pressure, ends the preparation
  // ~100 steps to the target, loose equilibrium: the packing only has to be representative
  s.strain_step = std::log(target / s.initial_density) / (3.0 * 100.0);
  s.relaxation.force_tolerance = s.relaxation.torque_tolerance = 1e-2;
  s.relaxation.max_iterations = 5000;
  return s;
}
}  // namespace

CompactionRun prepare_packing(std::size_t particles, std::uint64_t seed, double target) {
  const CompactionSettings s = packing_settings(particles, seed, target);
  CompactionRun run(s);
  run.initialize();
  while (run.system().density() < target && run.advance()) {
  }
  // final isotropic scaling onto the target, then a relaxation at the default tolerance
  System& sys = run.system();
  const double scale = std::cbrt(sys.density() / target);
  sys.deform({scale - 1.0, scale - 1.0, scale - 1.0});
  relax(sys, RelaxationSettings{}, sys.evaluate());
  return run;
}

BenchmarkResult run_benchmark(const BenchmarkSettings& b) {
  if (b.steps < 1) throw std::invalid_argument("--steps must be >= 1");
  if (b.iterations < 1) throw std::invalid_argument("--iterations must be >= 1");
  Material material;
  if (b.law == "hertz-mindlin") material = hertz_mindlin_material();
  else if (b.law != "paper") throw std::invalid_argument("--law '" + b.law + "' unknown: allowed paper, hertz-mindlin");

  BenchmarkResult r;
  const auto t_prep = std::chrono::steady_clock::now();
  CompactionRun packing(packing_settings(b.particles, b.seed, b.solid_fraction));
  bool loaded = false;
  if (!b.packing_file.empty()) {
    try {  // a cached packing made with the same particles, seed and solid fraction
      read_run_file(b.packing_file, packing);
      packing.system().rebuild_list();
      loaded = true;
    } catch (const std::exception&) {
      loaded = false;  // absent or made with other settings: prepare afresh and cache it
    }
  }
  if (!loaded) {
    packing = prepare_packing(b.particles, b.seed, b.solid_fraction);
    if (!b.packing_file.empty()) write_run_file(b.packing_file, packing, "bench");
  }
  r.preparation_seconds = seconds_since(t_prep);

  // the timed system: the prepared packing with the law under test (histories start afresh)
  System sys(material, packing.settings().skin);
  sys.cell = packing.system().cell;
  sys.particles = packing.system().particles;
  sys.rebuild_list();
  EvaluationSummary state = sys.evaluate();
  {
    RelaxationSettings settle;  // let the law under test find its own equilibrium first
    settle.max_iterations = 20000;
    state = relax(sys, settle, state).summary;
  }
  r.solid_fraction = sys.density();
  r.coordination = 2.0 * double(state.contacts) / double(sys.size());
  r.p = invariants(state.stress).p;

  // 1. raw speed: a fixed number of FIRE iterations after a small affine step
  {
    sys.deform(b.process.increment(-5e-4));
    RelaxationSettings fixed;
    fixed.force_tolerance = fixed.torque_tolerance = 0.0;  // never converged: run them all
    fixed.max_iterations = b.iterations;
    const EvaluationSummary probe = sys.evaluate();
    const auto t0 = std::chrono::steady_clock::now();
    const std::clock_t c0 = std::clock();
    const RelaxationResult res = relax(sys, fixed, probe);
    const double t = seconds_since(t0);
    const double cpu = double(std::clock() - c0) / CLOCKS_PER_SEC;
    r.particle_iterations_per_second = double(sys.size()) * double(res.iterations) / t;
    // CPU time is what a loaded machine still measures fairly (wall time counts other jobs)
    r.particle_iterations_per_cpu_second = double(sys.size()) * double(res.iterations) / cpu;
  }
  // 2. whole strain steps at the default tolerance
  {
    relax(sys, RelaxationSettings{}, sys.evaluate());
    std::vector<double> its;
    const auto t0 = std::chrono::steady_clock::now();
    for (int k = 0; k < b.steps; ++k) {
      sys.deform(b.process.increment(-5e-4));
      const RelaxationResult res = relax(sys, RelaxationSettings{}, sys.evaluate());
      its.push_back(double(res.iterations));
      r.final_residual = res.force_residual;
    }
    r.seconds_per_step = seconds_since(t0) / b.steps;
    std::sort(its.begin(), its.end());
    r.median_iterations_per_step = its[its.size() / 2];
  }
  return r;
}

}  // namespace nanopress::dem
