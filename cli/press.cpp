// nanopress press: the finite-element pressing scenes (fem/, deal.II).
#include <memory>
#include <string>
#include <vector>

#include "commands.hpp"
#include "nanopress/fem/press.hpp"

namespace nanopress::cli {

void add_press_commands(CLI::App& app) {
  CLI::App* press = app.add_subcommand(
      "press", "finite-element pressing (die, isostatic) of a scene file (deal.II .prm)");
  struct Options {
    std::string file;
    std::vector<std::string> set;
    bool print = false;
    bool resume = false;
  };
  auto o = std::make_shared<Options>();
  press->add_option("file", o->file, "scene parameter file (.prm), e.g. examples/die_single_action.prm");
  press->add_option("--set", o->set,
                    "override one parameter, Section/Entry=value (e.g. \"Loading/Target pressure=2\")");
  press->add_flag("--print-parameters", o->print, "print every scene parameter with its documentation");
  press->add_flag("--resume", o->resume,
                  "continue from the checkpoint in <output directory>/<output name>.checkpoint "
                  "(same scene, same number of MPI ranks; subsection Checkpoint)");
  press->callback([o]() {
    if (!o->print && o->file.empty()) throw CLI::RequiredError("file (or --print-parameters)");
    int argc = 1;
    char name[] = "nanopress";
    char* args[] = {name, nullptr};
    char** argv = args;
    const int rc = nanopress::fem::run_press_command(argc, argv, o->file, o->set, o->print, o->resume);
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace nanopress::cli
