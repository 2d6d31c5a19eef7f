#include "nanopress/constitutive/curve_compare.hpp"
#include "nanopress/common/atomic_write.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>

namespace nanopress::constitutive {

double student_t_within(double x, int dof) {
  if (dof < 1) throw std::invalid_argument("student_t_within: dof " + std::to_string(dof) + " < 1");
  constexpr double pi = 3.14159265358979323846;
  const double theta = std::atan(std::fabs(x) / std::sqrt(double(dof)));
  const double s = std::sin(theta), c2 = std::cos(theta) * std::cos(theta);
  double sum = 1.0, term = 1.0;
  if (dof % 2 == 0) {  // sin(theta) (1 + 1/2 c^2 + 1.3/(2.4) c^4 + ... up to c^(dof-2))
    for (int k = 2; k <= dof - 2; k += 2) sum += term *= c2 * double(k - 1) / double(k);
    return s * sum;
  }
  // 2/pi (theta + sin cos (1 + 2/3 c^2 + 2.4/(3.5) c^4 + ... up to c^(dof-3))); dof = 1: 2 theta / pi
  for (int k = 2; k <= dof - 3; k += 2) sum += term *= c2 * double(k) / double(k + 1);
  return 2.0 / pi * (theta + (dof > 1 ? s * std::cos(theta) * sum : 0.0));
}

CurveTable read_curve_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("curve file '" + path + "' cannot be read");
  CurveTable t;
  std::string line;
  if (!std::getline(in, line)) throw std::invalid_argument(path + ": empty file");
  {
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) {
      if (!c.empty() && c.back() == '\r') c.pop_back();
      t.columns.push_back(c);
      t.values[c];
    }
  }
  for (const char* need : {"phase", "eps_xx", "eps_yy", "eps_zz", "density", "p_x", "p_y", "p_z", "p", "tau"})
    if (!t.has(need)) throw std::invalid_argument(path + ": column '" + need + "' is missing");
  long row = 1;
  while (std::getline(in, line)) {
    ++row;
    if (line.empty()) continue;
    std::stringstream ss(line);
    std::string cell;
    std::size_t k = 0;
    while (std::getline(ss, cell, ',') && k < t.columns.size()) {
      const std::string& c = t.columns[k++];
      double v;
      if (c == "phase") v = (cell.rfind("unload", 0) == 0) ? 1.0 : (cell.rfind("load", 0) == 0 ? 0.0 : std::stod(cell));
      else {
        try {
          v = std::stod(cell);
        } catch (const std::exception&) {
          throw std::invalid_argument(path + ": row " + std::to_string(row) + ", column '" + c + "': not a number");
        }
      }
      t.values[c].push_back(v);
    }
    if (k != t.columns.size()) throw std::invalid_argument(path + ": row " + std::to_string(row) + " is short");
  }
  if (t.rows() < 3) throw std::invalid_argument(path + ": fewer than 3 rows");
  return t;
}

PointSettings settings_from_curve(const CurveTable& dem) {
  PointSettings s;
  const auto& ph = dem.values.at("phase");
  const auto& pz = dem.values.at("p_z");
  std::size_t last_load = 0;
  for (std::size_t i = 0; i < ph.size(); ++i)
    if (ph[i] == 0) last_load = i;
  const double ez = dem.values.at("eps_zz")[last_load];
  if (!(ez < 0)) throw std::invalid_argument("the DEM curve has no compression along z");
  s.process.kappa_x = dem.values.at("eps_xx")[last_load] / ez + 0.0;  // + 0.0: no "-0"
  s.process.kappa_y = dem.values.at("eps_yy")[last_load] / ez + 0.0;
  // the CSV rounds the strains: snap the ratios to 4 decimals (the processes are given so)
  s.process.kappa_x = std::round(s.process.kappa_x * 1e4) / 1e4 + 0.0;
  s.process.kappa_y = std::round(s.process.kappa_y * 1e4) / 1e4 + 0.0;
  s.p_max = *std::max_element(pz.begin(), pz.end());
  s.density0 = dem.values.at("density")[0];
  if (dem.rows() > 2) {
    const double d = std::fabs(dem.values.at("eps_zz")[2] - dem.values.at("eps_zz")[1]);
    if (d > 0) s.strain_step = d;
  }
  s.unload = std::find(ph.begin(), ph.end(), 1.0) != ph.end();
  return s;
}

namespace {

double model_value(const PointRow& r, const std::string& q) {
  if (q == "p_z") return r.p_z;
  if (q == "p_x") return r.p_x;
  if (q == "p_y") return r.p_y;
  if (q == "p") return r.p;
  return r.tau;
}

std::vector<std::pair<double, double>> branch(const std::vector<PointRow>& m, int phase, const std::string& q) {
  std::vector<std::pair<double, double>> xy;
  for (const PointRow& r : m)
    if (r.phase == phase) xy.emplace_back(r.density, model_value(r, q));
  std::sort(xy.begin(), xy.end());
  return xy;
}

}  // namespace

std::vector<std::pair<double, double>> density_of_pz(const std::vector<PointRow>& rows) {
  std::vector<std::pair<double, double>> xy;
  for (const PointRow& r : rows) xy.emplace_back(r.p_z, r.density);
  std::sort(xy.begin(), xy.end());
  return xy;
}

double interp(const std::vector<std::pair<double, double>>& xy, double x) {
  if (xy.size() < 2 || x < xy.front().first || x > xy.back().first) return std::numeric_limits<double>::quiet_NaN();
  auto it = std::lower_bound(xy.begin(), xy.end(), std::make_pair(x, -std::numeric_limits<double>::infinity()));
  if (it == xy.begin()) return it->second;
  const auto& b = *it;
  const auto& a = *(it - 1);
  if (b.first == a.first) return b.second;
  return a.second + (b.second - a.second) * (x - a.first) / (b.first - a.first);
}

