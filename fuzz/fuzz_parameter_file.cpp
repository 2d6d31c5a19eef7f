// libFuzzer target: dem::parse_parameter_text (the reader behind dem::read_parameter_file, the
// deal.II-style syntax of campaign and pipeline files) on arbitrary bytes.
// Error channel: std::invalid_argument whose message starts with the file name and a line.
#include <cstddef>
#include <cstdint>
#include <set>
#include <stdexcept>
#include <string>

#include "fuzz_check.hpp"
#include "nanopress/dem/parameter_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::string name = "fuzz.prm";
  std::size_t lines = 1;
  for (char c : text) lines += c == '\n';
  try {
    const nanopress::dem::ParameterFile f = nanopress::dem::parse_parameter_text(text, name);
    FUZZ_CHECK(f.path == name, "path '%s'", f.path.c_str());
    std::set<std::string> seen;
    int last_line = 0;
    for (const nanopress::dem::ParameterEntry& e : f.entries) {
      FUZZ_CHECK(!e.key.empty(), "empty key at line %d", e.line);
      FUZZ_CHECK(e.line >= 1 && std::size_t(e.line) <= lines, "line %d of %zu", e.line, lines);
      FUZZ_CHECK(e.line > last_line, "entries out of order: line %d after %d", e.line, last_line);
      last_line = e.line;
      FUZZ_CHECK(e.key.find('#') == std::string::npos && e.value.find('#') == std::string::npos,
                 "comment kept in '%s' = '%s'", e.key.c_str(), e.value.c_str());
      FUZZ_CHECK(e.key.front() != ' ' && e.key.back() != ' ', "key '%s' not trimmed", e.key.c_str());
      FUZZ_CHECK(seen.insert(e.section + '\n' + e.key).second, "key '%s' twice", e.key.c_str());
      FUZZ_CHECK(fuzz_starts_with(f.where(e), name + ":"), "where() = '%s'", f.where(e).c_str());
    }
  } catch (const std::invalid_argument& e) {
    FUZZ_CHECK(fuzz_starts_with(e.what(), name + ":"), "message does not name the file: '%s'", e.what());
  }
  return 0;
}
