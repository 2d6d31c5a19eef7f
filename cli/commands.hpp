#pragma once
#include <CLI/CLI.hpp>

namespace nanopress::cli {

/// Registers `nanopress dem ...` subcommands; each runs when parsed and selected.
void add_dem_commands(CLI::App& app);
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
