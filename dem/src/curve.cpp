#include "nanopress/dem/curve.hpp"

#include <cstdio>
#include <fstream>
#include <stdexcept>

#include "nanopress/dem/atomic_file.hpp"

namespace nanopress::dem {

const std::vector<CurveColumn>& curve_columns() {
  static const std::vector<CurveColumn> cols = {
      {"step", "1", "strain step (0 = relaxed initial structure)"},
      {"phase", "1", "load or unload"},
      {"eps_xx", "1", "logarithmic cumulative strain ln(Lx/Lx0), compression negative"},
      {"eps_yy", "1", "logarithmic cumulative strain ln(Ly/Ly0)"},
      {"eps_zz", "1", "logarithmic cumulative strain ln(Lz/Lz0)"},
      {"density", "1", "solid fraction (pi/6) N d^3 / V"},
      {"p_x", "GPa", "-sigma_xx at equilibrium (Love formula, Eq. 1)"},
      {"p_y", "GPa", "-sigma_yy at equilibrium"},
      {"p_z", "GPa", "-sigma_zz at equilibrium"},
      {"p", "GPa", "-tr(sigma)/3 at equilibrium"},
      {"tau", "GPa", "plain norm of the stress deviator (Eq. 2)"},
      {"dp_x_ela", "GPa", "elastic probe: p_x right after the affine step minus p_x at the previous equilibrium"},
      {"dp_y_ela", "GPa", "elastic probe increment of p_y"},
      {"dp_z_ela", "GPa", "elastic probe increment of p_z"},
      {"coordination", "1", "2 x touching pairs / N"},
      {"bonded_fraction", "1", "strongly bonded / touching pairs"},
      {"iterations", "1", "FIRE iterations of the relaxation"},
      {"residual", "1", "mean |F_i| / mean contact f_e at the end of the relaxation"},
      {"torque_residual", "1", "mean |T_i| / (mean contact f_e R)"},
      {"seconds", "s", "wall time of the step"},
  };
  return cols;
}

double curve_value(const CurveRow& r, std::size_t k) {
  switch (k) {
    case 0: return double(r.step);
    case 1: return double(r.phase);
    case 2: return r.eps_xx;
    case 3: return r.eps_yy;
    case 4: return r.eps_zz;
    case 5: return r.density;
    case 6: return r.p_x;
    case 7: return r.p_y;
    case 8: return r.p_z;
    case 9: return r.p;
    case 10: return r.tau;
    case 11: return r.dp_x_ela;
    case 12: return r.dp_y_ela;
    case 13: return r.dp_z_ela;
    case 14: return r.coordination;
    case 15: return r.bonded_fraction;
    case 16: return double(r.iterations);
    case 17: return r.residual;
    case 18: return r.torque_residual;
    case 19: return r.seconds;
  }
  throw std::out_of_range("curve column index");
}

void set_curve_value(CurveRow& r, std::size_t k, double v) {
  switch (k) {
    case 0: r.step = long(v); return;
    case 1: r.phase = int(v); return;
    case 2: r.eps_xx = v; return;
    case 3: r.eps_yy = v; return;
    case 4: r.eps_zz = v; return;
    case 5: r.density = v; return;
    case 6: r.p_x = v; return;
    case 7: r.p_y = v; return;
    case 8: r.p_z = v; return;
    case 9: r.p = v; return;
    case 10: r.tau = v; return;
    case 11: r.dp_x_ela = v; return;
    case 12: r.dp_y_ela = v; return;
    case 13: r.dp_z_ela = v; return;
    case 14: r.coordination = v; return;
    case 15: r.bonded_fraction = v; return;
    case 16: r.iterations = long(v); return;
    case 17: r.residual = v; return;
    case 18: r.torque_residual = v; return;
    case 19: r.seconds = v; return;
  }
  throw std::out_of_range("curve column index");
}

void write_curve_csv(const std::string& path, const std::vector<CurveRow>& rows) {
  AtomicFile file(path);
  {
    std::ofstream out(file.temporary_path());
    if (!out) throw std::runtime_error("cannot write '" + path + "'");
    const auto& cols = curve_columns();
    for (std::size_t k = 0; k < cols.size(); ++k) out << (k ? "," : "") << cols[k].name;
    out << '\n';
    char buf[64];
    for (const CurveRow& r : rows) {
      for (std::size_t k = 0; k < cols.size(); ++k) {
        if (k) out << ',';
        if (k == 1) out << phase_name(r.phase);
        else if (k == 0 || k == 16) out << long(curve_value(r, k));
        else {
          std::snprintf(buf, sizeof buf, "%.10g", curve_value(r, k));
          out << buf;
        }
      }
      out << '\n';
    }
    if (!out.flush()) throw std::runtime_error("error while writing '" + path + "'");
  }
  file.commit();
}

}  // namespace nanopress::dem
