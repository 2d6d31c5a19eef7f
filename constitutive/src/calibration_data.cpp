#include "nanopress/constitutive/calibration_data.hpp"

#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <regex>
#include <sstream>
#include <stdexcept>

namespace nanopress::constitutive::calibration {

namespace fs = std::filesystem;

const std::vector<double>& Table::at(const std::string& name, const std::string& what) const {
  auto it = columns.find(name);
  if (it == columns.end()) throw std::invalid_argument(what + ": column '" + name + "' is missing");
  return it->second;
}

std::vector<double>& Table::add(const std::string& name) {
  if (!columns.count(name)) names.push_back(name);
  return columns[name];
}

const std::vector<std::string>& required_columns() {
  static const std::vector<std::string> cols = {"phase", "eps_xx", "eps_yy", "eps_zz", "density", "p_x", "p_y",
                                                "p_z",   "p",      "tau",    "dp_x_ela", "dp_y_ela", "dp_z_ela"};
  return cols;
}

namespace {

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) {
    while (!cell.empty() && (cell.back() == '\r' || cell.back() == ' ')) cell.pop_back();
    out.push_back(cell);
  }
  if (!line.empty() && line.back() == ',') out.push_back("");
  return out;
}

bool read_line(gzFile f, std::string& line) {
  line.clear();
  char buf[4096];
  while (gzgets(f, buf, sizeof buf)) {
    line += buf;
    if (!line.empty() && line.back() == '\n') {
      line.pop_back();
      return true;
    }
  }
  return !line.empty();
}

}  // namespace

Table read_csv(const std::string& path) {
  gzFile f = gzopen(path.c_str(), "rb");
  if (!f) throw std::invalid_argument("cannot read '" + path + "'");
  Table t;
  std::string line;
  if (!read_line(f, line)) {
    gzclose(f);
    throw std::invalid_argument(path + ": empty file (no header)");
  }
  const std::vector<std::string> header = split(line);
  std::vector<std::vector<double>*> cols;
  for (const std::string& h : header) cols.push_back(&t.add(h));
  long lineno = 1;
  while (read_line(f, line)) {
    ++lineno;
    if (line.empty()) continue;
    const std::vector<std::string> cells = split(line);
    if (cells.size() != header.size()) {
      gzclose(f);
      throw std::invalid_argument(path + ":" + std::to_string(lineno) + ": " + std::to_string(cells.size()) +
                                  " cells, the header has " + std::to_string(header.size()));
    }
    for (std::size_t k = 0; k < cells.size(); ++k) {
      const std::string& c = cells[k];
      double v;
      if (header[k] == "phase" && (c == "load" || c == "unload")) v = c == "load" ? 0.0 : 1.0;
      else if (c == "nan") v = std::numeric_limits<double>::quiet_NaN();
      else {
        char* end = nullptr;
        v = std::strtod(c.c_str(), &end);
        if (c.empty() || *end != '\0') {
          gzclose(f);
          throw std::invalid_argument(path + ":" + std::to_string(lineno) + ": column '" + header[k] + "': '" + c +
                                      "' is not a number");
        }
      }
      cols[k]->push_back(v);
    }
  }
  const int err = gzclose(f);
  if (err != Z_OK) throw std::invalid_argument(path + ": read error (truncated gzip file?)");
  return t;
}

std::string process_name(double kx, double ky) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%g:%g", kx, ky);
  return buf;
}

std::string ProcessRuns::name() const { return process_name(kx, ky); }

bool parse_process_tag(const std::string& tag, double& kx, double& ky) {
  static const std::regex file_tag(R"(kx(-?[0-9.eE+-]+)_ky(-?[0-9.eE+-]+))");
  static const std::regex cli_tag(R"((-?[0-9.eE+-]+)[:;](-?[0-9.eE+-]+))");
  std::smatch m;
  if (!std::regex_match(tag, m, file_tag) && !std::regex_match(tag, m, cli_tag)) return false;
  try {
    std::size_t a = 0, b = 0;
    kx = std::stod(m[1].str(), &a);
    ky = std::stod(m[2].str(), &b);
    return long(a) == m[1].length() && long(b) == m[2].length();
  } catch (const std::exception&) {
    return false;
  }
}

const ProcessRuns* CampaignData::find(double kx, double ky) const {
  for (const ProcessRuns& p : processes)
    if (std::abs(p.kx - kx) < 1e-9 && std::abs(p.ky - ky) < 1e-9) return &p;
  return nullptr;
}

