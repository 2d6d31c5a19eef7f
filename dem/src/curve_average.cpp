#include "nanopress/dem/curve_average.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace nanopress::dem {

namespace {

const double nan_value = std::numeric_limits<double>::quiet_NaN();

/// Values of `cols` at the first point along rows [first, last) where `x` reaches `target`
/// (rising when `rising`, else falling), linearly interpolated; false when never reached.
bool interpolate_at(const CurveTable& t, const std::vector<std::string>& cols, const std::string& x,
                    std::size_t first, std::size_t last, double target, bool rising, std::vector<double>& out) {
  const std::vector<double>& xs = t.at(x);
  for (std::size_t i = first; i + 1 < last; ++i) {
    const double a = xs[i], b = xs[i + 1];
    const bool hit = rising ? (a <= target && target <= b) : (a >= target && target >= b);
    if (!hit) continue;
    const double w = b == a ? 0.0 : (target - a) / (b - a);
    out.resize(cols.size());
    for (std::size_t c = 0; c < cols.size(); ++c) {
      const std::vector<double>& v = t.at(cols[c]);
      out[c] = v[i] + w * (v[i + 1] - v[i]);
    }
    return true;
  }
  return false;
}

struct PhaseRange {
  std::size_t load_end = 0;  ///< one past the last loading row
  std::size_t rows = 0;
};

PhaseRange phases(const CurveTable& t) {
  const std::vector<double>& ph = t.at("phase");
  PhaseRange r;
  r.rows = ph.size();
  while (r.load_end < ph.size() && ph[r.load_end] == 0.0) ++r.load_end;
  return r;
}

}  // namespace

std::vector<std::string> averaged_columns(const CurveTable& run) {
  static const char* skip[] = {"step", "phase", "residual", "torque_residual", "seconds"};
  std::vector<std::string> out;
  for (const std::string& n : run.names)
    if (std::find(std::begin(skip), std::end(skip), n) == std::end(skip)) out.push_back(n);
  return out;
}

CurveTable average_curves(const std::vector<CurveTable>& runs, const AverageSettings& st) {
  if (runs.empty()) throw std::invalid_argument("no runs to average");
  const std::vector<std::string> cols = averaged_columns(runs.front());
  for (const CurveTable& r : runs)
    for (const std::string& c : cols) r.at(c);  // every run must have every column
  const std::size_t i_density = std::size_t(std::find(cols.begin(), cols.end(), "density") - cols.begin());
  if (i_density == cols.size()) throw std::invalid_argument("curves have no 'density' column");

  // Loading range shared by every run: from the largest initial density to the smallest
  // density at p_z = p_max.
  double rho_lo = -1e300, rho_hi = 1e300;
  std::vector<std::vector<double>> at_pmax(runs.size());
  for (std::size_t k = 0; k < runs.size(); ++k) {
    const PhaseRange ph = phases(runs[k]);
    if (ph.load_end < 2) throw std::invalid_argument("a run has fewer than two loading rows");
    rho_lo = std::max(rho_lo, runs[k].at("density")[0]);
    if (!interpolate_at(runs[k], cols, "p_z", 0, ph.load_end, st.p_max, true, at_pmax[k])) {
      // a run stopped before p_max (--no-unload with a step limit): its loading range ends at its last row
      at_pmax[k].clear();
      rho_hi = std::min(rho_hi, runs[k].at("density")[ph.load_end - 1]);
    } else {
      rho_hi = std::min(rho_hi, at_pmax[k][i_density]);
    }
  }
  if (!(rho_hi > rho_lo)) throw std::invalid_argument("the runs share no loading density range");

  CurveTable out;
  out.names.push_back("phase");
  for (const std::string& c : cols) {
    out.names.push_back(c);
    out.names.push_back(c + "_sem");
  }
  out.names.push_back("realizations");
  for (const std::string& n : out.names) out.columns[n];

  auto add_row = [&](double phase, const std::vector<std::vector<double>>& samples) {
    out.columns["phase"].push_back(phase);
    const std::size_t n = samples.size();
    for (std::size_t c = 0; c < cols.size(); ++c) {
      double mean = 0;
      for (const auto& s : samples) mean += s[c];
      mean /= double(n);
      double var = 0;
      for (const auto& s : samples) var += (s[c] - mean) * (s[c] - mean);
      const double sem = n > 1 ? std::sqrt(var / double(n - 1) / double(n)) : nan_value;
      out.columns[cols[c]].push_back(mean);
      out.columns[cols[c] + "_sem"].push_back(sem);
    }
    out.columns["realizations"].push_back(double(n));
  };

  std::vector<std::vector<double>> samples;
  std::vector<double> v;
  const long n_grid = long(std::floor((rho_hi - rho_lo) / st.density_spacing + 1e-9));
  for (long g = 0; g <= n_grid; ++g) {
    const double rho = g == 0 ? rho_lo : rho_lo + double(g) * st.density_spacing;
    samples.clear();
    for (const CurveTable& r : runs)
      if (interpolate_at(r, cols, "density", 0, phases(r).load_end, rho, true, v)) samples.push_back(v);
    if (samples.size() == runs.size()) add_row(0.0, samples);
  }
  const bool all_reached_pmax =
      std::all_of(at_pmax.begin(), at_pmax.end(), [](const std::vector<double>& s) { return !s.empty(); });
  if (!all_reached_pmax) return out;
  add_row(0.0, at_pmax);

  // Unloading from the last loading row (p_z >= p_max) down to p_z = 0.
  const long n_p = long(std::floor(st.p_max / st.pressure_spacing + 1e-9));
  for (long g = 1; g <= n_p; ++g) {
    const double pz = std::max(0.0, st.p_max - double(g) * st.pressure_spacing);
    samples.clear();
    for (const CurveTable& r : runs) {
      const PhaseRange ph = phases(r);
      if (ph.rows > ph.load_end && interpolate_at(r, cols, "p_z", ph.load_end - 1, ph.rows, pz, false, v))
        samples.push_back(v);
    }
    if (samples.size() == runs.size()) add_row(1.0, samples);
  }
  return out;
}

std::string averaged_csv(const CurveTable& t) {
  std::ostringstream s;
  for (std::size_t k = 0; k < t.names.size(); ++k) s << (k ? "," : "") << t.names[k];
  s << '\n';
  char buf[64];
  for (std::size_t i = 0; i < t.rows(); ++i) {
    for (std::size_t k = 0; k < t.names.size(); ++k) {
      const double v = t.columns.at(t.names[k])[i];
      if (k) s << ',';
      if (t.names[k] == "phase") s << (v == 0.0 ? "load" : "unload");
      else if (t.names[k] == "realizations") s << long(v);
      else if (std::isnan(v)) s << "nan";
      else {
        std::snprintf(buf, sizeof buf, "%.8g", v);
        s << buf;
      }
    }
    s << '\n';
  }
  return s.str();
}

}  // namespace nanopress::dem
