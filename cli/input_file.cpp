#include "input_file.hpp"

#include <algorithm>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace nanopress::cli {

namespace {

std::vector<std::string> options_from_file(CLI::App& sub, const std::string& path) {
  std::ifstream probe(path);
  if (!probe) throw std::invalid_argument("input file '" + path + "' cannot be read");
  std::vector<CLI::ConfigItem> items;
  try {
    items = CLI::ConfigTOML().from_file(path);
  } catch (const std::exception& e) {
    throw std::invalid_argument("input file '" + path + "': " + e.what());
  }
  std::vector<std::string> out;
  for (const CLI::ConfigItem& item : items) {
    if (item.name == "++" || item.name == "--") continue;  // section markers
    const std::string key = item.fullname();
    CLI::Option* opt = sub.get_option_no_throw("--" + key);
    if (opt == nullptr || key == "input") {
      std::ostringstream msg;
      msg << "input file '" << path << "': unknown key '" << key << "' for '" << sub.get_name()
          << "'; allowed keys:";
      for (const CLI::Option* o : sub.get_options())
        if (!o->get_lnames().empty() && o->get_lnames().front() != "help" && o->get_lnames().front() != "input")
          msg << ' ' << o->get_lnames().front();
      throw std::invalid_argument(msg.str());
    }
    if (opt->get_expected_min() == 0) {  // a flag: true switches it on, false leaves the default
      const std::string v = item.inputs.empty() ? "true" : item.inputs.front();
      if (v == "true" || v == "1") out.push_back("--" + key);
      else if (v != "false" && v != "0")
        throw std::invalid_argument("input file '" + path + "': key '" + key + "' is a switch: use true or false");
      continue;
    }
    // One "--key=value" token per value: a value is never read as an option of its own (an
    // array element "--resume" or a string "-x.h5" stays a value), and an array given to a
    // key that takes one value is an error rather than extra command-line words.
    if (item.inputs.empty())
      throw std::invalid_argument("input file '" + path + "': key '" + key + "' needs a value");
    const int most = opt->get_items_expected_max();
    if (most >= 0 && item.inputs.size() > std::size_t(std::max(most, 1)))
      throw std::invalid_argument("input file '" + path + "': key '" + key + "' takes " +
                                  (most <= 1 ? std::string("one value") : "at most " + std::to_string(most) + " values") +
                                  ", the file gives " + std::to_string(item.inputs.size()));
    for (const std::string& v : item.inputs) out.push_back("--" + key + "=" + v);
  }
  return out;
}

}  // namespace

std::vector<std::string> expand_input_files(CLI::App& app, int argc, char** argv) {
  std::vector<std::string> args(argv, argv + argc);
  CLI::App* current = &app;
  std::vector<std::string> head{args.front()}, from_files, tail;
  bool in_options = false;
  for (std::size_t k = 1; k < args.size(); ++k) {
    const std::string& a = args[k];
    if (!in_options && a.rfind("-", 0) != 0) {
      CLI::App* sub = nullptr;
      try {
        sub = current->get_subcommand(a);
      } catch (const CLI::OptionNotFound&) {
      }
      if (sub != nullptr) {
        current = sub;
        head.push_back(a);
        continue;
      }
    }
    in_options = true;
    if (a == "--input" || a.rfind("--input=", 0) == 0) {
      std::string path;
      if (a == "--input") {
        if (k + 1 >= args.size()) throw std::invalid_argument("--input needs a file name");
        path = args[++k];
      } else {
        path = a.substr(8);
      }
      const auto opts = options_from_file(*current, path);
      from_files.insert(from_files.end(), opts.begin(), opts.end());
      continue;
    }
    tail.push_back(a);
  }
  head.insert(head.end(), from_files.begin(), from_files.end());
  head.insert(head.end(), tail.begin(), tail.end());
  return head;
}

}  // namespace nanopress::cli