namespace {

void add_step_strain(Table& t, const std::string& file) {
  for (const std::string& c : required_columns()) t.at(c, file);
  const auto &ex = t.at("eps_xx"), &ey = t.at("eps_yy"), &ez = t.at("eps_zz");
  std::vector<double>& d = t.add("deps_vol_step");
  d.assign(t.rows(), 0.0);
  for (std::size_t i = 1; i < t.rows(); ++i) d[i] = -((ex[i] - ex[i - 1]) + (ey[i] - ey[i - 1]) + (ez[i] - ez[i - 1]));
}

std::string read_version_line(const std::string& dir) {
  std::ifstream in(dir + "/README.md");
  std::string line;
  while (std::getline(in, line))
    if (line.find("nanopress dem campaign") != std::string::npos && line.find("Written by") != std::string::npos)
      return line;
  return "";
}

}  // namespace

std::vector<ProcessRuns> hold_out_processes(CampaignData& data, const std::vector<std::string>& names,
                                            const std::string& option) {
  std::vector<ProcessRuns> held;
  for (const std::string& name : names) {
    double kx = 0, ky = 0;
    if (!parse_process_tag(name, kx, ky))
      throw std::invalid_argument(option + ": '" + name + "' is not a process (kx:ky, e.g. 0:-0.3)");
    if (std::abs(kx - 1.0) < 1e-9 && std::abs(ky - 1.0) < 1e-9)
      throw std::invalid_argument(option + ": 1:1 cannot be held out (the p_a table and the rho_plast split come from it)");
    const ProcessRuns* found = data.find(kx, ky);
    if (!found) {
      const bool twice = std::any_of(held.begin(), held.end(), [&](const ProcessRuns& p) { return p.name() == process_name(kx, ky); });
      std::string known;
      for (const ProcessRuns& p : data.processes) known += (known.empty() ? "" : ", ") + p.name();
      throw std::invalid_argument(option + ": " + process_name(kx, ky) +
                                  (twice ? " is named twice" : " is not a process of " + data.directory + " (it has " + known + ")"));
    }
    const auto it = data.processes.begin() + (found - data.processes.data());
    held.push_back(std::move(*it));
    data.processes.erase(it);
  }
  return held;
}

CampaignData campaign_from_files(const std::vector<std::string>& files, const std::string& directory) {
  static const std::regex run_name(R"((kx[^_]+_ky[^_]+)_seed([0-9]+)\.csv(\.gz)?)");
  CampaignData data;
  data.directory = directory;
  std::map<std::string, std::map<int, std::string>> by_tag;
  for (const std::string& f : files) {
    const std::string base = fs::path(f).filename().string();
    std::smatch m;
    if (!std::regex_match(base, m, run_name))
      throw std::invalid_argument("'" + f + "' is not named <process>_seed<k>.csv.gz (e.g. kx0_ky0.5_seed3.csv.gz)");
    by_tag[m[1].str()][std::stoi(m[2].str())] = f;
  }
  for (const auto& [tag, seeds] : by_tag) {
    ProcessRuns p;
    p.tag = tag;
    if (!parse_process_tag(tag, p.kx, p.ky)) throw std::invalid_argument("cannot read the process of '" + tag + "'");
    for (const auto& [seed, file] : seeds) {
      Table t = read_csv(file);
      add_step_strain(t, file);
      p.seeds.push_back(seed);
      p.runs.push_back(std::move(t));
    }
    data.processes.push_back(std::move(p));
  }
  return data;
}

CampaignData read_campaign(const std::string& directory) {
  const fs::path runs = fs::path(directory) / "runs";
  if (!fs::is_directory(directory)) throw std::invalid_argument("data directory '" + directory + "' does not exist");
  if (!fs::is_directory(runs))
    throw std::invalid_argument("'" + runs.string() +
                                "' does not exist: calibrate needs the per-realization curves of a `nanopress dem "
                                "campaign` output directory (runs/<process>_seed<k>.csv.gz)");
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(runs)) {
    const std::string n = e.path().filename().string();
    if (e.is_regular_file() && (n.size() > 7 && (n.find(".csv.gz") == n.size() - 7 || n.find(".csv") == n.size() - 4)))
      files.push_back(e.path().string());
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) throw std::invalid_argument("'" + runs.string() + "' holds no <process>_seed<k>.csv.gz files");
  CampaignData d = campaign_from_files(files, directory);
  d.version_line = read_version_line(directory);
  return d;
}