CurveComparison compare_curves(const CurveTable& dem, const std::vector<PointRow>& model) {
  CurveComparison c;
  const auto& ph = dem.values.at("phase");
  const auto& rho = dem.values.at("density");
  for (int phase = 0; phase < 2; ++phase) {
    for (const std::string q : {"p_z", "p_x", "p_y", "p", "tau"}) {
      const auto xy = branch(model, phase, q);
      QuantityError e;
      e.name = q;
      e.phase = phase;
      const bool sem = dem.has(q + "_sem");
      const std::vector<double>* realizations = sem && dem.has("realizations") ? &dem.values.at("realizations") : nullptr;
      double expected = 0;  // sum of P(|t| <= 2) over the rows (QuantityError::within_2sem_exact_mean)
      bool expected_known = realizations != nullptr;
      const bool bands = phase == 0 && q == "p_z";
      std::map<long, std::pair<DensityBand, std::size_t>> by_band;  // the band, its rows with a relative error
      std::size_t inside = 0;
      double s2 = 0;
      for (std::size_t i = 0; i < ph.size(); ++i) {
        if (int(ph[i]) != phase) continue;
        const double mv = interp(xy, rho[i]);
        if (!std::isfinite(mv)) continue;
        const double dv = dem.values.at(q)[i], err = mv - dv;
        ++e.points;
        s2 += err * err;
        e.max_abs = std::max(e.max_abs, std::fabs(err));
        const bool in = sem && std::fabs(err) <= 2 * dem.values.at(q + "_sem")[i];
        if (in) ++inside;
        if (expected_known) {
          const double n = (*realizations)[i];
          if (n >= 2 && n == std::floor(n)) expected += student_t_within(2.0, int(n) - 1);
          else expected_known = false;
        }
        if (bands) {
          const long k = long(std::floor(rho[i] / CurveComparison::band_width));
          auto& [b, relative_rows] = by_band[k];
          b.lo = double(k) * CurveComparison::band_width;
          b.hi = double(k + 1) * CurveComparison::band_width;
          ++b.points;
          if (in) ++b.within_2sem;
          if (dv >= 1e-3) {  // below, the relative error of a nearly unloaded powder says little
            b.mean_relative += err / dv;
            ++relative_rows;
          }
        }
      }
      for (auto& [k, entry] : by_band) {
        auto& [b, n] = entry;
        b.mean_relative = n ? b.mean_relative / double(n) : std::numeric_limits<double>::quiet_NaN();
        c.load_pz_bands.push_back(b);
      }
      if (e.points == 0) continue;
      e.rms = std::sqrt(s2 / double(e.points));
      if (sem) e.within_2sem = double(inside) / double(e.points);
      if (expected_known) e.within_2sem_exact_mean = expected / double(e.points);
      c.errors.push_back(e);
    }
  }
  // density at equal p_z on loading (the paper's "within 0.3 % in rho")
  std::vector<std::pair<double, double>> rho_of_pz;
  for (const PointRow& r : model)
    if (r.phase == 0 && (rho_of_pz.empty() || r.p_z > rho_of_pz.back().first)) rho_of_pz.emplace_back(r.p_z, r.density);
  double s2 = 0;
  std::size_t n = 0;
  const auto& pz = dem.values.at("p_z");
  for (std::size_t i = 0; i < ph.size(); ++i) {
    if (ph[i] != 0 || pz[i] < 1e-3) continue;
    const double mr = interp(rho_of_pz, pz[i]);
    if (!std::isfinite(mr)) continue;
    const double err = mr - rho[i];
    s2 += err * err;
    ++n;
    c.density_max_load = std::max(c.density_max_load, std::fabs(err));
  }
  c.density_rms_load = n ? std::sqrt(s2 / double(n)) : 0.0;
  for (double target : {0.01, 0.1, 0.5, 1.0, 2.0, 3.0, 4.0, 5.0}) {
    // DEM density at p_z = target on loading: first crossing
    double dem_rho = std::numeric_limits<double>::quiet_NaN();
    for (std::size_t i = 1; i < ph.size(); ++i)
      if (ph[i] == 0 && pz[i - 1] < target && pz[i] >= target) {
        dem_rho = rho[i - 1] + (rho[i] - rho[i - 1]) * (target - pz[i - 1]) / (pz[i] - pz[i - 1]);
        break;
      }
    c.density_error_at_pz.emplace_back(target, interp(rho_of_pz, target) - dem_rho);
  }
  c.unloaded_density_dem = rho.back();
  c.unloaded_density_model = model.back().density;
  return c;
}

void write_comparison_csv(const std::string& path, const CurveTable& dem, const std::vector<PointRow>& model) {
  std::ostringstream out;
  out << "source,phase,density,p_x,p_y,p_z,p,tau\n";
  const auto& v = dem.values;
  for (std::size_t i = 0; i < dem.rows(); ++i)
    out << "dem," << (v.at("phase")[i] == 0 ? "load" : "unload") << ',' << v.at("density")[i] << ',' << v.at("p_x")[i]
        << ',' << v.at("p_y")[i] << ',' << v.at("p_z")[i] << ',' << v.at("p")[i] << ',' << v.at("tau")[i] << '\n';
  for (const PointRow& r : model)
    out << "model," << (r.phase == 0 ? "load" : "unload") << ',' << r.density << ',' << r.p_x << ',' << r.p_y << ','
        << r.p_z << ',' << r.p << ',' << r.tau << '\n';
  common::write_file_atomically(path, out.str());
}

}  // namespace nanopress::constitutive
