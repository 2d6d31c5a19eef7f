#pragma once
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

namespace nanopress::cli {

/// For unsigned options (counts, seeds): CLI11 would let "-5" wrap around to 2^64 - 5.
inline CLI::Validator non_negative_integer() {
  return CLI::Validator(
      [](std::string& v) {
        const auto b = v.find_first_not_of(" \t");
        return b != std::string::npos && v[b] == '-' ? std::string("'" + v + "' must be an integer >= 0")
                                                    : std::string();
      },
      "", "non-negative integer");
}

/// A finite number > 0, with a message that says so (CLI::PositiveNumber prints DBL_MAX in full).
inline CLI::Validator positive_number() {
  return CLI::Validator(
      [](std::string& v) {
        char* end = nullptr;
        const double x = std::strtod(v.c_str(), &end);
        if (v.empty() || *end != '\0') return std::string("'" + v + "' is not a number");
        if (!(x > 0) || !std::isfinite(x)) return std::string("'" + v + "' must be a finite number > 0");
        return std::string();
      },
      "", "positive number");
}

/// Registers `nanopress dem ...` subcommands; each runs when parsed and selected.
void add_dem_commands(CLI::App& app);
/// Parses `nanopress dem run` options (without the program and subcommand names) and checks
/// them as `dem run` does before any work; throws std::invalid_argument with the message.
void check_dem_run_arguments(const std::vector<std::string>& options);
/// Registers `nanopress dem campaign` under the `dem` subcommand.
void add_dem_campaign_command(CLI::App* dem);
/// Registers `nanopress bench ...` subcommands.
void add_bench_commands(CLI::App& app);
/// Registers `nanopress press` (finite-element pressing scenes, fem/).
void add_press_commands(CLI::App& app);
/// Registers `nanopress bench material` under `bench`.
void add_bench_material_command(CLI::App& bench);
/// Registers `nanopress point` (the material law at one point).
void add_point_command(CLI::App& app);

/// Registers `nanopress calibrate` (DEM campaign -> material model file).
void add_calibrate_command(CLI::App& app);

/// Registers `nanopress pipeline` (data set -> calibration -> checks -> scenes -> report).
void add_pipeline_command(CLI::App& app);

}  // namespace nanopress::cli
