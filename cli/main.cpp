// nanopress: from particles to parts for oxide nanopowders.
#include <iostream>

#include "commands.hpp"
#include "input_file.hpp"
#include "nanopress/version.hpp"

int main(int argc, char** argv) {
  CLI::App app{"nanopress: granular dynamics, calibration and pressing of oxide nanopowders"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("nanopress ") + nanopress::version);
  nanopress::cli::add_dem_commands(app);
  nanopress::cli::add_bench_commands(app);
  nanopress::cli::add_press_commands(app);
  nanopress::cli::add_point_command(app);
  nanopress::cli::add_calibrate_command(app);
  nanopress::cli::add_pipeline_command(app);
  try {
    std::vector<std::string> args = nanopress::cli::expand_input_files(app, argc, argv);
    std::vector<char*> argp;
    for (std::string& a : args) argp.push_back(a.data());
    app.parse(int(argp.size()), argp.data());
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::cerr << "nanopress: error: " << e.what() << '\n';
    return 1;
  }
  return 0;
}
