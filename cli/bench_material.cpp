// `nanopress bench material`: stress updates per second and the full-size stress tests.
#include <cstdio>
#include <memory>

#include "commands.hpp"
#include "nanopress/constitutive/benchmark.hpp"
#include "nanopress/constitutive/stress_tests.hpp"

namespace nanopress::cli {

void add_bench_material_command(CLI::App& bench) {
  CLI::App* cmd = bench.add_subcommand("material", "stress updates per second; --stress-tests adds the full stress tests");
  struct Options {
    std::string model = "data/models/paper.json";
    std::string flow_direction = "implicit";
    long updates = 1000000, fuzz = 1000000, tangent_samples = 2000;
    bool stress_tests = false;
    std::uint64_t seed = 1;
  };
  auto o = std::make_shared<Options>();
  cmd->add_option("--model", o->model, "model file")->capture_default_str();
  cmd->add_option("--flow-direction", o->flow_direction, "implicit (the paper's) or secant (docs/material.md)")
      ->check(CLI::IsMember({"implicit", "secant"}))
      ->capture_default_str();
  cmd->add_option("--updates", o->updates, "timed updates per kind")->capture_default_str()->check(CLI::Range(1L, 1000000000000L));
  cmd->add_flag("--stress-tests", o->stress_tests, "also run the fuzz, tangent and convergence tests at full size");
  cmd->add_option("--fuzz", o->fuzz, "random increments of the fuzz test")->capture_default_str()->check(CLI::Range(1L, 1000000000000L));
  cmd->add_option("--tangent-samples", o->tangent_samples, "random states of the tangent check")->capture_default_str()
      ->check(CLI::Range(1L, 1000000000000L));
  cmd->add_option("--seed", o->seed, "seed")->capture_default_str()->check(non_negative_integer());
  cmd->callback([o]() {
    using namespace nanopress::constitutive;
    UpdateOptions options;
    options.flow_direction = parse_flow_direction(o->flow_direction, "--flow-direction");
    const NanopowderMaterial mat(read_model_file(o->model), options);
    const MaterialBenchmark b = run_material_benchmark(mat, o->updates, o->seed);
    std::printf("model: %s\nflow_direction: %s\nthreads: 1\nupdates_per_kind: %ld\nelastic_updates_per_second: %.4g\n"
                "elastic_updates_with_tangent_per_second: %.4g\nplastic_updates_per_second: %.4g\n"
                "plastic_updates_with_tangent_per_second: %.4g\nmean_newton_iterations_plastic: %.2f\n"
                "plastic_off_path_updates_per_second: %.4g\nplastic_off_path_updates_with_tangent_per_second: %.4g\n"
                "mean_newton_iterations_plastic_off_path: %.2f\n"
                "plastic_started_updates_per_second: %.4g\nplastic_started_updates_with_tangent_per_second: %.4g\n"
                "mean_newton_iterations_plastic_started: %.2f\nplastic_predicted_updates_per_second: %.4g\n"
                "plastic_predicted_updates_with_tangent_per_second: %.4g\nmean_newton_iterations_plastic_predicted: %.2f\n",
                o->model.c_str(), o->flow_direction.c_str(), b.updates, b.elastic_per_second, b.elastic_tangent_per_second, b.plastic_per_second,
                b.plastic_tangent_per_second, b.mean_plastic_iterations, b.plastic_off_path_per_second,
                b.plastic_off_path_tangent_per_second, b.mean_plastic_off_path_iterations, b.plastic_started_per_second,
                b.plastic_started_tangent_per_second, b.mean_plastic_started_iterations, b.plastic_predicted_per_second,
                b.plastic_predicted_tangent_per_second, b.mean_plastic_predicted_iterations);
    if (!o->stress_tests) return;
    FuzzSettings fs;
    fs.increments = o->fuzz;
    fs.states = 1000;
    fs.seed = o->seed;
    const FuzzReport f = run_fuzz(mat, fs);
    std::printf("fuzz_increments: %ld\nfuzz_elastic: %ld\nfuzz_plastic: %ld\nfuzz_tension_cutoff: %ld\n"
                "fuzz_substepped: %ld\nfuzz_failed: %ld\nfuzz_non_finite: %ld\nfuzz_yield_violations: %ld\n"
                "fuzz_max_abs_f: %.3g\nfuzz_negative_lambda: %ld\nfuzz_compressive_increments: %ld\n"
                "fuzz_rho_plast_decrease_in_compression: %ld\nfuzz_mean_iterations: %.2f\nfuzz_max_iterations: %d\n"
                "fuzz_max_substeps: %d\nfuzz_lagged_direction_fallback: %ld\nfuzz_started_returns: %ld\n"
                "fuzz_started_failed: %ld\nfuzz_started_violations: %ld\nfuzz_started_elsewhere: %ld\nfuzz_ok: %s\n",
                f.increments, f.elastic, f.plastic, f.tension, f.substepped, f.failed, f.non_finite, f.yield_violations,
                f.max_abs_f, f.negative_lambda, f.compressive_increments, f.rho_plast_decrease_in_compression,
                f.mean_iterations, f.max_iterations, f.max_substeps, f.lagged_direction, f.started, f.started_failed,
                f.started_violations, f.started_elsewhere, f.ok() ? "yes" : "NO");
    for (const std::string& r : f.failure_reasons) std::printf("fuzz_failure: %s\n", r.c_str());
    const TangentCheck t = check_tangent(mat, o->tangent_samples, o->seed);
    std::printf("tangent_samples: %ld\ntangent_checked: %ld\ntangent_skipped_branch_change: %ld\n"
                "tangent_checked_at_smaller_h: %ld\ntangent_max_relative_error: %.3g\ntangent_failed_above_%.0e: %ld\n",
                t.samples, t.checked, t.skipped_branch_change, t.refined_h, t.max_relative_error, t.tolerance,
                t.failed);
    const ConvergenceReport c = convergence_study(mat, 1024, 32768);
    for (const ConvergencePoint& p : c.points)
      std::printf("convergence_steps_%d: strain_step %.3g relative_error %.4g\n", p.steps, p.strain_step, p.error);
    std::printf("convergence_order: %.3f\nconvergence_constant: %.4g\npath_cut_difference_at_%d_steps: %.3g\n", c.order,
                c.constant, c.points.back().steps, c.cut_difference);
  });
}

}  // namespace nanopress::cli
