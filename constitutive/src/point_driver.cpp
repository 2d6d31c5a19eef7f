#include "nanopress/constitutive/point_driver.hpp"
#include "nanopress/common/atomic_write.hpp"
#include "nanopress/common/branch_landing.hpp"
#include "nanopress/common/strain_path.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <cstdarg>
#include <cstdio>
#include <fstream>
#include <stdexcept>

namespace nanopress::constitutive {

PointProcess PointProcess::parse(const std::string& text) {
  const common::StrainPath path = common::parse_strain_path(text);
  PointProcess pr;
  pr.kappa_x = path.kappa_x;
  pr.kappa_y = path.kappa_y;
  return pr;
}

std::string PointProcess::name() const { return common::strain_path_name(kappa_x, kappa_y); }

namespace {

PointRow make_row(long step, int phase, const Eigen::Vector3d& eps, const MaterialState& s, const UpdateResult& r) {
  PointRow row;
  row.step = step;
  row.phase = phase;
  row.eps_xx = eps[0];
  row.eps_yy = eps[1];
  row.eps_zz = eps[2];
  row.density = s.density;
  row.p_x = -s.stress(0, 0);
  row.p_y = -s.stress(1, 1);
  row.p_z = -s.stress(2, 2);
  row.p = pressure(s.stress);
  row.tau = tau_norm(s.stress);
  row.density_plast = s.density_plast;
  row.plastic = r.plastic ? 1 : 0;
  row.omega = r.omega;
  row.iterations = r.iterations;
  return row;
}

/// A stress-controlled increment whose strain grows beyond this without converging is a limit
/// state of the material, not a failure of the solver.
constexpr double kLimitStrain = 0.5;
/// The residual, relative to the target stress, that a stress-controlled step accepts where no
/// Newton step lowers it (a jump of the response); elsewhere it converges to 1e-11.
constexpr double kJumpTolerance = 1e-3;
constexpr const char* kLimitStateReason = "limit state: the material carries no state with the imposed stresses";
/// the reason is this very string, not a copy: mixed_increment sets the pointer
bool is_limit_state(const UpdateResult& r) { return r.reason == kLimitStateReason; }

/// One increment with the diagonal components i in `stress_controlled` set so that
/// -sigma_ii = target[i]; the other diagonal strain increments are given in `de`.
/// Newton on the unknown strain components with the consistent tangent, damped by a backtracking
/// line search on |residual|^2. The response has a kink where the increment turns from plastic
/// to elastic (soft on one side, stiff on the other), and the plain Newton cycled across it: on
/// the calibrated model under `--lateral 0.01` the second step's iterates jumped between d eps_xx
/// = +2e-4 (elastic, residual 3e-3 GPa) and -2e-2 (plastic, 5e-3) for all 50 iterations.
UpdateResult mixed_increment(const NanopowderMaterial& mat, const MaterialState& s, Eigen::Vector3d& de,
                             const bool stress_controlled[3], const Eigen::Vector3d& target, MaterialState& out) {
  int free_idx[3], nf = 0;
  for (int i = 0; i < 3; ++i)
    if (stress_controlled[i]) free_idx[nf++] = i;
  double scale = 1e-3;
  for (int a = 0; a < nf; ++a) scale = std::max(scale, std::fabs(target[free_idx[a]]));
  Matrix6 D;
  // Each trial starts from the accepted iterate's root, predicted for the trial's own increment
  // (ReturnStart, as the finite-element solver does): the implicit rule then stays on the root
  // branch its iterates began on, and either rule saves local iterations.
  ReturnStart start;
  bool have_start = false;
  auto as_mandel = [](const Eigen::Vector3d& e) {
    Vector6 v = Vector6::Zero();
    v.head<3>() = e;
    return v;
  };
  auto evaluate = [&](const Eigen::Vector3d& e, MaterialState& o, Matrix6& Dt, Eigen::VectorXd& res) {
    const UpdateResult r = mat.update(s, as_mandel(e), o, &Dt, have_start ? &start : nullptr);
    res.resize(nf);
    for (int a = 0; a < nf; ++a) res[a] = o.stress(free_idx[a], free_idx[a]) + target[free_idx[a]];
    return r;
  };
  Eigen::VectorXd res;
  UpdateResult r = evaluate(de, out, D, res);
  if (!r.success || nf == 0) return r;
  have_start = start.set_from(r, as_mandel(de));
  for (int it = 0; it < 100; ++it) {
    if (res.cwiseAbs().maxCoeff() < 1e-11 * scale) return r;
    Eigen::MatrixXd J(nf, nf);
    for (int a = 0; a < nf; ++a)
      for (int b = 0; b < nf; ++b) J(a, b) = D(free_idx[a], free_idx[b]);
    const Eigen::VectorXd d = J.fullPivLu().solve(-res);
    // a Newton step larger than 5 % strain is cut: the tangent of a far state is a poor guide
    const double big = d.cwiseAbs().maxCoeff();
    double alpha = big > 0.05 ? 0.05 / big : 1.0;
    const double merit = res.squaredNorm();
    bool accepted = false;
    for (int ls = 0; ls < 30 && d.allFinite(); ++ls, alpha *= 0.5) {
      Eigen::Vector3d e = de;
      for (int a = 0; a < nf; ++a) e[free_idx[a]] += alpha * d[a];
      MaterialState o;
      Matrix6 Dt;
      Eigen::VectorXd rt;
      const UpdateResult rr = evaluate(e, o, Dt, rt);
      if (!rr.success || !(rt.squaredNorm() <= (1.0 - 1e-4 * alpha) * merit)) continue;
      de = e, out = o, D = Dt, res = rt, r = rr;
      have_start = start.set_from(r, as_mandel(de));
      accepted = true;
      break;
    }
    // No step along the Newton direction lowers the residual: the response jumps there (the
    // implicit rule switching between its roots at soft states; 1e-6 ... 1.4e-5 GPa at p_z =
    // 0.035 GPa under --stress-ratio 0.5, session 20's model). A residual that small is taken:
    // the stress is as close to the target as the material's response lets any strain bring it.
    if (!accepted && res.cwiseAbs().maxCoeff() < kJumpTolerance * scale) return r;
    if (!accepted) break;
  }
  r.success = false;
  // The iterates ran off to strains no increment of a path takes while the residual stalled:
  // the material carries no state with these stresses (a critical or limit state: on the top of
  // the iso-level a stress-controlled path flows without compacting, so nothing hardens).
  double drift = 0.0;
  for (int a = 0; a < nf; ++a) drift = std::max(drift, std::fabs(de[free_idx[a]]));
  r.reason = drift > kLimitStrain ? kLimitStateReason : "stress-controlled increment did not converge";
  return r;
}

/// One step of a stress- or mixed-controlled path from `s`: the targets go from `from` to `to`,
/// the driven strain components of `de` are the step's. Where the lateral Newton stalls (the
/// implicit rule at soft states: its response jumps between roots, or its lagged fallback is
/// not smooth in the increment, e.g. the first deviatoric step from an isotropic state) the step
/// goes in 2, 4, ... 64 equal parts, targets interpolated. On return `de` is the step's total.
UpdateResult controlled_step(const NanopowderMaterial& mat, const MaterialState& s, Eigen::Vector3d& de,
                             const bool stress_controlled[3], const Eigen::Vector3d& from, const Eigen::Vector3d& to,
                             MaterialState& out) {
  UpdateResult r = mixed_increment(mat, s, de, stress_controlled, to, out);
  for (int parts = 2; !r.success && !is_limit_state(r) && parts <= 64; parts *= 2) {
    MaterialState a = s, next;
    Eigen::Vector3d d = de / parts, total = Eigen::Vector3d::Zero();
    for (int k = 1; k <= parts && (r = mixed_increment(mat, a, d, stress_controlled, from + (to - from) * k / parts, next)).success; ++k) {
      a = next;
      total += d;
    }
    if (r.success) de = total, out = a;
  }
  return r;
}

std::string formatted(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
std::string formatted(const char* fmt, ...) {
  char buf[256];
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(buf, sizeof buf, fmt, args);
  va_end(args);
  return buf;
}

[[noreturn]] void throw_point_failure(long step, const MaterialState& s, const UpdateResult& r) {
  throw std::runtime_error("material point failed at step " + std::to_string(step) + " (p_z = " +
                           std::to_string(-s.stress(2, 2)) + " GPa): " + r.reason);
}

/// One branch of a strain-controlled path (phase 0 loading to p_max, 1 unloading to p_z = 0),
/// appending to `rows` from state `s` at total strain `eps`.
void strain_branch(const NanopowderMaterial& mat, const PointSettings& st, int phase, MaterialState& s,
                   Eigen::Vector3d& eps, std::vector<PointRow>& rows, long& step) {
  const Eigen::Vector3d dir(st.process.kappa_x, st.process.kappa_y, 1.0);
  const double sign = phase == 0 ? -1.0 : 1.0;
  const bool softening = st.softening_substeps > 1 && mat.parameters().elastic.unload_softening();
  MaterialState next;
  while (step < st.max_steps) {
    if (phase == 0 && -s.stress(2, 2) >= st.p_max) break;
    if (phase == 1 && -s.stress(2, 2) <= 0.0) break;
    double h = st.strain_step;
    if (st.land_on_ends && rows.size() >= 2 && rows.back().phase == phase) {
      const PointRow &a = rows[rows.size() - 2], &b = rows.back();
      h = common::landing_step(h, std::fabs(b.eps_zz - a.eps_zz), b.p_z - a.p_z,
                               (phase == 0 ? st.p_max : 0.0) - b.p_z, 1e-3);
    }
    const Eigen::Vector3d de = dir * (sign * h);
    Vector6 v = Vector6::Zero();
    v.head<3>() = de;
    ++step;
    const int n = softening && mat.unloading_factor(s) < 1.0 ? st.softening_substeps : 1;
    UpdateResult r;
    if (n == 1) {
      r = mat.update(s, v, next, nullptr);
      if (!r.success) throw_point_failure(step, s, r);
    } else {
      MaterialState sub = s;
      for (int k = 0; k < n; ++k) {
        const UpdateResult rk = mat.update(sub, Vector6(v / double(n)), next, nullptr);
        if (!rk.success) throw_point_failure(step, sub, rk);
        r.iterations += rk.iterations;
        r.plastic = r.plastic || rk.plastic;
        if (rk.plastic) r.omega = rk.omega;
        sub = next;
      }
    }
    s = next;
    eps += de;
    rows.push_back(make_row(step, phase, eps, s, r));
  }
}

}  // namespace

std::vector<PointRow> run_point_unloading(const NanopowderMaterial& mat, const PointSettings& st,
                                          const MaterialState& at_pmax, const Eigen::Vector3d& eps_at_pmax) {
  if (!(st.strain_step > 0 && st.strain_step < 0.2)) throw std::invalid_argument("strain-step must lie in (0, 0.2)");
  std::vector<PointRow> rows;
  MaterialState s = at_pmax;
  Eigen::Vector3d eps = eps_at_pmax;
  rows.push_back(make_row(0, 0, eps, s, UpdateResult{}));
  long step = 0;
  strain_branch(mat, st, 1, s, eps, rows, step);
  return rows;
}

std::vector<PointRow> run_point(const NanopowderMaterial& mat, const PointSettings& st, MaterialState* final_state,
                                std::string* stop_note) {
  if (!(st.p_max > 0)) throw std::invalid_argument("pmax must be > 0 GPa");
  if (!(st.strain_step > 0 && st.strain_step < 0.2)) throw std::invalid_argument("strain-step must lie in (0, 0.2)");
  if (!(st.density0 > 0 && st.density0 < 1)) throw std::invalid_argument("density0 must lie in (0, 1)");
  if (st.stress_steps < 1) throw std::invalid_argument("stress-steps must be >= 1");
  if (st.max_steps < 1) throw std::invalid_argument("max-steps must be >= 1");
  if (st.softening_substeps < 1 || st.softening_substeps > 4096)
    throw std::invalid_argument("softening-substeps must lie in [1, 4096]");
  std::vector<PointRow> rows;
  MaterialState s = mat.initial_state(st.density0), next;
  Eigen::Vector3d eps = Eigen::Vector3d::Zero();
  rows.push_back(make_row(0, 0, eps, s, UpdateResult{}));
  long step = 0;
  auto fail = [&](const UpdateResult& r) { throw_point_failure(step, s, r); };
  // a stress-controlled path that meets a limit state ends there, with the rows so far
  bool stopped = false;
  auto stop = [&](const std::string& why) {
    stopped = true;
    if (stop_note) *stop_note = why;
  };
  auto limit = [&](const UpdateResult& r) {
    if (!is_limit_state(r)) return false;
    stop(formatted("%s (step %ld, p_z = %.4g GPa)", kLimitStateReason, step, -s.stress(2, 2)));
    return true;
  };
  // one stress-controlled step to the pressures `target` (isostatic or stress ratio), recorded in
  // `phase`; false where the path ends at a limit state
  const bool all[3] = {true, true, true};
  Eigen::Vector3d de_stress(-1e-4, -1e-4, -1e-4);  // each step's start: the last one's strain
  auto stress_step = [&](const Eigen::Vector3d& target, int phase) {
    const UpdateResult r = controlled_step(mat, s, de_stress, all, -s.stress.diagonal(), target, next);
    ++step;
    if (!r.success && limit(r)) return false;
    if (!r.success) fail(r);
    s = next;
    eps += de_stress;
    rows.push_back(make_row(step, phase, eps, s, r));
    return true;
  };
  const double lateral_sign = 1.0;
  if (st.control == PointControl::strain) {
    for (int phase = 0; phase < (st.unload ? 2 : 1); ++phase) strain_branch(mat, st, phase, s, eps, rows, step);
  } else if (st.control == PointControl::stress_ratio) {
    const int n = st.stress_steps;
    for (int phase = 0; phase < (st.unload ? 2 : 1) && !stopped; ++phase) {
      for (int k = 1; k <= n && step < st.max_steps; ++k) {
        const double pz = phase == 0 ? st.p_max * k / n : st.p_max * (n - k) / n;
        if (!stress_step(Eigen::Vector3d(st.stress_ratio * pz, st.stress_ratio * pz, pz), phase)) break;
      }
      de_stress = -de_stress;
    }
  } else {
    const bool lateral[3] = {true, true, false};
    const double lat = lateral_sign * st.lateral_GPa;
    // The triaxial protocol: first consolidate isostatically to p = lateral (stress_steps equal
    // steps, rows of the loading phase), then drive eps_zz with p_x = p_y held. Jumping to the
    // lateral stress in the first axial step compacted the fill by 26 % laterally in one material
    // increment (calibrated model, --lateral 0.01), and the next step's Newton met the implicit
    // rule's jump between roots there.
    for (int k = 1; k <= st.stress_steps && lat > 0.0; ++k)
      if (!stress_step(Eigen::Vector3d::Constant(lat * k / st.stress_steps), 0)) break;
    Eigen::Vector3d de(0.0, 0.0, -st.strain_step);
    // A critical state under the lateral stress: p_z stays put while eps_zz grows (plastic flow
    // without compaction). The path ends there instead of running to max_steps.
    constexpr long kPlateauSteps = 200;
    double pz_window = -s.stress(2, 2);
    long window_start = step;
    for (int phase = 0; phase < (st.unload ? 2 : 1) && !stopped; ++phase) {
      de[2] = phase == 0 ? -st.strain_step : st.strain_step;
      while (step < st.max_steps) {
        if (phase == 0 && -s.stress(2, 2) >= st.p_max) break;
        // unloading ends at p_z = lateral, or when eps_zz is back where it started (the axial
        // unloading may yield in extension first and never bring p_z down to the lateral stress)
        if (phase == 1 && (-s.stress(2, 2) <= std::max(lat, 0.0) || eps[2] >= 0.0)) break;
        const Eigen::Vector3d target(lat, lat, 0.0);
        Eigen::Vector3d de_step = de;
        const UpdateResult r = controlled_step(mat, s, de_step, lateral, target, target, next);
        ++step;
        if (!r.success && limit(r)) break;
        if (!r.success) fail(r);
        de[0] = de_step[0], de[1] = de_step[1];  // the next step's lateral guess
        s = next;
        eps += de_step;
        rows.push_back(make_row(step, phase, eps, s, r));
        // on the dilatant side of the surface the flow opens the compact without end (dilation
        // does not soften: rho_plast is held): looser than its fill it has flowed apart
        if (phase == 0 && s.density < st.density0) {
          stop(formatted("critical state on the dilatant side: the density fell below the fill's %.4g at p_z = %.4g GPa "
                         "under the lateral stress %.4g GPa (step %ld)",
                         st.density0, -s.stress(2, 2), lat, step));
          break;
        }
        if (phase == 0 && step - window_start >= kPlateauSteps) {
          const double pz = -s.stress(2, 2);
          if (pz <= pz_window * (1.0 + 1e-6)) {
            stop(formatted("critical state: p_z = %.4g GPa has not risen over the last %ld steps under the lateral stress "
                           "%.4g GPa (step %ld)",
                           pz, kPlateauSteps, lat, step));
            break;
          }
          pz_window = pz;
          window_start = step;
        }
      }
    }
  }
  if (final_state) *final_state = s;
  // max-steps: the rows so far are returned; the caller sees the path did not end
  return rows;
}

void write_point_csv(const std::string& path, const std::vector<PointRow>& rows) {
  std::ostringstream out;
  out << "step,phase,eps_xx,eps_yy,eps_zz,density,p_x,p_y,p_z,p,tau,density_plast,plastic,omega,iterations\n";
  char buf[512];
  for (const PointRow& r : rows) {
    std::snprintf(buf, sizeof buf, "%ld,%s,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%d,%.6g,%d\n",
                  r.step, r.phase == 0 ? "load" : "unload", r.eps_xx, r.eps_yy, r.eps_zz, r.density, r.p_x, r.p_y,
                  r.p_z, r.p, r.tau, r.density_plast, r.plastic, r.omega, r.iterations);
    out << buf;
  }
  common::write_file_atomically(path, out.str());
}

}  // namespace nanopress::constitutive
