// Cold plastic updates of the material on bench material's states, for a deterministic cost
// measure: run under callgrind (benchmarks/material_instructions.py) the instructions of the
// timed loop alone are counted, so two builds compare without this machine's timing noise.
//
// usage: material_cold_updates MODEL implicit|secant UPDATES [off-path] [tangent]
// off-path: each state's increment changed by up to 1 % per component first (bench material's
// plastic_off_path updates: most of a pressing's first updates leave the fabric)
// tangent: each update computes the consistent tangent as well (its checksum enters)
// prints: mean Newton iterations per update and a checksum of the results (equal checksums to
// the printed digits: the same roots)
//
// The states are those of constitutive/src/benchmark.cpp (run_material_benchmark): 256 states
// loaded from rho = 0.32 along six processes at d eps_zz = -0.001 to p_z log-uniform in
// [0.05, 4] GPa, each then given the same increment once more (the cold update). Their
// generation is repeated here, not called, because material_instructions.py --base builds this
// driver against older revisions too, with only the library's update API; keep the two equal.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#if __has_include(<valgrind/callgrind.h>)
#include <valgrind/callgrind.h>
#else
#define CALLGRIND_START_INSTRUMENTATION
#define CALLGRIND_STOP_INSTRUMENTATION
#endif

#include "nanopress/constitutive/material.hpp"
#include "nanopress/constitutive/model_parameters.hpp"

using namespace nanopress::constitutive;

int main(int argc, char** argv) {
  bool off_path = false, tangent = false, bad = argc < 4;
  for (int a = 4; a < argc; ++a) {
    const std::string flag = argv[a];
    if (flag == "off-path") off_path = true;
    else if (flag == "tangent") tangent = true;
    else bad = true;
  }
  if (bad) {
    std::fprintf(stderr, "usage: %s MODEL implicit|secant UPDATES [off-path] [tangent]\n", argv[0]);
    return 2;
  }
  UpdateOptions options;
  options.flow_direction = parse_flow_direction(argv[2], "flow direction");
  const NanopowderMaterial mat(read_model_file(argv[1]), options);
  const long updates = std::atol(argv[3]);
  if (updates < 1) {
    std::fprintf(stderr, "UPDATES must be >= 1\n");
    return 2;
  }
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  struct Case {
    MaterialState s;
    Vector6 load;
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
    cases.push_back({s, de});
  }
  if (off_path)
    for (Case& c : cases)
      for (int j = 0; j < 6; ++j) c.load[j] *= 1.0 + 0.01 * (2.0 * u(rng) - 1.0);
  long iterations = 0;
  double checksum = 0.0;
  CALLGRIND_START_INSTRUMENTATION;
  for (long n = 0; n < updates; ++n) {
    const Case& c = cases[std::size_t(n) & 255];
    MaterialState out;
    Matrix6 D;
    const UpdateResult r = mat.update(c.s, c.load, out, tangent ? &D : nullptr);
    iterations += r.iterations;
    checksum += out.stress(2, 2) + out.stress(0, 1) + 1e3 * out.density_plast + out.shear_offset;
    if (tangent) checksum += 1e-3 * (D(2, 2) + D(0, 1) + D(3, 4));
  }
  CALLGRIND_STOP_INSTRUMENTATION;
  std::printf("mean_newton_iterations %.4f\nchecksum %.15g\n", double(iterations) / double(updates), checksum);
  return 0;
}
