#include "nanopress/dem/curve_table.hpp"

#include <zlib.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "nanopress/dem/atomic_file.hpp"

namespace nanopress::dem {

namespace {

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) {
    if (!cell.empty() && cell.back() == '\r') cell.pop_back();
    out.push_back(cell);
  }
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

}  // namespace

const std::vector<double>& CurveTable::at(const std::string& name) const {
  const auto it = columns.find(name);
  if (it == columns.end()) throw std::invalid_argument("curve has no column '" + name + "'");
  return it->second;
}

std::string read_text_file(const std::string& path) {
  if (ends_with(path, ".gz")) {
    gzFile f = gzopen(path.c_str(), "rb");
    if (!f) throw std::invalid_argument("'" + path + "' cannot be read");
    std::string text;
    char buf[1 << 16];
    int n;
    while ((n = gzread(f, buf, sizeof buf)) > 0) text.append(buf, std::size_t(n));
    const bool bad = n < 0;
    gzclose(f);
    if (bad) throw std::invalid_argument("'" + path + "' is not a complete gzip file");
    return text;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument("'" + path + "' cannot be read");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void write_text_file(const std::string& path, const std::string& text) {
  AtomicFile file(path);
  if (ends_with(path, ".gz")) {
    gzFile f = gzopen(file.temporary_path().c_str(), "wb9");
    if (!f) throw std::runtime_error("cannot write '" + path + "'");
    const bool ok = gzwrite(f, text.data(), unsigned(text.size())) == int(text.size());
    if (gzclose(f) != Z_OK || !ok) throw std::runtime_error("error while writing '" + path + "'");
  } else {
    std::ofstream out(file.temporary_path(), std::ios::binary);
    if (!out) throw std::runtime_error("cannot write '" + path + "'");
    out << text;
    if (!out.flush()) throw std::runtime_error("error while writing '" + path + "'");
  }
  file.commit();
}

CurveTable read_curve_table(const std::string& path) {
  std::istringstream in(read_text_file(path));
  CurveTable t;
  std::string line;
  if (!std::getline(in, line)) throw std::invalid_argument("'" + path + "' is empty");
  t.names = split(line);
  for (const std::string& n : t.names) {
    if (n.empty()) throw std::invalid_argument("'" + path + "': empty column name in the header");
    t.columns[n];
  }
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line == "\r") continue;
    const std::vector<std::string> cells = split(line);
    if (cells.size() != t.names.size())
      throw std::invalid_argument("'" + path + "' line " + std::to_string(line_no) + ": " +
                                  std::to_string(cells.size()) + " values for " + std::to_string(t.names.size()) +
                                  " columns");
    for (std::size_t k = 0; k < cells.size(); ++k) {
      double v;
      if (t.names[k] == "phase" && (cells[k] == "load" || cells[k] == "unload")) {
        v = cells[k] == "load" ? 0.0 : 1.0;
      } else {
        char* end = nullptr;
        v = std::strtod(cells[k].c_str(), &end);
        if (cells[k].empty() || *end != '\0')
          throw std::invalid_argument("'" + path + "' line " + std::to_string(line_no) + ", column '" + t.names[k] +
                                      "': '" + cells[k] + "' is not a number");
      }
      t.columns[t.names[k]].push_back(v);
    }
  }
  return t;
}

}  // namespace nanopress::dem