namespace {

std::size_t load_end(const Table& t) {
  const std::vector<double>& ph = t.at("phase");
  std::size_t e = 0;
  while (e < ph.size() && ph[e] == 0.0) ++e;
  return e;
}

/// Columns at the first point of rows [first, last) where x reaches target, linear in between.
bool interpolate_at(const Table& t, const std::vector<std::string>& cols, const std::string& x, std::size_t first,
                    std::size_t last, double target, bool rising, std::vector<double>& out) {
  const std::vector<double>& xs = t.columns.at(x);
  for (std::size_t i = first; i + 1 < last; ++i) {
    const double a = xs[i], b = xs[i + 1];
    if (!(rising ? (a <= target && target <= b) : (a >= target && target >= b))) continue;
    const double w = b == a ? 0.0 : (target - a) / (b - a);
    out.resize(cols.size());
    for (std::size_t c = 0; c < cols.size(); ++c) {
      const std::vector<double>& v = t.columns.at(cols[c]);
      out[c] = v[i] + w * (v[i + 1] - v[i]);
    }
    return true;
  }
  return false;
}

}  // namespace

Table average_runs(const std::vector<const Table*>& runs, const AverageSettings& st, const std::string& what) {
  if (runs.empty()) throw std::invalid_argument(what + ": no realizations");
  std::vector<std::string> cols;
  for (const std::string& c : required_columns())
    if (c != "phase") cols.push_back(c);
  cols.push_back("deps_vol_step");
  for (const Table* r : runs)
    for (const std::string& c : cols) r->at(c, what);
  const std::size_t i_density = 4;  // position of "density" in cols
  double rho_lo = -1e300, rho_hi = 1e300;
  std::vector<std::vector<double>> at_pmax(runs.size());
  for (std::size_t k = 0; k < runs.size(); ++k) {
    const std::size_t le = load_end(*runs[k]);
    if (le < 2) throw std::invalid_argument(what + ": a realization has fewer than two loading rows");
    if (le == runs[k]->rows())
      throw std::invalid_argument(what + ": a realization has no unloading branch (phase 'unload' rows)");
    rho_lo = std::max(rho_lo, runs[k]->columns.at("density")[0]);
    if (!interpolate_at(*runs[k], cols, "p_z", 0, le, st.p_max_GPa, true, at_pmax[k])) {
      std::ostringstream m;
      m << what << ": a realization never reaches p_z = p_max = " << st.p_max_GPa << " GPa on loading (it ends at "
        << runs[k]->columns.at("p_z")[le - 1] << " GPa); set --pmax to the campaign's p_max";
      throw std::invalid_argument(m.str());
    }
    rho_hi = std::min(rho_hi, at_pmax[k][i_density]);
  }
  if (!(rho_hi > rho_lo)) throw std::invalid_argument(what + ": the realizations share no loading density range");

  Table out;
  std::vector<double>* phase = &out.add("phase");
  std::vector<std::vector<double>*> mean_cols, sem_cols;
  for (const std::string& c : cols) {
    mean_cols.push_back(&out.add(c));
    sem_cols.push_back(&out.add(c + "_sem"));
  }
  std::vector<double>* nreal = &out.add("realizations");
  auto add_row = [&](double ph, const std::vector<std::vector<double>>& s) {
    phase->push_back(ph);
    const double n = double(s.size());
    for (std::size_t c = 0; c < cols.size(); ++c) {
      double mean = 0, var = 0;
      for (const auto& v : s) mean += v[c];
      mean /= n;
      for (const auto& v : s) var += (v[c] - mean) * (v[c] - mean);
      mean_cols[c]->push_back(mean);
      sem_cols[c]->push_back(s.size() > 1 ? std::sqrt(var / (n - 1) / n) : 0.0);
    }
    nreal->push_back(n);
  };
  std::vector<std::vector<double>> samples;
  std::vector<double> v;
  const long n_grid = long(std::floor((rho_hi - rho_lo) / st.density_spacing + 1e-9));
  for (long g = 0; g <= n_grid; ++g) {
    const double rho = g == 0 ? rho_lo : rho_lo + double(g) * st.density_spacing;
    samples.clear();
    for (const Table* r : runs)
      if (interpolate_at(*r, cols, "density", 0, load_end(*r), rho, true, v)) samples.push_back(v);
    if (samples.size() == runs.size()) add_row(0.0, samples);
  }
  add_row(0.0, at_pmax);
  const long n_p = long(std::floor(st.p_max_GPa / st.pressure_spacing + 1e-9));
  for (long g = 1; g <= n_p; ++g) {
    const double pz = std::max(0.0, st.p_max_GPa - double(g) * st.pressure_spacing);
    samples.clear();
    for (const Table* r : runs) {
      const std::size_t le = load_end(*r);
      if (interpolate_at(*r, cols, "p_z", le - 1, r->rows(), pz, false, v)) samples.push_back(v);
    }
    if (samples.size() == runs.size()) add_row(1.0, samples);
  }
  return out;
}

}  // namespace nanopress::constitutive::calibration
