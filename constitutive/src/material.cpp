#include "nanopress/constitutive/material.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <type_traits>

#include "local_jacobian.hpp"
#include "local_jacobian_reverse.hpp"
#include "nanopress/constitutive/elasticity.hpp"

namespace nanopress::constitutive {

namespace {

// An implicit Newton (t and omega from the step's own path) that accepts its steps only after
// many halvings of the line search is not converging: at a kink of the residual (omega's
// clamps, the cone edges of the path angle) its direction is no descent direction of the merit,
// and it crawls until max_iterations. On the calibrated model's bench states, 23 410 implicit
// Newtons accepted a step only at alpha <= 2^-8 and none of them converged; they crawled 13
// iterations of ~20 evaluations each before failing, 60 % of all the residual evaluations. Such
// a Newton now fails after its fourth such step, and the fallback chain that followed its failure
// follows sooner. The held return has one smooth root and keeps crawling where it must (42 held
// Newtons converged after three such steps). docs/material.md, "Stress tests and speed".
constexpr int kCrawlHalvings = 8;
constexpr int kCrawlSteps = 3;

// The return's evaluations with shear hardening and `reference = loading` take h at its
// linear prediction where the solve's first step from there is below this (relative), and
// correct R by dR/dh times that step (local_jacobian_reverse.hpp): one solve of h = H(h) of
// about two evaluations fewer. A return is accepted only where the residual h - H(h) of its
// evaluation is below what the solve of h accepts at a settled step (1e-12, newton_reverse_h in
// local_problem.hpp), so the state it ends on is one the solved return could end on. (A step
// below 1e-13 h, the solve's other test, is no criterion at the end: where h = H(h) is badly
// conditioned its rounding alone is above it, and the Newton, its residual at rounding, could not
// finish: a fuzz increment failed after 256 substeps.) Both flow rules (the implicit one since
// session 31, after its finite-element scenes were run with it: docs/material.md, "Stress tests
// and speed").
constexpr double kHCondenseBelow = 1e-8;
constexpr double kHResidualAccepted = 1e-12;
// The fabric follows the deviator direction in full from tau = this x p on, in proportion below
// (the fabric update at the end of single_step).
constexpr double kFabricFullDeviator = 1e-4;

// The solves -J^-1 R of the local Newton (one column) and -J^-1 B of the tangent (three): the
// adjugate for a well-conditioned 3x3 (a third of the cost of a pivoted LU, which the profile
// showed), the pivoted LU when the determinant is small against the product of the row norms.
// (One function: the adjugate held in a struct cost the implicit rule's Newton 2 % of its
// instructions under callgrind.)
template <int N>
Eigen::Matrix<double, 3, N> solve3(const Eigen::Matrix3d& J, const Eigen::Matrix<double, 3, N>& B) {
  const Eigen::Vector3d c0 = J.row(1).cross(J.row(2)), c1 = J.row(2).cross(J.row(0)), c2 = J.row(0).cross(J.row(1));
  const double det = J.row(0).dot(c0);
  // |det| > 1e-8 |J_0| |J_1| |J_2|, squared: no square roots in the hot loop
  const double scale2 = J.row(0).squaredNorm() * J.row(1).squaredNorm() * J.row(2).squaredNorm();
  if (det * det > 1e-16 * scale2) {
    if constexpr (N == 1) {
      return -(c0 * B[0] + c1 * B[1] + c2 * B[2]) / det;
    } else {
      Eigen::Matrix3d inv;
      inv << c0, c1, c2;
      return -(inv / det) * B;
    }
  }
  return -Eigen::PartialPivLU<Eigen::Matrix3d>(J).solve(B);
}

using detail::History;

const Vector6& I1() {
  static const Vector6 v = mandel_identity();
  return v;
}
const Matrix6& Pdev() {
  static const Matrix6 P = Matrix6::Identity() - I1() * I1().transpose() / 3.0;
  return P;
}

/// Reverse loading: Eq. (14) holds for tau / h(c), c = n : m. In the deviatoric plane the
/// surface is the circle through tau_f along the fabric and (1 - (1 - ratio)|m|) tau_f against
/// it, centred at a |m| tau_f on the fabric axis, a = (1 - ratio) / 2: radius b = 1 - a |m|, and
/// h = a c + sqrt(b^2 - a^2 (|m|^2 - c^2)) its distance from the origin along n. A circle keeps
/// the section convex for every ratio (docs/material.md, "Reverse loading").
struct ReverseScale {
  double h = 1.0, dh_dc = 0.0, c = 0.0;
  double m2 = 0.0;  ///< |m|^2 of the fabric
};
ReverseScale reverse_scale(const ReverseParameters& rv, const Vector6& n, const Vector6& fabric) {
  ReverseScale r;
  r.c = n.dot(fabric);  // also where h = 1 (`reference = loading` near the apex needs it)
  const double m2 = fabric.squaredNorm();
  r.m2 = m2;  // (also where this pressure's ratio leaves h at 1: the return's own p may not)
  if (!rv.active() || m2 == 0.0) return r;
  const double a = 0.5 * (1.0 - rv.ratio), b = 1.0 - a * std::sqrt(m2);
  const double root = std::sqrt(std::max(b * b - a * a * (m2 - r.c * r.c), 0.0));
  r.h = a * r.c + root;
  r.dh_dc = a + (root > 0.0 ? a * a * r.c / root : 0.0);
  return r;
}

/// The Lode parameter l = 3 sqrt(6) det(m / |m|) of the fabric (deviatoric, Mandel), weighted by
/// how much fabric there is, l min(1, |m|): -1 on the compression meridian (one principal value
/// below two equal ones, tension positive: a stress deviator of uniaxial compression), +1 on the
/// extension one, 0 without a fabric. A nearly isotropic compaction's weak fabric has the
/// direction of its rounding, which the weight keeps out.
double fabric_lode_weighted(const Vector6& m) {
  const double m2 = m.squaredNorm();
  if (!(m2 > 1e-24)) return 0.0;
  // det of the tensor from its Mandel form: shear entries are m[3..5] / sqrt 2
  const double det = m[0] * m[1] * m[2] + m[3] * m[4] * m[5] / sqrt2 -
                     0.5 * (m[0] * m[3] * m[3] + m[1] * m[4] * m[4] + m[2] * m[5] * m[5]);
  const double norm = std::sqrt(m2);
  return std::clamp(3.0 * std::sqrt(6.0) * det / (m2 * norm), -1.0, 1.0) * std::min(1.0, norm);
}

/// psi after an increment of trace tr and deviator dev_de (ShearPathMemory): a compaction
/// (tr < 0) moves it towards the increment's ratio by 1 - exp(tr / memory), so that a path of
/// one ratio cut into any increments leaves the same psi; an opening or a pure shear keeps it.
double path_memory(const ShearPathMemory& pm, double psi, double tr, const Vector6& dev_de) {
  if (!(tr < 0.0)) return psi;
  const double r = std::min(dev_de.norm() / -tr, pm.ratio_max);
  return std::clamp(psi - std::expm1(tr / pm.memory_strain) * (r - psi), 0.0, pm.ratio_max);  // (rounding)
}

struct Trial {
  double rho_new, tr;
  IncrementModuli mod;
  Vector6 stress, dev_de, s_hat;
  double p, tau;
  bool isotropic;  ///< tau_tr ~ 0: the deviator direction is undefined, tau stays 0
};

/// d sigma_tr / d d_eps, including the dependence of the mean moduli on rho_new.
Matrix6 trial_tangent(const Trial& t) {
  const double drho = -t.rho_new;  // d rho_new / d tr(d_eps)
  // A = K 1 1^T + 2G P_dev + w 1^T = 2G I + ((K - 2G/3) 1 + w) 1^T, w the moduli's change with
  // rho_new; 1 has three nonzero entries in Mandel form, so A is 2G I plus three equal columns
  const Vector6 column = (t.mod.K_GPa - t.mod.G2_GPa / 3.0 + t.tr * t.mod.dK_drho_new * drho) * I1() +
                         t.dev_de * (t.mod.dG2_drho_new * drho);
  Matrix6 A = Matrix6::Zero();
  for (int j = 0; j < 3; ++j) A.col(j) = column;
  for (int j = 0; j < 6; ++j) A(j, j) += t.mod.G2_GPa;
  return A;
}

}  // namespace

FlowDirection parse_flow_direction(const std::string& name, const std::string& what) {
  if (name == "implicit") return FlowDirection::implicit;
  if (name == "secant") return FlowDirection::secant;
  throw std::invalid_argument(what + " '" + name + "': allowed implicit, secant");
}

void ReturnStart::predicted(const Vector6& d_eps, double* x) const {
  std::copy(root, root + 3, x);
  if (!has_sensitivity) return;
  double change[6];
  for (int j = 0; j < 6; ++j) change[j] = d_eps[j] - strain_increment[j];
  double y[3];
  for (int i = 0; i < 3; ++i) {
    y[i] = root[i];
    for (int j = 0; j < 6; ++j) y[i] += sensitivity[i][j] * change[j];
  }
  // a prediction that is no start (a far increment) leaves the root itself
  if (std::isfinite(y[0]) && std::isfinite(y[1]) && std::isfinite(y[2])) std::copy(y, y + 3, x);
}

bool ReturnStart::set_from(const UpdateResult& r, const Vector6& d_eps) {
  if (!r.has_root) return false;
  std::copy(r.root, r.root + 3, root);
  has_sensitivity = r.has_root_sensitivity;
  if (has_sensitivity) {
    for (int i = 0; i < 3; ++i) std::copy(r.root_sensitivity[i], r.root_sensitivity[i] + 6, sensitivity[i]);
    for (int j = 0; j < 6; ++j) strain_increment[j] = d_eps[j];
  }
  return true;
}

NanopowderMaterial::NanopowderMaterial(const ModelParameters& parameters, UpdateOptions options)
    : params_(parameters), surface_(parameters), options_(options) {
  params_.validate();
  context_ = std::make_shared<const detail::Context>(detail::make_context(params_, surface_));
}

double NanopowderMaterial::yield_function(const MaterialState& s) const { return yield_function(s, s); }

double NanopowderMaterial::yield_function(const MaterialState& s, const MaterialState& history) const {
  const Vector6 dev = deviator(to_mandel(s.stress));
  const double tau = dev.norm(), p = pressure(s.stress);
  ReverseParameters rv = params_.reverse;
  rv.ratio = reverse_ratio(p, s.density_plast, history.tau_load);
  const double h = tau > 0.0 ? reverse_scale(rv, dev / tau, history.fabric).h : 1.0;
  return surface_.f(p, tau / h, s.density_plast);
}

double NanopowderMaterial::reverse_ratio(double p, const YieldPoint& y, double tau_load) const {
  const ReverseParameters& rv = params_.reverse;
  if (!rv.active() || rv.reference == ReverseParameters::Reference::surface) return rv.ratio;
  // as the return's residual computes it (local_problem.hpp, Context::h_of_p)
  const double limit = rv.ratio * tau_load, tau_f = YieldSurface::tau_on_surface(p, y);
  if (!(tau_f > 0.0)) return 1.0;
  return std::max(limit / std::sqrt(tau_f * tau_f + limit * limit), 0.02);
}

MaterialState NanopowderMaterial::initial_state(double density, double p) const {
  MaterialState s;
  s.density = density;
  s.stress = -p * Eigen::Matrix3d::Identity();
  // Eq. (13) for an isotropic elastic rise to p at (nearly) constant rho
  s.density_plast = density - density * p / bulk_modulus_GPa(params_.elastic, density);
  if (p > 0 && surface_.at(s.density_plast).p_a < p) s.density_plast = surface_.apex().rho_plast_at(p);
  return s;
}

std::string NanopowderMaterial::fill_warning(double density, const std::string& where) const {
  // A fill a little below the table is the data's own: the DEM's 1:1 curve leaves p = 0 a few
  // thousandths above its fill, and the table starts at 10 kPa. Warned is a fill so far below that
  // the extrapolated p_a is more than a decade under the lowest calibrated one.
  const ApexTable& table = surface_.apex();
  const double rho_plast = initial_state(density).density_plast;
  const double p_a = table.p_a_GPa(rho_plast);
  if (!(p_a < 0.1 * table.first_p_a_GPa())) return {};
  char text[512];
  std::snprintf(text, sizeof text,
                "warning: %s = %.4g lies below the model's p_a table (which starts at rho_plast %.4f, p_a %.3g GPa):"
                " p_a there is %.3g GPa, an extrapolation towards the floor %.3g GPa and no calibration, so the first"
                " yield and hardening up to %.4f are not the DEM's; fill near or above %.4f, or calibrate from data"
                " filled lower",
                where.c_str(), density, table.first_rho_plast(), table.first_p_a_GPa(), p_a,
                ApexTable::kBelowTableFloor * table.first_p_a_GPa(), table.first_rho_plast(), table.first_rho_plast());
  return text;
}

UpdateResult NanopowderMaterial::update(const MaterialState& old, const Eigen::Matrix3d& de, MaterialState& updated,
                                        Matrix6* tangent, const ReturnStart* start) const {
  return update(old, to_mandel(0.5 * (de + de.transpose())), updated, tangent, start);
}

UpdateResult NanopowderMaterial::update(const MaterialState& old, const Vector6& de, MaterialState& updated,
                                        Matrix6* tangent, const ReturnStart* start) const {
  auto refuse = [](const char* why) {
    UpdateResult r;
    r.success = false;
    r.reason = why;
    return r;
  };
  if (!de.allFinite()) return refuse("non-finite strain increment");
  // A state no update can have produced (fuzz finding R1, docs/reliability.md): refused, so that
  // a success always means finite, admissible results.
  if (!old.stress.allFinite() || !std::isfinite(old.path_dp) || !std::isfinite(old.path_dtau) ||
      !std::isfinite(old.tau_load))
    return refuse("inadmissible state: non-finite stress, path direction or tau_load");
  if (!(old.path_ratio >= 0.0 && old.path_ratio <= (params_.shear.path_in_force() ? params_.shear.path.ratio_max : 0.0)))
    return refuse("inadmissible state: path ratio outside [0, yield.shear_hardening.path.ratio_max] (0 without it)");
  if (!(old.density > 0.0 && old.density < 2.0) || !(old.density_plast > 0.0 && old.density_plast < 2.0))
    return refuse("inadmissible state: rho or rho_plast outside (0, 2)");
  // shear hardening's offset: applied part of it (F <= 1), rho_c = rho_plast - applied > 0, both
  // zero without it; an offset above the model's saturation would void the bound of
  // ShearHardening (compaction could shrink the surface)
  // (applied = rho_plast - rho_c of the return: to rounding of rho_plast)
  if (!(old.shear_offset >= 0.0 && old.shear_applied >= -1e-12 && old.shear_applied <= old.shear_offset + 1e-12 &&
        old.shear_applied < old.density_plast &&
        old.shear_offset <= (params_.shear.active() ? context_->shear_rates.saturation + 1e-12 : old.shear_offset)))
    return refuse("inadmissible state: shear-hardening offset negative, above its saturation, or not its applied part");
  // A result that is not finite is a failure, never a success (the caller cuts its increment).
  auto finite_result = [&](const UpdateResult& r) {
    const bool ok = updated.stress.allFinite() && std::isfinite(updated.density) &&
                    std::isfinite(updated.density_plast) && std::isfinite(updated.path_dp) &&
                    std::isfinite(updated.path_dtau) && std::isfinite(updated.tau_load) &&
                    std::isfinite(updated.shear_offset) && std::isfinite(updated.shear_applied) &&
                    std::isfinite(updated.path_ratio) &&
                    // (a sum of finite entries is finite short of overflow past 1e308, and any
                    // NaN or infinity carries into it: a fifth of allFinite's instructions)
                    (!tangent || std::isfinite(tangent->sum()));
    if (ok) return r;
    UpdateResult bad = r;
    bad.success = false;
    bad.has_root = false;
    bad.reason = "non-finite result";
    return bad;
  };
  UpdateResult r = single_step(old, de, updated, tangent, start);
  if (r.success) return finite_result(r);
  int iterations = r.iterations;
  // The increment d cut into n equal single steps from `old`: the end state in `end`, the last
  // step's tangent in `last_tangent`, and the steps' flags, multipliers and iterations summed into
  // `total` (both optional). The map whose derivative is the tangent of a substepped update.
  auto run_substeps = [&](const Vector6& d, int n, MaterialState& end, Matrix6* last_tangent, UpdateResult* total) {
    MaterialState s = old, next;
    for (int k = 0; k < n; ++k) {
      const UpdateResult sub = single_step(s, d / double(n), next, k == n - 1 ? last_tangent : nullptr);
      if (total) {
        total->iterations += sub.iterations;
        if (!sub.success) total->reason = sub.reason;
        total->plastic |= sub.plastic;
        total->tension_cutoff |= sub.tension_cutoff;
        total->extrapolated |= sub.extrapolated;
        total->lambda += sub.lambda;
        if (sub.plastic) {
          total->omega = sub.omega;
          total->yield_value = sub.yield_value;
        }
      }
      if (!sub.success) return false;
      s = next;
    }
    end = s;
    return true;
  };
  auto substepped_stress = [&](const Vector6& d, int n, Vector6& stress) {
    MaterialState end;
    if (!run_substeps(d, n, end, nullptr, nullptr)) return false;
    stress = to_mandel(end.stress);
    return stress.allFinite();
  };
  // Sub-stepping: the same increment in n equal parts, n = 2, 4, ...
  for (int n = 2; n <= options_.max_substeps; n *= 2) {
    MaterialState s;
    UpdateResult total;
    total.substeps = n;
    total.iterations = iterations;
    const bool ok = run_substeps(de, n, s, tangent, &total);
    iterations = total.iterations;
    if (ok) {
      updated = s;
      if (tangent) {
        // The last substep's tangent (d sigma / d of that substep's increment, which is d_eps / n)
        // leaves out how the earlier substeps move its start: the tangent of the whole update is
        // taken by forward differences of the substepped map instead (6 n single steps; central
        // ones cost twice that, and in the die scene at d_eps = 0.01, where many quadrature
        // points substep, the run took 2.5 x as long). Where a perturbed run fails (a branch
        // within h), the last substep's tangent is kept and flagged.
        constexpr double h = 1e-7;
        const Vector6 base = to_mandel(s.stress);
        Matrix6 F;
        bool fd_ok = true;
        for (int j = 0; j < 6 && fd_ok; ++j) {
          Vector6 plus = de, sp;
          plus[j] += h;
          fd_ok = substepped_stress(plus, n, sp);
          if (fd_ok) F.col(j) = (sp - base) / h;
        }
        if (fd_ok) *tangent = F;
        total.tangent_approximate = !fd_ok;
      }
      return finite_result(total);
    }
    r.reason = total.reason;
  }
  r.iterations = iterations;
  r.substeps = options_.max_substeps;
  return r;
}

double NanopowderMaterial::unloading_level(const MaterialState& s, const YieldPoint& y) const {
  const Vector6 sigma = to_mandel(s.stress);
  return unloading_level(sigma, pressure(sigma), tau_norm(sigma), s.fabric, y);
}

double NanopowderMaterial::unloading_level(const Vector6& sigma, double p, double tau, const Vector6& fabric,
                                           const YieldPoint& y) const {
  // On the surface s = 1, the probe moduli. Measured against the forward surface (h = 1) also in
  // reverse loading: the softening is how far the compact has been unloaded from where it was
  // pressed, and a state on the reverse surface near p = 0 is as unloaded as the DEM's "0;0" end
  // (docs/material.md).
  if (YieldSurface::f(p, tau, y) >= -options_.tolerance) return 1.0;
  // `forward`: only the part of the deviator along the fabric (the direction the compact was
  // pressed in) counts, so a reversed deviator left at the end of a sheared unloading does not
  // hold the level up; on the forward surface the deviator lies along the fabric and s = 1
  double tau_level = tau;
  const double fabric_norm = fabric.norm();
  if (params_.elastic.unload_level == ElasticParameters::UnloadLevel::forward && fabric_norm > 0.0)
    tau_level = std::clamp(deviator(sigma).dot(fabric) / fabric_norm, 0.0, tau);
  return YieldSurface::level_ratio(p, tau_level, y);
}

double NanopowderMaterial::unloading_factor(const MaterialState& s) const {
  if (!params_.elastic.unload_softening()) return 1.0;
  return constitutive::unloading_factor(params_.elastic, unloading_level(s, surface_.at(s.density_plast)));
}

UpdateResult NanopowderMaterial::single_step(const MaterialState& old, const Vector6& de, MaterialState& out,
                                             Matrix6* D, const ReturnStart* start) const {
  UpdateResult res;
  Trial t;
  t.tr = de[0] + de[1] + de[2];
  t.rho_new = old.density * std::exp(-t.tr);
  t.dev_de = deviator(de);
  const double path_ratio_new = params_.shear.path_in_force() ? path_memory(params_.shear.path, old.path_ratio, t.tr, t.dev_de)
                                                             : old.path_ratio;
  const Vector6 s_old = to_mandel(old.stress);
  const double p_old = pressure(s_old), tau_old_norm = tau_norm(s_old);
  const double rp_n = old.density_plast;
  const double rc_n = rp_n - old.shear_applied;  // the compaction's own (ShearHardening)
  const YieldPoint y0 = surface_.at(rp_n);  // one p_a lookup for every use below
  // the level of the start-of-step stress: fixed over the increment, so the tangent keeps its
  // form (first order in the step, as the return itself)
  const double level =
      params_.elastic.unload_softening() ? unloading_level(s_old, p_old, tau_old_norm, old.fabric, y0) : 1.0;
  t.mod = increment_moduli(params_.elastic, old.density, t.rho_new, level);
  t.stress = s_old + (t.mod.K_GPa * t.tr) * I1() + t.mod.G2_GPa * t.dev_de;
  t.p = pressure(t.stress);
  // The deviator from its own parts, not from the trial stress: a large isotropic trial (a big
  // volumetric increment on a tiny p_a) leaves rounding errors of eps |sigma_tr| in
  // deviator(sigma_tr), which the unit direction then carries as a trace of eps |sigma_tr| / tau_tr:
  // the stored stress's p moved by 7e-10 of itself off the return's, f = 9.4e-10 on a surface
  // of p_a 2e-7 GPa (fuzz finding R3, docs/reliability.md).
  // The outer projection removes what rounding leaves of a trace: deviator(d_eps) of a large
  // volumetric increment has a trace of a few ulp of it, times 2G (fuzz, a 0.18 extension next
  // to a deviator of 4e-6 GPa: f = 1.3e-9 on the cut-off).
  const Vector6 dev_tr = deviator(Vector6(deviator(s_old) + t.mod.G2_GPa * t.dev_de));
  t.tau = dev_tr.norm();

  t.isotropic = t.tau <= 1e-14 * std::max(y0.p_a, std::fabs(t.p));
  t.s_hat = t.isotropic ? Vector6::Zero() : Vector6(dev_tr / t.tau);
  res.extrapolated = !surface_.in_valid_range(rp_n);
  // Reverse loading: the return below runs in (p, tau / h) with 2G / h^2, the forward law in
  // variables scaled along this step's deviator direction (the conjugate strain is h gamma).
  // With `reference = loading` h depends on the pressure (reverse_ratio): the return then lets
  // it follow its own p (Context::h_of_p); hs here is h at the trial pressure, for the elastic
  // test of the trial state on its own surface and as the scale of the Newton's start.
  // (both uses are at the old rho_plast, whose surface y0 holds)
  auto scale_at = [&](double p) {
    if (t.isotropic) return ReverseScale{};
    ReverseParameters rv = params_.reverse;
    rv.ratio = reverse_ratio(p, y0, old.tau_load);
    return reverse_scale(rv, t.s_hat, old.fabric);
  };
  const ReverseScale rs = scale_at(t.p);
  // Where the trial direction lies along the fabric, m = c n with c >= 0 (a proportional
  // loading: the DEM processes' and the bench's), h = a c + sqrt(b^2 - a^2 (m.m - c^2)) with
  // b = 1 - a |m| is 1 whatever the pressure sets a to, and h(p)'s derivatives but dh/dc vanish,
  // to the gap m.m - c^2 times O(1): below 1e-14 m.m the return with h held at the trial's (which
  // keeps dh/dc) is the one with h(p) to 1e-14. That forward return costs half as much without
  // the composition with h(p) (docs/material.md, "Stress tests and speed"). (Against the fabric,
  // c < 0, the gap vanishes too but h = 1 - 2 a |m| follows p: a reversal keeps h(p).)
  const bool along_fabric = rs.c >= 0.0 && rs.m2 - rs.c * rs.c <= 1e-14 * rs.m2;
  const bool h_of_p = !t.isotropic && params_.reverse.active() &&
                      params_.reverse.reference == ReverseParameters::Reference::loading && !along_fabric;
  const double hs = rs.h, tau_s = t.tau / hs;
  // d h / d d_eps through the trial direction: dc = (m - c n) . d s_tr / tau_tr
  auto dc_ddeps = [&](const Matrix6& A) -> Eigen::Matrix<double, 1, 6> {
    return (1.0 / t.tau) * (old.fabric - rs.c * t.s_hat).transpose() * A;
  };
  auto dh_ddeps = [&](const Matrix6& A, const ReverseScale& r) -> Eigen::Matrix<double, 1, 6> {
    if (r.dh_dc == 0.0) return Eigen::Matrix<double, 1, 6>::Zero();
    return r.dh_dc * dc_ddeps(A);
  };

  const double f_tr = YieldSurface::f(t.p, tau_s, y0);
  if (!std::isfinite(f_tr) || !std::isfinite(t.p)) {
    res.success = false;
    res.reason = "non-finite trial state";
    return res;
  }

  auto finish = [&](double p, double tau, double rho_plast) {
    out.stress = from_mandel(-p * I1() + tau * t.s_hat);
    out.density = t.rho_new;
    out.density_plast = rho_plast;
    out.path_dp = old.path_dp;
    out.path_dtau = old.path_dtau;
    out.fabric = old.fabric;
    out.tau_load = old.tau_load;
    out.shear_offset = old.shear_offset;
    out.shear_applied = old.shear_applied;
    out.path_ratio = path_ratio_new;
  };

  // Tension cut-off: p held at p_cut of the current rho_plast (perfectly plastic, purely
  // volumetric opening that does not change rho_plast); tau elastic, or on Eq. (14) at p_cut.
  auto tension = [&]() {
    res.tension_cutoff = true;
    res.plastic = false;
    const ReverseScale rc = h_of_p ? scale_at(y0.p_cut) : rs;
    const double tau_max_s = YieldSurface::tau_on_surface(y0.p_cut, y0), tau_max = rc.h * tau_max_s;
    const bool corner = t.tau > tau_max;
    const double tau = corner ? tau_max : t.tau;
    finish(y0.p_cut, tau, rp_n);
    if (D) {
      const Matrix6 A = trial_tangent(t);
      if (!corner) *D = Pdev() * A;
      else if (t.isotropic) D->setZero();
      else
        *D = (tau / t.tau) * (Pdev() - t.s_hat * t.s_hat.transpose()) * A + t.s_hat * (tau_max_s * dh_ddeps(A, rc));
    }
    return res;
  };

  if (t.p < y0.p_cut) return tension();
  if (f_tr <= options_.tolerance) {
    finish(t.p, t.tau, rp_n);
    if (D) *D = trial_tangent(t);
    return res;
  }

  // ---- plastic return: Newton on (p, tau, lambda) with a backtracking line search ----
  detail::Context c = *context_;
  c.apex = &surface_.apex();  // this object's (a copied material shares the context)
  c.h_of_p = h_of_p;
  if (options_.condense_reverse_h) c.h_condense_below = kHCondenseBelow;
  c.rev_m2 = rs.m2;
  c.rev_limit = params_.reverse.ratio * old.tau_load;
  if (params_.shear.path_in_force()) {
    // the path memory's rates, from the old state: fixed over the increment, so the return and
    // its tangent keep their form
    params_.shear.path.factors(old.path_ratio, fabric_lode_weighted(old.fabric), c.shear_rates.eta_factor,
                               c.shear_rates.recovery_factor);
  }
  c.scale = std::max(y0.p_a, std::fabs(t.p));
  const double tau_old = t.isotropic ? 0.0 : tau_old_norm;
  History h{p_old, tau_old / hs, rp_n, old.path_dp, old.path_dtau};
  h.shear_delta = old.shear_offset;
  h.shear_applied = old.shear_applied;
  if (t.isotropic) h.tau_n = 0.0;  // no deviator direction to measure a tau increment along
  const double K = t.mod.K_GPa, G2 = t.mod.G2_GPa / (hs * hs), rho_new = t.rho_new;

  double x[3];
  detail::LocalEval o;
  const double tol = options_.tolerance;
  // The tangent needs R_y at the solution: near convergence (below) the Newton evaluates its
  // next point with R_y as well, and where that point is the solution the tangent takes it as it
  // is instead of evaluating again (one evaluation of about six per plastic update with a tangent).
  // Where an evaluation with input partials was taken (x and the flow direction, which is all
  // of the residual that changes within this step), so that the tangent can tell it is its own.
  struct EvalKey {
    double x[3] = {std::numeric_limits<double>::quiet_NaN(), 0.0, 0.0};
    detail::Context::Direction direction = detail::Context::Direction::step;
    void set(const double* xv, detail::Context::Direction d) {
      std::copy(xv, xv + 3, x);
      direction = d;
    }
    bool is(double p, double tau, double lam, detail::Context::Direction d) const {
      return x[0] == p && x[1] == tau && x[2] == lam && direction == d;
    }
  };
  detail::LocalEval with_inputs;  // as residual_jacobian<true> gives it (rows not rescaled)
  EvalKey with_inputs_at;
  const bool eval_inputs_possible = D != nullptr;
  detail::ReverseEval reverse_eval;  // the last evaluation where h follows p
  EvalKey reverse_eval_at;
  auto reverse_full = [&](const double* xv, detail::ReverseEval& e) {
    detail::residual_jacobian_reverse(c, h, xv[0], xv[1], xv[2], t.p, t.tau, K, t.mod.G2_GPa, rho_new, tau_old, rs.c,
                                      e);
  };
  // into the caller's `r`, which keeps what an evaluation does not write (B and rho_y where the
  // plain evaluation runs without the inputs, h where it does not follow p): a LocalEval returned
  // by value was constructed and copied once more per evaluation, 4 % of a cold update's
  // instructions
  auto eval3 = [&](const double* xv, detail::LocalEval& r, bool inputs = false) {
    if (h_of_p) {
      // h follows p (local_jacobian_reverse.hpp), with the unscaled tau_tr, 2G and tau_n; its R1
      // is in the units of R0 already. With the input partials where the tangent may take the
      // evaluation (near convergence, as below), else R and J alone.
      if (inputs) {
        reverse_full(xv, reverse_eval);
        reverse_eval_at.set(xv, c.direction);
        r = reverse_eval.e;
      } else {
        detail::residual_jacobian_reverse<false>(c, h, xv[0], xv[1], xv[2], t.p, t.tau, K, t.mod.G2_GPa, rho_new,
                                                 tau_old, rs.c, r, nullptr);
      }
      return;
    }
    if (inputs) {
      detail::residual_jacobian<true>(c, h, xv[0], xv[1], xv[2], t.p, tau_s, K, G2, rho_new, h.tau_n, r);
      with_inputs = r;
      with_inputs_at.set(xv, c.direction);
    } else {
      detail::residual_jacobian(c, h, xv[0], xv[1], xv[2], t.p, tau_s, K, G2, rho_new, h.tau_n, r);
    }
    // Isotropic trial: tau is not an unknown (no deviator direction), R1 is replaced by tau = 0
    // in the Newton system, so it must not enter the convergence test and the merit either (it
    // did: with a flow direction that has a deviatoric part the return could never converge).
    if (t.isotropic) {
      r.R[1] = 0.0;
      r.J[1][0] = r.J[1][1] = r.J[1][2] = 0.0;
    } else if (hs != 1.0) {
      // in reverse loading R1 is in the scaled tau / h: back to the units of R0 for the merit
      // and the convergence test (a row scaling, the Newton step is the same)
      r.R[1] *= hs;
      for (double& d : r.J[1]) d *= hs;
    }
  };
  auto merit = [](const detail::LocalEval& r) { return r.R[0] * r.R[0] + r.R[1] * r.R[1] + r.R[2] * r.R[2]; };
  auto admissible = [&](const detail::LocalEval& r) {
    return std::isfinite(r.R[0]) && std::isfinite(r.R[1]) && std::isfinite(r.R[2]) && r.rho_plast > 0.0 &&
           r.rho_plast < 2.0;
  };
  auto start_from_trial = [&](double* xs) {
    xs[0] = t.p;
    xs[1] = t.isotropic ? 0.0 : tau_s;
    xs[2] = 0.0;
  };
  // The start at the old stress (the secant rule's, and the implicit rule's held return).
  // Its pressure is the old one scaled by the growth of p_a that the step's compaction gives,
  // p = s p_n with s = p_a(rho_plast_n + rho_new e^p) / p_a(rho_plast_n),
  // e^p = (p_tr - s p_n) / K (the residual's own split; s = 1 where the trial does not compact).
  // On a proportional path the stress moves along its ratio with the surface it lies on; from
  // the unscaled old stress the first two Newton steps of a cold update only approached the root
  // (max |R| 0.1 -> 0.02 -> 5e-4 on bench material's states) before converging quadratically.
  // s solves g(s) = s - p_a(rho_plast_n + rho_new e^p(s)) / p_a(rho_plast_n) = 0 by two Newton
  // passes from 1 (g' = 1 + (p_a / p_a_n) d ln p_a / d rho_plast rho_new p_n / K >= 1). The
  // fixed point s <- p_a(...) / p_a_n that did it before (session 26) contracts only by
  // (p_n / K) rho_new d ln p_a / d rho_plast, which passes 1 on dense states (ln p_a is steep
  // there): its two passes left the start 2.5 % off in p at p = 1.7 GPa on "1:1" (5 iterations).
  // The deviator follows the last step's stress path, tau = tau_n + (p - p_n) dtau / dp, where
  // that path compacted with |dtau| <= dp (History::dir_p, dir_tau; else the ratio is kept,
  // tau = s tau_n): a proportional path's stress ratio is not the surface's to keep where its
  // shape changes with rho_plast. Bench material's cold updates on calibrated_secant.json 3.18 ->
  // 2.27 iterations (off the path 3.21 -> 2.59), paper.json 2.96 -> 2.06; the fuzz's 3.33 ->
  // 2.97 (2.91 with the ratio kept everywhere, whose random increments do not follow their
  // state's last path; 3.06 with slopes up to 10) and its substepped returns 1131 -> 668 of 2e5
  // (docs/material.md, "Stress tests and speed").
  // Its plastic multiplier takes the whole rest of the increment as plastic,
  // |((p_tr - p) / K, (tau_tr - tau) / 2G)| (the flow direction is a unit vector in (p, tau)).
  // With lambda = 0 there, R0 and R1 are the trial's whole excess over the start, O(1) on a soft
  // state where nearly all of the increment is plastic, and the first Newton steps, whose
  // Jacobian then lacks every lambda-weighted curvature term, overshoot: "0;0" at rho = 0.35,
  // strain step 0.001, took 7-8 iterations with line-search halvings, 4 with it (session 25: the
  // same roots where the lambda = 0 start found one; bench material's cold plastic updates 4.45
  // -> 3.81 iterations on calibrated_secant.json).
  // A compacting root lies between p_n and p_tr (e^p > 0), so s is kept below p_tr / p_n (a large
  // increment's first pass overshoots there); an old state in tension (p_n <= 0) is not scaled.
  // the deviator of the start along the last step's stress path (above), else at the old ratio
  const bool tau_along_path = !t.isotropic && h.dir_p > 0.0 && std::fabs(h.dir_tau) <= h.dir_p;
  auto start_tau = [&](double scale) {
    if (t.isotropic) return 0.0;
    if (tau_along_path) return std::max(h.tau_n + (scale * h.p_n - h.p_n) * h.dir_tau / h.dir_p, 0.0);
    return scale * h.tau_n;
  };
  // the scale that holds x = p / p_a at the old state's (the implicit rule's, and the secant
  // rule's fallback)
  auto scale_holding_x = [&]() {
    double scale = 1.0;
    for (int pass = 0; pass < 2 && h.p_n > 0.0; ++pass) {
      const double ep = (t.p - scale * h.p_n) / K;
      if (!(ep > 0.0)) break;
      double ln_pa, dln_pa;
      surface_.apex().evaluate(rp_n + rho_new * ep, ln_pa, dln_pa);
      const double grown = std::exp(ln_pa) / y0.p_a;
      const double slope = 1.0 + grown * dln_pa * rho_new * h.p_n / K;
      scale = std::min(scale - (scale - grown) / slope, t.p / h.p_n);
    }
    return scale;
  };
  // The secant rule's scale puts the start on the new surface instead, to first order in its
  // shape. Holding x is exact only where tau1, tau2 and k do not change with rho_plast (below
  // the valid range) and the deviator keeps its ratio; elsewhere a sheared state's x moves as its
  // surface changes shape, and p_a's growth was overstated where the shear offset recovers as
  // the compaction grows. The scale that held x put p 4e-4 ... 1.5e-3 above the root on the
  // sheared processes at p >= 0.15 GPa (bench material's states): 3 Newton iterations where a
  // start within 1e-4 takes 2. So the start solves s = x_on(s) p_a(rho_plast(s)) / p_n, x_on
  // the x where the old surface linearised at the old state in (x, q, rho_plast)
  // (YieldSurface::linearise_shape) passes q = tau(s) / p_a and rho_plast(s), which is the
  // residual's, shear offset included (linear in s from s = 1): with x_on = x_n (an old state
  // on a surface whose shape does not change, no offset, the ratio kept; "1:1") the same two
  // Newton passes as the scale that holds x. Bench material's cold updates with the tangent on
  // calibrated_secant.json: 2.29 -> 1.73 Newton iterations along the path, 2.43 -> 1.93 off it,
  // 5.0 % fewer instructions off the path (benchmarks/material_instructions.py --tangent); the
  // paper's model 2.06 -> 1.84 iterations at equal instructions (no reverse loading: its
  // evaluations are cheap, the start is not). Where the old state is not on the cap side
  // (df/dx <= 0) or the root leaves (0, p_tr / p_n], the scale that holds x (docs/material.md,
  // "Stress tests and speed"). (The implicit rule's held return keeps that one: its roots, and
  // the model fitted with them, stay as they were.)
  auto scale_on_linearised_surface = [&]() {
    const double ep1 = (t.p - h.p_n) / K;
    if (!(ep1 > 0.0)) return 1.0;
    const double x_n = h.p_n / y0.p_a, q_n = h.tau_n / y0.p_a;
    const YieldSurface::ShapeLinearisation L = surface_.linearise_shape(x_n, q_n, rp_n, y0);
    if (!(L.f_x > 0.0)) return scale_holding_x();  // not on the cap side of the old surface
    const double dtau_ds = tau_along_path ? h.p_n * h.dir_tau / h.dir_p : h.tau_n;
    double rho1 = rp_n + rho_new * ep1, drho_ds = -rho_new * h.p_n / K;
    if (detail::shear_hardening_on(c, h)) {
      const double gamma = (tau_s - h.tau_n) / G2;
      const detail::ShearOffset so =
          detail::shear_offset(c.shear, h, h.rho_c_n() + rho_new * ep1, std::max(gamma, 0.0), c.shear_rates);
      rho1 = so.rho;
      drho_ds = so.d_rho_c * drho_ds - (gamma > 0.0 ? so.d_gamma : 0.0) * dtau_ds / G2;
    }
    const double inv_fx = 1.0 / L.f_x, scale_max = t.p / h.p_n;
    double scale = 1.0;
    for (int pass = 0; pass < 2; ++pass) {
      const double ds = scale - 1.0, rho = rho1 + drho_ds * ds;
      double ln_pa, dln_pa;
      surface_.apex().evaluate(rho, ln_pa, dln_pa);
      const double pa = std::exp(ln_pa), dln_ds = dln_pa * drho_ds;
      const double qs = start_tau(scale) / pa, dqs = dtau_ds / pa - qs * dln_ds;
      // the x at which the linearised surface passes this q and rho_plast, and its slope in s
      const double x_on = x_n - (L.f + L.f_q * (qs - q_n) + L.f_rho * (rho - rp_n)) * inv_fx;
      const double dx_on = -(L.f_q * dqs + L.f_rho * drho_ds) * inv_fx;
      // G(s) = s - x_on p_a / p_n: with x_on = x_n the scale that holds x (the same Newton)
      const double G = scale - x_on * pa / h.p_n, dG = 1.0 - (dx_on + x_on * dln_ds) * pa / h.p_n;
      const double next = scale - G / dG;
      if (!(dG > 0.0 && next > 0.0 && next <= scale_max)) return scale_holding_x();
      scale = next;
    }
    return scale;
  };
  const bool start_on_surface = options_.flow_direction == FlowDirection::secant && !t.isotropic && h.p_n > 0.0;
  auto hardened_old_start = [&](double* xs, bool on_surface) {
    const double scale = on_surface ? scale_on_linearised_surface() : scale_holding_x();
    xs[3] = scale;
    xs[0] = scale * h.p_n;
    xs[1] = start_tau(scale);
    // An old stress on the axis (an isotropic history, "1:1") given a deviatoric increment: tau
    // grows from 0, where the surface's tau dependence is quadratic and the Newton's first step
    // sees none of it (the bench's "1:1" states off the path: 2.42 iterations, 0.72 along it).
    // The secant rule's start takes the linear split of tau_tr at the apex instead, tau = tau_tr /
    // (1 + 2G lambda dm_tau/dtau), lambda = e^p: there (x = 1, phi = 0) n_tau = 2 tau / (p_a g^2
    // |phi'(1)|) with g = tau1 + tau2 and |phi'(1)| = k / (1 - e^-k) (1 for k = 0), t_tau = tau / p
    // and omega = omega1 clamped, on the old surface's shape: 1.42 iterations off the path (the
    // implicit rule's held return keeps its start: its results stay those calibrated.json was
    // fitted with).
    if (options_.flow_direction == FlowDirection::secant && !t.isotropic && h.tau_n <= 1e-12 * h.p_n && xs[0] > 0.0) {
      const double k = y0.k, dphi = k > 0.0 ? k / -y0.em_k : 1.0, g = y0.tau1 + y0.tau2;
      const double w = std::clamp(params_.flow.omega1, params_.flow.omega_min, params_.flow.omega_max);
      const double dm_dtau = (1.0 - w) * 2.0 / (xs[0] * g * g * dphi) + w / xs[0];
      xs[1] = tau_s / (1.0 + G2 * std::max((t.p - xs[0]) / K, 0.0) * dm_dtau);
    }
    const double ev = (t.p - xs[0]) / K, gv = t.isotropic ? 0.0 : (tau_s - xs[1]) / G2;
    xs[2] = std::sqrt(ev * ev + gv * gv);
  };
  // the Newton correction at an evaluation (non-finite where the Jacobian is singular)
  auto newton_step = [&](const detail::LocalEval& r) -> Eigen::Vector3d {
    Eigen::Matrix3d J;
    Eigen::Vector3d R;
    for (int i = 0; i < 3; ++i) {
      R[i] = r.R[i];
      for (int j = 0; j < 3; ++j) J(i, j) = r.J[i][j];
    }
    if (t.isotropic) {  // tau is not an unknown: R1 reads tau = 0
      J.row(1).setZero();
      J(1, 1) = 1.0;
      R[1] = 0.0;
    }
    return solve3(J, R);
  };
  // Newton with a backtracking line search from xs; on success x and o hold the solution, its
  // scaled residuals below `accept` (the return's tolerance where 0: a caller that wants a start
  // only asks for less). The plastic multiplier of a solution is >= 0 to within what the
  // accepted residual leaves of it (R0 = (p_tr - p - K lambda m_p) / scale): a start stopped at
  // 1e-5 next to lambda = 0 is the start the root there would have been.
  auto newton = [&](const double* xs, int max_iterations, double accept_below = 0.0) {
    const double accept = std::max(accept_below, tol);
    const double lambda_floor = accept > tol ? -accept * c.scale / K : -1e-14;
    std::copy(xs, xs + 3, x);
    eval3(x, o);
    double phi = merit(o);
    int crawled = 0;  // steps accepted only after kCrawlHalvings or more halvings
    auto converged_at = [&](const detail::LocalEval& r) {
      return std::fabs(r.R[0]) < accept && std::fabs(r.R[1]) < accept && std::fabs(r.R[2]) < accept;
    };
    for (int it = 0; it < max_iterations; ++it) {
      // converged but with h condensed above the solve's own test: again at the same x, from the
      // prediction that evaluation corrected (a Newton step from a residual at rounding could
      // find no descent for the line search)
      if (converged_at(o) && std::fabs(o.h_residual) > kHResidualAccepted) {
        eval3(x, o, eval_inputs_possible);
        phi = merit(o);
      }
      if (converged_at(o) && std::fabs(o.h_residual) <= kHResidualAccepted) return x[2] >= lambda_floor;
      ++res.iterations;
      const Eigen::Vector3d dx = newton_step(o);
      if (!dx.allFinite()) return false;
      double alpha = 1.0;
      bool accepted = false;
      // quadratic convergence from here lands below the tolerance: the next point is likely the
      // solution (1e-5: the bench's last residuals before the solution are 1e-6 ... 1e-10)
      const bool likely_last = eval_inputs_possible && std::fabs(o.R[0]) < 1e-5 && std::fabs(o.R[1]) < 1e-5 &&
                               std::fabs(o.R[2]) < 1e-5;
      // each trial is evaluated into `o` itself: a rejected one leaves x and phi as they were,
      // and where the line search fails no caller reads o (it evaluates anew or restores it)
      for (int ls = 0; ls < 30; ++ls, alpha *= 0.5) {
        const double xt[3] = {x[0] + alpha * dx[0], x[1] + alpha * dx[1], x[2] + alpha * dx[2]};
        eval3(xt, o, likely_last && ls == 0);
        if (!admissible(o)) continue;
        const double phit = merit(o);
        if (phit <= (1.0 - 1e-4 * alpha) * phi) {
          std::copy(xt, xt + 3, x);
          phi = phit;
          accepted = true;
          crawled += ls >= kCrawlHalvings;
          break;
        }
      }
      if (!accepted || (c.direction == detail::Context::Direction::step && crawled > kCrawlSteps)) return false;
    }
    return false;
  };
  double x_start[3];
  start_from_trial(x_start);
  // is xs a solution of the implicit return (t, omega from its own path)?
  auto implicit_converged = [&](const double* xs) {
    c.direction = detail::Context::Direction::step;
    detail::LocalEval r;
    eval3(xs, r);
    return std::fabs(r.R[0]) < tol && std::fabs(r.R[1]) < tol && std::fabs(r.R[2]) < tol && xs[2] >= -1e-14;
  };
  // The held return above the cone (below) has one root. A plain Newton towards it from xs that
  // has begun to contract and whose iterate lies farther from the region above the cone than a
  // few of its steps proves that root is no implicit root without converging it. In `bench
  // material` the check runs in 82 % (paper's model) and 48 % (calibrated) of the plastic
  // updates and ends here in 99.9 % and 91 % of them, after 2.0 iterations instead of the full
  // held Newton's 3.2 and the check's evaluation; the same results (`--stress-tests` counts
  // equal). Anything else falls through to the full Newton.
  auto held_root_clearly_not_above = [&](const double* xs) {
    double xi[3] = {xs[0], xs[1], xs[2]};
    double previous_step = std::numeric_limits<double>::infinity();
    const double s = c.t_s_hi, line_norm = std::sqrt(1.0 + s * s);
    detail::LocalEval r;
    for (int it = 0; it < 6; ++it) {
      eval3(xi, r);
      if (!admissible(r)) return false;
      ++res.iterations;
      const Eigen::Vector3d dx = newton_step(r);
      if (!dx.allFinite()) return false;
      for (int i = 0; i < 3; ++i) xi[i] += dx[i];
      const double step = std::hypot(dx[0], dx[1]);
      if (it > 0 && step <= 0.5 * previous_step) {
        const double tau_n = h_of_p ? tau_old / r.h : h.tau_n;
        const double dp = xi[0] - h.p_n, dt = xi[1] - tau_n;
        // a lower bound of the distance from (dp, dt) to {dp >= 0, dt > s dp} U {dp < 0, dt > 0}
        double distance;
        if (dp >= 0.0) {
          if (dt > s * dp) return false;
          distance = std::min((s * dp - dt) / line_norm, std::hypot(dp, std::max(-dt, 0.0)));
        } else {
          if (dt > 0.0) return false;
          distance = std::min(-dt, std::max(-dp, (s * dp - dt) / line_norm));
        }
        return distance > 4.0 * step;
      }
      previous_step = step;
    }
    return false;
  };
  const bool secant_rule = options_.flow_direction == FlowDirection::secant;
  if (secant_rule) c.direction = detail::Context::Direction::state;
  // The secant rule starts from the old stress, not from the elastic trial. At soft states
  // (p << K) the trial lies far beyond the surface, and on a steep cap the Newton from there can
  // land on a root that no path of smaller increments leads to (substepping the same increment
  // stays on another one), next to a fold where the response jumps with the increment. The old
  // state is within O(d_eps) of the root that the increment continues from, and nearer than the
  // trial: 4.4 instead of 5.2 Newton iterations on the calibrated model (bench material's
  // states). The implicit rule cannot start there: its path direction is 0/0 at the old state.
  // For large increments the old stress is a poor start: in the fuzz (increments up to 10 %) 6 %
  // (calibrated model) and 17 % (paper's) of these Newtons failed, after 25 iterations on
  // average (counted once, by instrumenting this call), before the trial start found the root.
  // So at most 15 here: `bench material --stress-tests --flow-direction secant` gives
  // fuzz_mean_iterations 2.24 (calibrated) and 2.23 (paper's), 2.69 and 2.58 without the cap,
  // 1.76 and 1.57 with the trial start alone (session 8).
  bool converged = false;
  // A root of this step's implicit return near `start` (ReturnStart): taken as it is, before
  // the rules below choose among the roots.
  bool from_start = false;
  double x_from_start[3] = {0.0, 0.0, 0.0};
  if (start) start->predicted(de, x_from_start);
  if (start && !secant_rule && !t.isotropic) {
    c.direction = detail::Context::Direction::step;
    // a root across the hydrostatic axis (tau < 0) is no usable return: the rules below then
    // choose as if there were no start
    from_start = newton(x_from_start, options_.max_iterations) && x[1] >= -1e-10 * c.scale;
    converged = from_start;
  }
  if (secant_rule) {
    // The secant return has one root, so a nearby update's root (ReturnStart: the FE Newton's
    // previous iterate at this point) only saves iterations; where its Newton fails (at most 15
    // iterations) the old stress is the start as without one.
    if (start && !t.isotropic) converged = newton(x_from_start, std::min(15, options_.max_iterations));
    // Beyond the tension cut-off the secant return has a second root: from a start perturbed
    // by 10 % the Newton found it once in 44349 fuzz returns (rho 0.365, p 0.0054 GPa, session
    // 20's model), where the start-free return compacts to p = 0.0091. A started root there is
    // not taken: the old stress decides, as without a start.
    if (converged && x[0] < surface_.p_cut(o.rho_plast, o.p_a)) converged = false;
    if (!converged) {
      double x_old[4];  // the start and its scale
      hardened_old_start(x_old, start_on_surface);
      converged = newton(x_old, std::min(15, options_.max_iterations));
      // The start on the linearised surface is a better guess of the same root, not another
      // judge: where its Newton fails, or ends beyond the tension cut-off (the second root there,
      // above), the scale that holds x decides as before. A large increment at a soft state went
      // to that root from it (the fuzz: |d eps| = 0.027 at p = 4 MPa, p = -0.95 MPa against
      // 4.8 MPa from the held-x start and from 10 ... 10^4 substeps), and increments of 5-10 %
      // converged in one step from one start and needed two substeps from the other.
      // (Where both starts lie within 1e-3 of each other a failed Newton fails from either: a
      // second try there doubled the iterations the fuzz's failing large increments waste.)
      // (Nor where the linearised start fell back to that scale itself: the same start.)
      if (start_on_surface && (!converged || x[0] < surface_.p_cut(o.rho_plast, o.p_a))) {
        const double linearised_scale = x_old[3];
        hardened_old_start(x_old, false);
        if (linearised_scale != x_old[3] && (converged || std::fabs(linearised_scale / x_old[3] - 1.0) > 1e-3))
          converged = newton(x_old, std::min(15, options_.max_iterations));
      }
    }
  }
  // The implicit rule by continuation from the last step's direction: first the return with t and
  // omega held at that direction (one smooth root, no clamp of omega switching between iterates),
  // from the old stress, then the implicit Newton from its root. Where the implicit return has
  // several roots (soft states near the cone's upper edge, "Robustness" in docs/material.md) this
  // takes the one the path continues on, whatever the increment: the calibrated model of then
  // (reverse ratio 0.188) unloaded 0:-0.1 to 0.62356 / 0.62355 / 0.62337 at d_eps_zz = 0.001 /
  // 0.0005 / 0.00025 (the Newton from the trial, before session 15: 0.6271 / 0.6249 / 0.6234), and the
  // point driver's Newton iterations on the sheared processes fell 2-8x. Where the held return
  // does not converge from the old stress (large increments), it starts from the trial; where
  // the implicit Newton fails from its root, the trial start below is tried as before.
  // The held root is only the implicit Newton's start, so its Newton stops at scaled residuals
  // of 1e-5 (the implicit Newton converges quadratically from there as from the root): bench
  // material's cold updates 6.24 -> 5.27 iterations on the paper's model, 7.91 -> 6.99 on the
  // calibrated one, with the same results (checksums of the 256 states equal to 15 digits;
  // 1e-3 gave 5.3 / 6.9 but a start that far from the held root may sit in another root's basin
  // where the implicit return has several).
  if (!converged && !secant_rule && !t.isotropic) {
    c.direction = detail::Context::Direction::held;
    double x_old[4];
    hardened_old_start(x_old, false);
    constexpr double held_start_accept = 1e-5;
    bool held_ok = newton(x_old, std::min(15, options_.max_iterations), held_start_accept);
    if (!held_ok) held_ok = newton(x_start, options_.max_iterations, held_start_accept);
    c.direction = detail::Context::Direction::step;
    if (held_ok) {
      const double x_held[3] = {x[0], x[1], x[2]};
      converged = newton(x_held, options_.max_iterations);
    }
  }
  if (!converged) converged = newton(x_start, options_.max_iterations);
  // The implicit rule can have several roots: at soft states (p << K) whose path lies near the
  // upper edge s_hi of the cone there are up to three (docs/material.md, "Robustness"), and
  // a Newton from the trial lands on one or another depending on the increment, so that the
  // response jumps between neighbouring increments. Where the return with the values above the
  // cone (omega = omega_min, t at the upper edge; the associated return for the default clamp)
  // is itself a root (its own path lies above the cone), it is the one taken: it exists on a
  // whole neighbourhood of increments and is the same for all of them.
  if (!secant_rule && !t.isotropic && !from_start && !(converged && o.omega <= params_.flow.omega_min)) {
    const double x_keep[3] = {x[0], x[1], x[2]};
    const detail::LocalEval o_keep = o;
    c.direction = detail::Context::Direction::held;
    h.dir_p = 0.0;  // straight up in (p, tau): above the cone
    h.dir_tau = 1.0;
    // from the root just found where there is one (on the same surface, nearer than the trial;
    // the held return has one root, so the start only changes the iterations), else the trial
    bool above = false;
    if (!(converged && held_root_clearly_not_above(x_keep))) {
      bool above_solved = converged && newton(x_keep, options_.max_iterations);
      if (!above_solved) above_solved = newton(x_start, options_.max_iterations);
      above = above_solved && implicit_converged(x);
    }
    h.dir_p = old.path_dp;
    h.dir_tau = old.path_dtau;
    c.direction = detail::Context::Direction::step;
    if (above) {
      eval3(x, o);
      converged = true;
    } else if (converged) {
      std::copy(x_keep, x_keep + 3, x);
      o = o_keep;
    }
  }
  if (!converged && !secant_rule) {
    // The Newton on (p, tau, lambda) can stall although the implicit return has a solution: t
    // and omega depend on the angle of the step's own stress path, whose sensitivity to
    // (p, tau) is 1/|delta sigma| (large where the material is soft, p << K, and the step
    // moves the stress little), and omega has kinks at its clamps. Its failure used to switch
    // the flow to the last step's direction: a jump of the response between neighbouring
    // strain increments that a finite-element Newton cannot converge across. The implicit
    // return is found instead as a root in the angle: g(theta) = (angle of the path of the
    // return with t, omega held at theta) - theta, each a plain non-associated return. The
    // search walks outwards from the last step's direction (steps doubling from 0.5 degrees;
    // the first bracket is the root nearest to that direction) and refines the bracket by
    // regula falsi (Illinois) until the implicit residual itself is below the tolerance.
    constexpr double pi = 3.14159265358979323846;
    auto wrap = [&](double a) {
      while (a > pi) a -= 2 * pi;
      while (a <= -pi) a += 2 * pi;
      return a;
    };
    // the held return nearest to self-consistency seen in the search: the fallback where g has
    // no root (|g| smallest; the last step's direction is one of the candidates)
    bool have_best = false;
    double best_theta = 0.0, best_g = 0.0, x_best[3] = {0, 0, 0};
    // the return with t, omega held at theta, warm-started from xw (then from the trial);
    // writes the solution to xw and g(theta)
    auto held_return = [&](double theta, double* xw, double& g) {
      c.direction = detail::Context::Direction::held;
      h.dir_p = std::cos(theta);
      h.dir_tau = std::sin(theta);
      bool ok = newton(xw, options_.max_iterations);
      if (!ok) {
        double xt[3];
        start_from_trial(xt);
        ok = newton(xt, options_.max_iterations);
      }
      if (!ok) return false;
      std::copy(x, x + 3, xw);
      // tau_n in the scale of this return's end (h follows p with `reference = loading`)
      const double tau_n = h_of_p ? tau_old / o.h : h.tau_n;
      const double dp = x[0] - h.p_n, dt = (t.isotropic ? 0.0 : x[1]) - tau_n;
      if (dp == 0.0 && dt == 0.0) return false;
      g = wrap(std::atan2(dt, dp) - theta);
      // a fallback candidate must be a usable return: not across the hydrostatic axis (which
      // the checks after the return refuse, failing the whole step)
      if ((!have_best || std::fabs(g) < std::fabs(best_g)) && (t.isotropic || x[1] >= -1e-10 * c.scale)) {
        have_best = true;
        best_g = g;
        best_theta = theta;
        std::copy(x, x + 3, x_best);
      }
      return true;
    };
    double x_found[3];
    auto refine = [&](double a, double ga, const double* xa_in, double b, double gb, const double* xb_in) {
      double xa[3], xb[3], xm[3];
      std::copy(xa_in, xa_in + 3, xa);
      std::copy(xb_in, xb_in + 3, xb);
      int side = 0;
      bool polished = false;
      for (int it = 0; it < 80 && std::fabs(b - a) > 1e-15; ++it) {
        double m = (a * gb - b * ga) / (gb - ga);
        if (!(std::fabs(m - a) > 0.0 && std::fabs(m - b) > 0.0)) m = 0.5 * (a + b);
        const double* near = std::fabs(m - a) < std::fabs(m - b) ? xa : xb;
        std::copy(near, near + 3, xm);
        double gm;
        if (!held_return(m, xm, gm)) return false;
        if (implicit_converged(xm)) {
          std::copy(xm, xm + 3, x_found);
          return true;
        }
        // Near the root (|g| < 1e-3 rad) the implicit Newton from the held root converges where
        // the residual is smooth there, in a few iterations, while regula falsi needs several
        // more held returns, each with its own evaluation of the implicit residual. Tried once
        // per bracket; where it fails (a kink of omega or of the cone at the root), the bracket
        // goes on.
        if (!polished && std::fabs(gm) < 1e-3) {
          polished = true;
          c.direction = detail::Context::Direction::step;
          if (newton(xm, 6)) {
            std::copy(x, x + 3, x_found);
            return true;
          }
        }
        if ((gm > 0) == (ga > 0)) {
          a = m, ga = gm;
          std::copy(xm, xm + 3, xa);
          if (side == -1) gb *= 0.5;
          side = -1;
        } else {
          b = m, gb = gm;
          std::copy(xm, xm + 3, xb);
          if (side == 1) ga *= 0.5;
          side = 1;
        }
      }
      // the bracket has collapsed: polish with the implicit Newton itself
      c.direction = detail::Context::Direction::step;
      if (!newton(xm, options_.max_iterations)) return false;
      std::copy(x, x + 3, x_found);
      return true;
    };
    const double theta0 = std::atan2(old.path_dtau, old.path_dp);
    double x0[3], g0 = 0.0;
    start_from_trial(x0);
    const bool ok0 = held_return(theta0, x0, g0);
    bool found = false;
    if (ok0) {
      if (implicit_converged(x0)) {
        found = true;
        std::copy(x0, x0 + 3, x_found);
      }
    }
    constexpr int n_offsets = 10;
    const double offsets_deg[n_offsets] = {0.5, 1, 2, 4, 8, 16, 32, 64, 128, 180};
    double th_prev[2] = {theta0, theta0}, g_prev[2] = {g0, g0}, x_prev[2][3];
    bool ok_prev[2] = {ok0, ok0};
    for (int sd = 0; sd < 2; ++sd) std::copy(x0, x0 + 3, x_prev[sd]);
    for (int k = 0; k < n_offsets && !found; ++k) {
      for (int sd = 0; sd < 2 && !found; ++sd) {
        const double th = theta0 + (sd == 0 ? 1.0 : -1.0) * offsets_deg[k] * pi / 180.0;
        double xk[3], gk = 0.0;
        if (ok_prev[sd]) std::copy(x_prev[sd], x_prev[sd] + 3, xk);
        else start_from_trial(xk);
        const bool okk = held_return(th, xk, gk);
        // a sign change through 0 (not a wrap-around through +-pi) brackets a root
        if (okk && ok_prev[sd] && (gk > 0) != (g_prev[sd] > 0) && std::fabs(gk) + std::fabs(g_prev[sd]) < pi)
          found = refine(th_prev[sd], g_prev[sd], x_prev[sd], th, gk, xk);
        th_prev[sd] = th;
        g_prev[sd] = gk;
        ok_prev[sd] = okk;
        if (okk) std::copy(xk, xk + 3, x_prev[sd]);
      }
    }
    if (!found && have_best) {
      // no root: narrow the nearest held return down by a golden-section search on |g| between
      // the scan's neighbours of the best angle (the scan's offsets double, so the best sample
      // can be 90 degrees from the minimum; each trial is one held return from the best's x)
      const double rel = wrap(best_theta - theta0), side = rel < 0 ? -1.0 : 1.0, a_rel = std::fabs(rel) * 180.0 / pi;
      double lo = 0.0, hi = 180.0;
      for (const double off : offsets_deg) {
        if (off < a_rel - 1e-9) lo = off;
        if (off > a_rel + 1e-9) {
          hi = off;
          break;
        }
      }
      if (a_rel < 1e-9) lo = -0.5;  // the best is the last step's direction itself
      double a = theta0 + side * lo * pi / 180.0, b = theta0 + side * hi * pi / 180.0;
      constexpr double golden = 0.6180339887498949;
      auto abs_g = [&](double th) {
        double xw[3], g;
        std::copy(x_best, x_best + 3, xw);
        return held_return(th, xw, g) ? std::fabs(g) : 10.0;
      };
      double m1 = b - golden * (b - a), m2 = a + golden * (b - a), f1 = abs_g(m1), f2 = abs_g(m2);
      for (int it = 0; it < 10; ++it) {
        if (f1 < f2) {
          b = m2, m2 = m1, f2 = f1;
          m1 = b - golden * (b - a);
          f1 = abs_g(m1);
        } else {
          a = m1, m1 = m2, f1 = f2;
          m2 = a + golden * (b - a);
          f2 = abs_g(m2);
        }
      }
    }
    h.dir_p = old.path_dp;
    h.dir_tau = old.path_dtau;
    if (found) {
      c.direction = detail::Context::Direction::step;
      res.angle_search = true;
      std::copy(x_found, x_found + 3, x);
      eval3(x, o);
      converged = true;
    } else if (have_best) {
      // no implicit root (the path turns within the step, or the stress barely moves and its
      // direction is noise): the held return whose own path is nearest to its direction, flagged.
      // (The last step's direction alone, the fallback before session 11, took whatever
      // direction the previous tiny step had: on the calibrated model's convergence path cut
      // into 1024 unequal steps omega jumped 0.02 -> 0.68 and the end stress by 2.6 %.)
      c.direction = detail::Context::Direction::held;
      res.lagged_direction = true;
      h.dir_p = std::cos(best_theta);
      h.dir_tau = std::sin(best_theta);
      std::copy(x_best, x_best + 3, x);
      eval3(x, o);
      converged = true;
    }
  }
  if (!converged) {
    res.success = false;
    res.reason = "return mapping did not converge";
    return res;
  }
  const double lam = std::max(x[2], 0.0);
  const double h_end = h_of_p ? o.h : hs;  // the scale of the return at its end
  double p = x[0], tau = t.isotropic ? 0.0 : h_end * x[1];
  if (tau < 0.0) {
    if (tau < -1e-10 * c.scale) {
      res.success = false;
      res.reason = "return crossed the hydrostatic axis";
      return res;
    }
    tau = 0.0;
  }
  const double rp = o.rho_plast;
  if (p < surface_.p_cut(rp, o.p_a)) return tension();

  res.plastic = true;
  res.lambda = lam;
  res.omega = o.omega;
  res.yield_value = o.R[2];
  res.extrapolated = res.extrapolated || !surface_.in_valid_range(rp);
  if (!t.isotropic && !res.lagged_direction) {  // where a ReturnStart is used
    res.has_root = true;
    res.root[0] = x[0];
    res.root[1] = x[1];
    res.root[2] = lam;
  }
  finish(p, tau, rp);
  // a forward plastic step (the deviator not against the fabric) raises the reference of
  // `loading`: the largest forward deviator, so that the surface of the new state (with the new
  // tau_load) never lies inside that of its return
  if (rs.c >= 0.0) out.tau_load = std::max(old.tau_load, tau);
  if (params_.reverse.active() && !t.isotropic) {
    // the fabric is made by compaction: it follows the deviator direction over a plastic
    // compaction ln(rho_c) of memory_strain, and stays as it is where the compact only shears
    // (the reverse yielding of an unloading must not erase what made it yield early)
    // The direction it follows is weighted by how deviatoric the stress is (q = 1 from tau =
    // kFabricFullDeviator p on): a nearly isotropic compaction (an isostatic part, whose
    // deviators are the finite-element solution's rounding, tau ~ 1e-10 p) made a unit fabric in a
    // random direction before, and the next noise deviator against it put the state on the
    // reverse surface of a tau_load ~ 0 (h down to its floor): the implicit rule's returns then
    // took hundreds of iterations, jumped by 5 % between increments 1e-4 apart, and the isostatic
    // cylinder's Newton stalled (docs/material.md, "Reverse loading"). The DEM processes' plastic
    // loading steps have tau >= 0.016 p (0.9:1), and q = 1 exactly wherever the calibration's
    // point runs compact: `calibrate` reproduces both model files to the bit (5e-3 instead of 1e-4
    // moved calibrated_secant.json's fit: some unloading step there compacts at tau < 5e-3 p).
    const double w = std::min(1.0, std::log(o.rho_c / rc_n) / params_.reverse.memory_strain);
    const double q = p > 0.0 && tau < kFabricFullDeviator * p ? tau / (kFabricFullDeviator * p) : 1.0;
    out.fabric = (1.0 - w) * old.fabric + w * (q * t.s_hat);
  }
  // the shear offset the return ended on (inside rp already, local_problem.hpp)
  out.shear_offset = o.shear_delta;
  out.shear_applied = rp - o.rho_c;
  {
    // in the scaled variables of the return, like the path of this step (stresses of GPa and
    // their steps: hypot's guard against overflow is not needed, and it cost 50 instructions under callgrind)
    const double dp = p - h.p_n, dtau = (tau - tau_old) / h_end, len = std::sqrt(dp * dp + dtau * dtau);
    if (len > 1e-12 * c.scale) {
      out.path_dp = dp / len;
      out.path_dtau = dtau / len;
    }
  }

  if (D) {
    // Consistent tangent: dx/dy = -R_x^{-1} R_y, R_x and R_y from one hand-derived evaluation at
    // the solution (local_jacobian.hpp; on 8- or 9-slot duals of the template before session 11:
    // 7.0e5 plastic updates/s with the tangent on the calibrated model, secant rule).
    // Where h follows p (h_of_p) the inputs are the unscaled tau_tr, 2G and the trial direction's
    // c = n . m in place of tau_n (tau_old does not depend on the increment), and tau = h tau~
    // with h a function of x and y: dtau = h dtau~ + tau~ (h_x dx + h_y dy)
    // (local_jacobian_reverse.hpp; on 9-slot duals of the template and 6x6 products before
    // session 12: 5.3e5 plastic updates/s with the tangent on a `loading` model, secant rule).
    // The held direction reads h.dir_*, which the fallback has changed since: never reused.
    const bool reusable = c.direction != detail::Context::Direction::held;
    detail::LocalEval fresh;
    const detail::LocalEval* ev = &fresh;
    if (h_of_p) {
      if (!(reusable && reverse_eval_at.is(p, x[1], lam, c.direction)))
      {
        const double xe[3] = {p, x[1], lam};
        reverse_full(xe, reverse_eval);
      }
      ev = &reverse_eval.e;
    } else if (reusable && with_inputs_at.is(p, x[1], lam, c.direction)) {
      ev = &with_inputs;
    } else {
      detail::residual_jacobian<true>(c, h, p, x[1], lam, t.p, tau_s, K, G2, rho_new, h.tau_n, fresh, &o);
    }
    const detail::LocalEval& e = *ev;
    // The chain rule through y(d_eps) in closed form. The trial tangent is
    // A = K 1 1^T + 2G P_dev + v 1^T (v: the moduli's dependence on rho_new), so every dy/d_eps
    // and the tangent's rows are combinations of 1^T, s^T and d^T, d = P_dev m - c s the
    // fabric's part across the trial direction (reverse loading). Row vectors are kept as their
    // three coefficients (the 6x6 products of the matrix form were a quarter of the tangent).
    struct Row {
      double i = 0, s = 0, d = 0;  // coefficients of 1^T, s^T, d^T
      Row operator+(const Row& o) const { return {i + o.i, s + o.s, d + o.d}; }
      Row operator*(double a) const { return {a * i, a * s, a * d}; }
    };
    const double G2a = t.mod.G2_GPa, drho = -t.rho_new;
    const Vector6 v = t.dev_de * (t.mod.dG2_drho_new * drho);  // + tr dK/drho drho 1, kept as v_i
    const double v_i = t.tr * t.mod.dK_drho_new * drho;
    const double one_v = 3.0 * v_i;  // 1 . v (dev_de is deviatoric)
    Row dc;  // dc/d_eps = (m - c s)^T A / tau_tr; (m - c s) . 1 = tr m
    if (!t.isotropic && (rs.dh_dc != 0.0 || h_of_p)) {
      const Vector6 mc = old.fabric - rs.c * t.s_hat;
      const double mc_v = mc.dot(v) + v_i * (mc[0] + mc[1] + mc[2]);
      dc = Row{mc_v + t.mod.K_GPa * (mc[0] + mc[1] + mc[2]), 0.0, G2a} * (1.0 / t.tau);
    }
    Row Y[6];
    Y[0] = Row{-(t.mod.K_GPa + one_v / 3.0), 0, 0};
    Y[2] = Row{-t.rho_new * t.mod.dK_drho_new, 0, 0};
    Y[4] = Row{-t.rho_new, 0, 0};
    Row dh;  // dh/d_eps through c, where h is fixed over the return (not h_of_p)
    if (h_of_p) {
      Y[1] = Row{t.s_hat.dot(v), G2a, 0};
      Y[3] = Row{-t.rho_new * t.mod.dG2_drho_new, 0, 0};
      Y[5] = dc;
    } else {
      dh = dc * rs.dh_dc;
      if (!t.isotropic) Y[1] = Row{t.s_hat.dot(v) / hs, G2a / hs, 0} + dh * (-tau_s / hs);
      Y[3] = Row{-t.rho_new * t.mod.dG2_drho_new / (hs * hs), 0, 0} + dh * (-2.0 * G2 / hs);
      Y[5] = dh * (-h.tau_n / hs);  // tau_n = tau_old / h
    }
    // dx/d_eps = -R_x^{-1} (R_y dy/d_eps): R_y Y first (three Rows), then the 3x3 solve on its
    // three coefficient columns (R_x^{-1} R_y in full, 3x6, then times Y cost twice the products).
    // Where tau is not an unknown (isotropic) R1 reads tau = 0: J's row 1 is e_1, B's is 0.
    Eigen::Matrix3d J, rhs;  // rhs columns: the 1, s and d coefficients of R_y Y's rows
    for (int i = 0; i < 3; ++i) {
      const bool tau_fixed = t.isotropic && i == 1;
      for (int j = 0; j < 3; ++j) J(i, j) = tau_fixed ? (j == 1 ? 1.0 : 0.0) : e.J[i][j];
      Row BY;
      if (!tau_fixed)
        for (int k = 0; k < 6; ++k) BY = BY + Y[k] * e.B[i][k];
      rhs.row(i) << BY.i, BY.s, BY.d;
    }
    const Eigen::Matrix3d X = solve3(J, rhs);  // -J^-1 rhs
    const Row dp{X(0, 0), X(0, 1), X(0, 2)}, dtau_s{X(1, 0), X(1, 1), X(1, 2)}, dlam{X(2, 0), X(2, 1), X(2, 2)};
    Row dh_y;
    if (h_of_p)
      for (int k = 0; k < 6; ++k) dh_y = dh_y + Y[k] * reverse_eval.h_y[k];
    const Vector6 fabric_across = deviator(old.fabric) - rs.c * t.s_hat;  // d of the rows
    if (res.has_root) {
      // the root's own linearisation: a ReturnStart's prediction for a nearby increment
      // (x[1] is the return's scaled tau, whose row dtau_s is)
      const Row rows[3] = {dp, dtau_s, dlam};
      for (int i = 0; i < 3; ++i) {
        Vector6 g = rows[i].i * I1() + rows[i].s * t.s_hat;
        if (rows[i].d != 0.0) g.noalias() += rows[i].d * fabric_across;
        for (int j = 0; j < 6; ++j) res.root_sensitivity[i][j] = g[j];
      }
      // lambda's row where lambda is clamped at 0 (a root at x[2] < 0 by rounding) is 0
      if (x[2] < 0.0)
        for (int j = 0; j < 6; ++j) res.root_sensitivity[2][j] = 0.0;
      res.has_root_sensitivity = true;
    }
    const Row dtau = h_of_p ? dtau_s * h_end + (dp * reverse_eval.h_p + dtau_s * reverse_eval.h_t + dh_y) * x[1]
                            : dtau_s * hs + dh * x[1];
    // D = -1 dp + s dtau + (tau / tau_tr) (P_dev - s s^T) A
    //   = G2_dir I + alpha 1^T + beta s^T + gamma d^T, assembled by columns (1 has only three
    //     nonzero entries in Mandel form) instead of as five 6x6 outer products
    double G2_dir = 0.0;  // coefficient of (P_dev - s s^T) A's 2G part
    Vector6 alpha = -dp.i * I1() + dtau.i * t.s_hat;  // (P_dev v = v: v is deviatoric)
    if (t.isotropic) {
      // tau = ratio tau_tr near the axis with ratio = d tau / d tau_tr, evaluated with tau free:
      // D = -1 dp + ratio P_dev A
      Eigen::Matrix3d J_free;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) J_free(i, j) = e.J[i][j];
      const double ratio =
          -Eigen::PartialPivLU<Eigen::Matrix3d>(J_free).solve(Eigen::Vector3d(e.B[0][1], e.B[1][1], e.B[2][1]))[1];
      G2_dir = ratio * G2a;
      alpha.noalias() += ratio * v;
    } else {
      const double r = tau / t.tau;
      G2_dir = r * G2a;
      alpha.noalias() += r * (v - t.s_hat * t.s_hat.dot(v));
    }
    alpha -= (G2_dir / 3.0) * I1();
    Matrix6& T = *D;
    if (t.isotropic) {
      T.setZero();
    } else {
      const Vector6 beta = -dp.s * I1() + (dtau.s - G2_dir) * t.s_hat;
      if (dp.d != 0.0 || dtau.d != 0.0) {  // reverse loading only
        const Vector6 gamma = -dp.d * I1() + dtau.d * t.s_hat;
        for (int j = 0; j < 6; ++j) T.col(j) = beta * t.s_hat[j] + gamma * fabric_across[j];
      } else {
        for (int j = 0; j < 6; ++j) T.col(j) = beta * t.s_hat[j];
      }
    }
    for (int j = 0; j < 3; ++j) T.col(j) += alpha;
    for (int j = 0; j < 6; ++j) T(j, j) += G2_dir;
  }
  return res;
}

}  // namespace nanopress::constitutive
