#include "nanopress/constitutive/benchmark.hpp"

#include <algorithm>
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
  // the started updates: each increment changed by up to 1 % (as between the iterates of a
  // global Newton), from the root of the unchanged one where it has one
  std::vector<Vector6> changed(cases.size());
  // (`starts`: the root alone; `predicted`: with its sensitivity, as the finite-element solver
  // passes it, whose every evaluation computes the tangent)
  std::vector<ReturnStart> predicted(cases.size());
  std::vector<char> has_start(cases.size(), 0);
  for (std::size_t k = 0; k < cases.size(); ++k) {
    Vector6 factor;
    for (int j = 0; j < 6; ++j) factor[j] = 1.0 + 0.01 * (2.0 * u(rng) - 1.0);
    changed[k] = cases[k].load.cwiseProduct(factor);
    MaterialState out;
    Matrix6 D;
    const UpdateResult r = mat.update(cases[k].s, cases[k].load, out, &D);
    has_start[k] = predicted[k].set_from(r, cases[k].load);
  }
  std::vector<ReturnStart> starts = predicted;
  for (ReturnStart& st : starts) st.has_sensitivity = false;
  MaterialBenchmark b;
  b.updates = updates;
  using clock = std::chrono::steady_clock;
  // plastic: the next loading increment (or, false, the unloading one); changed_increment: the
  // changed one instead, from `from`'s start where given
  auto time = [&](bool plastic, bool tangent, long& iterations, bool changed_increment = false,
                  const std::vector<ReturnStart>* from = nullptr) {
    Matrix6 D;
    MaterialState out;
    double sink = 0;
    iterations = 0;
    const auto t0 = clock::now();
    for (long n = 0; n < updates; ++n) {
      const std::size_t k = std::size_t(n) & 255;
      const Case& c = cases[k];
      const Vector6& de = changed_increment ? changed[k] : plastic ? c.load : c.unload;
      const UpdateResult r = mat.update(c.s, de, out, tangent ? &D : nullptr, from && has_start[k] ? &(*from)[k] : nullptr);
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
  // the changed increments cold (no start): off the fabric, as most of a pressing's are
  b.plastic_off_path_per_second = time(true, false, it, true);
  b.plastic_off_path_tangent_per_second = time(true, true, it, true);
  b.mean_plastic_off_path_iterations = double(it) / double(updates);
  b.plastic_started_per_second = time(true, false, it, true, &starts);
  b.plastic_started_tangent_per_second = time(true, true, it, true, &starts);
  b.mean_plastic_started_iterations = double(it) / double(updates);
  b.plastic_predicted_per_second = time(true, false, it, true, &predicted);
  b.plastic_predicted_tangent_per_second = time(true, true, it, true, &predicted);
  b.mean_plastic_predicted_iterations = double(it) / double(updates);
  return b;
}

}  // namespace nanopress::constitutive
