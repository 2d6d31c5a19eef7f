#pragma once
// `--input FILE` for any subcommand: the file's keys are long option names of that subcommand
// (TOML/INI syntax); they are spliced in front of the command-line options, so options given
// on the command line win. An unknown key stops the program with the file, the key and the
// list of allowed keys.
#include <CLI/CLI.hpp>
#include <string>
#include <vector>

namespace nanopress::cli {

/// Returns argv with every `--input FILE` replaced by the file's options. Throws
/// std::invalid_argument with a clear message on an unknown key or an unreadable file.
std::vector<std::string> expand_input_files(CLI::App& app, int argc, char** argv);

}  // namespace nanopress::cli
