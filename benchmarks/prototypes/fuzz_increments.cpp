// The stress tests' fuzz (constitutive/src/stress_tests.cpp, run_fuzz) one increment per line,
// for diffing two builds of the library increment by increment (session 34: the secant start on
// the linearised surface against session 33's, docs/material.md "Stress tests and speed").
//
// build (against a build tree's library; the same line against an older revision's):
//   g++ -O3 -march=native -std=c++17 -fopenmp -I constitutive/include -I /usr/include/eigen3 \
//       benchmarks/prototypes/fuzz_increments.cpp build/constitutive/libnanopress_constitutive.a -lz -o fuzz_increments
// usage: fuzz_increments MODEL implicit|secant INCREMENTS [DEBUG_K]
//   prints "k pool_index class substeps p rho_plast sigma_xy |d_eps|" (class -1 failed, 0 elastic,
//   1 plastic, 2 tension cut-off); at increment DEBUG_K also that increment integrated in
//   1, 2, 10, ... 10^4 substeps (which root the path of small steps leads to)
//   fuzz_increments MODEL RULE summary: run_fuzz itself with 3e5 increments from 1000 states, no
//   tangent, and its mean Newton iterations (the figures docs/material.md quotes for the retry)
// The states and increments are run_fuzz's (same seed, same draws); keep the two in step.
#include <Eigen/Eigenvalues>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>
#include "nanopress/constitutive/material.hpp"
#include "nanopress/constitutive/model_parameters.hpp"
#include "nanopress/constitutive/stress_tests.hpp"
using namespace nanopress::constitutive;
Eigen::Matrix3d rotation(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Quaterniond q(g(rng), g(rng), g(rng), g(rng)); q.normalize(); return q.toRotationMatrix();
}
void rotate(MaterialState& s, const Eigen::Matrix3d& Q) {
  s.stress = Q * s.stress * Q.transpose();
  const Eigen::Matrix3d m = from_mandel(s.fabric);
  s.fabric = to_mandel(Eigen::Matrix3d(Q * m * Q.transpose()));
}
Vector6 random_direction(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0); Vector6 v; for (int i = 0; i < 6; ++i) v[i] = g(rng); return v / v.norm();
}
int main(int argc, char** argv) {
  if (argc < 4) {
    std::fprintf(stderr, "usage: %s MODEL implicit|secant INCREMENTS|summary [DEBUG_K]\n", argv[0]);
    return 2;
  }
  UpdateOptions o; o.flow_direction = parse_flow_direction(argv[2], "flow direction");
  const NanopowderMaterial mat(read_model_file(argv[1]), o);
  if (std::string(argv[3]) == "summary") {
    FuzzSettings fs; fs.states = 1000; fs.increments = 300000; fs.with_tangent = false;
    const FuzzReport r = run_fuzz(mat, fs);
    std::printf("mean_iterations %.3f substepped %ld failed %ld yield_violations %ld tension %ld\n", r.mean_iterations,
                r.substepped, r.failed, r.yield_violations, r.tension);
    return 0;
  }
  const long debug_k = argc > 4 ? std::atol(argv[4]) : -1;
  const long N = std::atol(argv[3]);
  FuzzSettings fs; fs.states = 1000;
  std::mt19937_64 rng(fs.seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<MaterialState> pool;
  for (int k = 0; k < fs.states; ++k) {
    const double pz = std::exp(std::log(0.005) + u(rng) * std::log(4.0 / 0.005));
    const double unload = u(rng) < 0.3 ? 0.9 * u(rng) : 0.0;
    MaterialState s = random_loaded_state(mat, rng(), pz, unload);
    rotate(s, rotation(rng));
    pool.push_back(s);
  }
  const double lmin = std::log(fs.min_strain), lmax = std::log(fs.max_strain);
  for (long k = 0; k < N; ++k) {
    const std::size_t i = std::size_t(u(rng) * double(pool.size())) % pool.size();
    const MaterialState s = pool[i];
    Vector6 dir = random_direction(rng);
    if (u(rng) < 0.5) {
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(from_mandel(dir));
      Eigen::Vector3d ev = -es.eigenvalues().cwiseAbs();
      dir = to_mandel(es.eigenvectors() * ev.asDiagonal() * es.eigenvectors().transpose());
      dir /= dir.norm();
    }
    const Vector6 de = std::exp(lmin + u(rng) * (lmax - lmin)) * dir;
    MaterialState n;
    const UpdateResult res = mat.update(s, de, n, nullptr);
    const int cls = !res.success ? -1 : res.tension_cutoff ? 2 : res.plastic ? 1 : 0;
    std::printf("%ld %zu %d %d %.17g %.17g %.17g %.3g\n", k, i, cls, res.substeps, pressure(n.stress), n.density_plast, n.stress(0,1), de.norm());
    if (k == debug_k) {
      std::printf("DEBUG state p %.17g tau %.17g rho %.17g rp %.17g de %.4g\n", pressure(s.stress), tau_norm(to_mandel(s.stress)), s.density, s.density_plast, de.norm());
      for (int N : {1, 2, 10, 100, 1000, 10000}) {
        MaterialState a = s, b;
        bool ok = true;
        for (int j = 0; j < N && ok; ++j) { ok = mat.update(a, Vector6(de / N), b, nullptr).success; a = b; }
        std::printf("DEBUG N %d ok %d p %.10g rp %.10g\n", N, int(ok), pressure(a.stress), a.density_plast);
      }
    }
    if (u(rng) < 0.3 && n.density > 0.25 && n.density < 0.85 && pressure(n.stress) < 8.0) pool[i] = n;
  }
}
