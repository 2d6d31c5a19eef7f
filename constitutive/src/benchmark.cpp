#include "nanopress/constitutive/benchmark.hpp"

#include <chrono>
#include <random>
#include <vector>

#include "nanopress/constitutive/stress_tests.hpp"

namespace nanopress::constitutive {

MaterialBenchmark run_material_benchmark(const NanopowderMaterial& mat, long updates, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  struct Case {
    MaterialState s;
    Vector6 load, unload;
  };
  std::vector<Case> cases;
  const double kappas[][2] = {{1, 1}, {0.5, 1}, {0, 1}, {0, 0.5}, {0, 0}, {0, -0.3}};
  while (cases.size() < 256) {
    const auto& k = kappas[cases.size() % 6];
    const double pz = 0.05 * std::pow(80.0, u(rng));
    MaterialState s = mat.initial_state(0.32), next;
    Vector6 de = Vector6::Zero();
    de << k[0], k[1], 1, 0, 0, 0;
    de *= -0.001;
    for (int n = 0; n < 5000 && -s.stress(2, 2) < pz; ++n) {
      mat.update(s, de, next, nullptr);
      s = next;
    }
    cases.push_back({s, de, Vector6(-0.2 * de)});
  }
  MaterialBenchmark b;
  b.updates = updates;
  using clock = std::chrono::steady_clock;
  auto time = [&](bool plastic, bool tangent, long& iterations) {
    Matrix6 D;
    MaterialState out;
    double sink = 0;
    iterations = 0;
    const auto t0 = clock::now();
    for (long n = 0; n < updates; ++n) {
      const Case& c = cases[std::size_t(n) & 255];
      const UpdateResult r = mat.update(c.s, plastic ? c.load : c.unload, out, tangent ? &D : nullptr);
      iterations += r.iterations;
      sink += out.stress(2, 2) + (tangent ? D(2, 2) : 0.0);
    }
    const double dt = std::chrono::duration<double>(clock::now() - t0).count();
    if (sink == 12345.678) b.updates = -1;  // keeps the loop from being optimised away
    return double(updates) / dt;
  };
  long it = 0;
  b.elastic_per_second = time(false, false, it);
  b.elastic_tangent_per_second = time(false, true, it);
  b.plastic_per_second = time(true, false, it);
  b.plastic_tangent_per_second = time(true, true, it);
  b.mean_plastic_iterations = double(it) / double(updates);
  return b;
}

}  // namespace nanopress::constitutive
