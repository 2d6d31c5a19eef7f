#pragma once
// A strict reader for deal.II-style parameter files (`set key = value`, `subsection name` ...
// `end`, `#` comments), so DEM inputs read like the FE scene files without dem/ depending on
// deal.II. Every entry keeps its line, so errors can name the file, the line and the key.
#include <string>
#include <vector>

namespace nanopress::dem {

struct ParameterEntry {
  std::string section;  ///< "" at top level, "a/b" for nested subsections
  std::string key;      ///< as written, inner blanks collapsed to one space
  std::string value;    ///< trimmed; may be empty
  int line = 0;
};

struct ParameterFile {
  std::string path;
  std::vector<ParameterEntry> entries;

  /// "file:line: " prefix for messages about an entry.
  std::string where(const ParameterEntry& e) const;
};

/// Reads and checks the syntax (balanced subsections, no stray lines, no key set twice in the
/// same section). Throws std::invalid_argument naming the file and line.
ParameterFile read_parameter_file(const std::string& path);
/// The same from text in memory (fuzzing, tests); `name` stands for the file in messages.
ParameterFile parse_parameter_text(const std::string& text, const std::string& name);

}  // namespace nanopress::dem
