#pragma once
// A curve as named numeric columns, read from the CSV files that runs and campaigns write
// (plain or gzip-compressed, chosen by the ".gz" suffix). `phase` is stored as 0 (load) / 1 (unload).
#include <map>
#include <string>
#include <vector>

namespace nanopress::dem {

struct CurveTable {
  std::vector<std::string> names;            ///< in file order
  std::map<std::string, std::vector<double>> columns;

  std::size_t rows() const { return columns.empty() ? 0 : columns.begin()->second.size(); }
  bool has(const std::string& name) const { return columns.count(name) != 0; }
  /// Throws std::invalid_argument naming the column when it is missing.
  const std::vector<double>& at(const std::string& name) const;
};

/// Reads a CSV curve (header line, comma-separated; `phase` as load/unload). Throws
/// std::invalid_argument naming the file, the line and the column on malformed input.
CurveTable read_curve_table(const std::string& path);

/// Writes text atomically (temporary name, then rename); gzip-compressed when `path` ends in ".gz".
void write_text_file(const std::string& path, const std::string& text);
/// Reads a whole file, decompressing it when it ends in ".gz".
std::string read_text_file(const std::string& path);

}  // namespace nanopress::dem
