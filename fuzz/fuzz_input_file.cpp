// libFuzzer target: `--input FILE` (cli/input_file.cpp: CLI11's TOML reader, then the check of
// every key against the subcommand's long options) on arbitrary bytes, followed by the parse of
// the expanded command line, as main() does. The subcommand here has one option of every kind
// `nanopress dem run` uses (string, size_t, uint64, double, int, flag, negated flag).
// Error channels: std::invalid_argument naming the input file, CLI::ParseError (CLI11's
// messages about a value or an option), as main() reports them.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "fuzz_check.hpp"
#include "input_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = "/tmp/nanopress_fuzz_input_" + std::to_string(::getpid()) + ".toml";
  {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) return 0;
    std::fwrite(data, 1, size, f);
    std::fclose(f);
  }
  CLI::App app{"fuzz"};
  app.require_subcommand(1);
  CLI::App* run = app.add_subcommand("run", "like nanopress dem run");
  run->option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  std::string input, process = "1:1", output = "run.h5", csv;
  std::size_t particles = 4000;
  std::uint64_t seed = 1;
  double pmax = 5.0;
  int threads = 0;
  bool unload = true, resume = false;
  run->add_option("--input", input, "input file");
  run->add_option("--process", process, "kx:ky");
  run->add_option("--particles", particles, "N");
  run->add_option("--seed", seed, "seed");
  run->add_option("--pmax", pmax, "GPa");
  run->add_option("--threads", threads, "threads");
  run->add_option("--output,-o", output, "file");
  run->add_option("--csv", csv, "file");
  run->add_flag("!--no-unload", unload, "stop at p_max");
  run->add_flag("--resume", resume, "resume");

  std::vector<std::string> argv_s{"nanopress", "run", "--input", path};
  std::vector<char*> argv;
  for (std::string& a : argv_s) argv.push_back(a.data());
  try {
    std::vector<std::string> args = nanopress::cli::expand_input_files(app, int(argv.size()), argv.data());
    FUZZ_CHECK(args.size() >= 2 && args[1] == "run", "expanded command line lost the subcommand");
    for (const std::string& a : args) FUZZ_CHECK(a != "--input", "--input left in the expanded command line");
    std::vector<char*> argp;
    for (std::string& a : args) argp.push_back(a.data());
    app.parse(int(argp.size()), argp.data());
  } catch (const CLI::ParseError&) {
  } catch (const std::invalid_argument& e) {
    FUZZ_CHECK(fuzz_starts_with(e.what(), "input file '" + path + "'"), "message does not name the file: '%s'",
               e.what());
  }
  return 0;
}
