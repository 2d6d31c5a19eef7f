#include "nanopress/dem/parameter_file.hpp"

#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

namespace nanopress::dem {

namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

std::string collapse_blanks(const std::string& s) {
  std::string out;
  bool blank = false;
  for (char c : trim(s)) {
    if (c == ' ' || c == '\t') {
      blank = true;
      continue;
    }
    if (blank && !out.empty()) out += ' ';
    blank = false;
    out += c;
  }
  return out;
}

bool starts_with_word(const std::string& s, const std::string& word) {
  return s.compare(0, word.size(), word) == 0 && (s.size() == word.size() || s[word.size()] == ' ' || s[word.size()] == '\t');
}

}  // namespace

std::string ParameterFile::where(const ParameterEntry& e) const { return path + ":" + std::to_string(e.line) + ": "; }

namespace {

ParameterFile parse_parameter_stream(std::istream& in, const std::string& path) {
  ParameterFile file;
  file.path = path;
  std::vector<std::string> sections;
  std::set<std::string> seen;
  std::string raw;
  int line_no = 0;
  auto fail = [&](const std::string& what) {
    throw std::invalid_argument(path + ":" + std::to_string(line_no) + ": " + what);
  };
  while (std::getline(in, raw)) {
    ++line_no;
    const int first_line = line_no;
    // a backslash at the end of a line continues it on the next (as in deal.II files)
    for (std::string more; !trim(raw).empty() && trim(raw).back() == '\\' && std::getline(in, more); ++line_no) {
      raw = trim(raw);
      raw.pop_back();
      raw += " " + more;
    }
    const auto hash = raw.find('#');
    const std::string line = trim(hash == std::string::npos ? raw : raw.substr(0, hash));
    if (line.empty()) continue;
    if (starts_with_word(line, "subsection")) {
      const std::string name = collapse_blanks(line.substr(10));
      if (name.empty()) fail("'subsection' needs a name");
      sections.push_back(name);
    } else if (line == "end") {
      if (sections.empty()) fail("'end' without an open subsection");
      sections.pop_back();
    } else if (starts_with_word(line, "set")) {
      const auto eq = line.find('=');
      if (eq == std::string::npos) fail("expected 'set <key> = <value>'");
      ParameterEntry e;
      e.key = collapse_blanks(line.substr(3, eq - 3));
      e.value = trim(line.substr(eq + 1));
      e.line = first_line;
      for (std::size_t k = 0; k < sections.size(); ++k) e.section += (k ? "/" : "") + sections[k];
      if (e.key.empty()) fail("'set' without a key");
      if (!seen.insert(e.section + "\n" + e.key).second) fail("key '" + e.key + "' is set twice");
      file.entries.push_back(e);
    } else {
      fail("cannot read '" + line + "': expected 'set <key> = <value>', 'subsection <name>' or 'end'");
    }
  }
  if (!sections.empty()) {
    line_no = line_no + 1;
    fail("subsection '" + sections.back() + "' is not closed with 'end'");
  }
  return file;
}

}  // namespace

ParameterFile read_parameter_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("parameter file '" + path + "' cannot be read");
  return parse_parameter_stream(in, path);
}

ParameterFile parse_parameter_text(const std::string& text, const std::string& name) {
  std::istringstream in(text);
  return parse_parameter_stream(in, name);
}

}  // namespace nanopress::dem
