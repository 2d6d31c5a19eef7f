#include "nanopress/constitutive/material.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "local_problem.hpp"
#include "nanopress/constitutive/elasticity.hpp"

namespace nanopress::constitutive {

namespace {

using detail::History;

const Vector6& I1() {
  static const Vector6 v = mandel_identity();
  return v;
}
const Matrix6& Pdev() {
  static const Matrix6 P = Matrix6::Identity() - I1() * I1().transpose() / 3.0;
  return P;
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
  Matrix6 A = t.mod.K_GPa * I1() * I1().transpose() + t.mod.G2_GPa * Pdev();
  A.noalias() += (t.tr * I1() * (t.mod.dK_drho_new * drho) + t.dev_de * (t.mod.dG2_drho_new * drho)) *
                 I1().transpose();
  return A;
}

}  // namespace

NanopowderMaterial::NanopowderMaterial(const ModelParameters& parameters, UpdateOptions options)
    : params_(parameters), surface_(parameters), options_(options) {
  params_.validate();
}

double NanopowderMaterial::yield_function(const MaterialState& s) const {
  return surface_.f(pressure(s.stress), tau_norm(s.stress), s.density_plast);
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

UpdateResult NanopowderMaterial::update(const MaterialState& old, const Eigen::Matrix3d& de, MaterialState& updated,
                                        Matrix6* tangent) const {
  return update(old, to_mandel(0.5 * (de + de.transpose())), updated, tangent);
}

UpdateResult NanopowderMaterial::update(const MaterialState& old, const Vector6& de, MaterialState& updated,
                                        Matrix6* tangent) const {
  if (!de.allFinite()) {
    UpdateResult r;
    r.success = false;
    r.reason = "non-finite strain increment";
    return r;
  }
  UpdateResult r = single_step(old, de, updated, tangent);
  if (r.success) return r;
  int iterations = r.iterations;
  // Sub-stepping: the same increment in n equal parts, n = 2, 4, ...
  for (int n = 2; n <= options_.max_substeps; n *= 2) {
    MaterialState s = old, next;
    UpdateResult total;
    total.substeps = n;
    total.tangent_approximate = tangent != nullptr;
    bool ok = true;
    for (int k = 0; k < n && ok; ++k) {
      const UpdateResult sub = single_step(s, de / double(n), next, k == n - 1 ? tangent : nullptr);
      iterations += sub.iterations;
      ok = sub.success;
      if (!ok) {
        total.reason = sub.reason;
        break;
      }
      total.plastic |= sub.plastic;
      total.tension_cutoff |= sub.tension_cutoff;
      total.extrapolated |= sub.extrapolated;
      total.lambda += sub.lambda;
      if (sub.plastic) {
        total.omega = sub.omega;
        total.yield_value = sub.yield_value;
      }
      s = next;
    }
    total.iterations = iterations;
    if (ok) {
      updated = s;
      return total;
    }
    r.reason = total.reason;
  }
  r.iterations = iterations;
  r.substeps = options_.max_substeps;
  return r;
}

UpdateResult NanopowderMaterial::single_step(const MaterialState& old, const Vector6& de, MaterialState& out,
                                             Matrix6* D) const {
  UpdateResult res;
  Trial t;
  t.tr = de[0] + de[1] + de[2];
  t.rho_new = old.density * std::exp(-t.tr);
  t.mod = increment_moduli(params_.elastic, old.density, t.rho_new);
  t.dev_de = deviator(de);
  const Vector6 s_old = to_mandel(old.stress);
  t.stress = s_old + (t.mod.K_GPa * t.tr) * I1() + t.mod.G2_GPa * t.dev_de;
  t.p = pressure(t.stress);
  const Vector6 dev_tr = deviator(t.stress);
  t.tau = dev_tr.norm();

  const double rp_n = old.density_plast;
  const YieldPoint y0 = surface_.at(rp_n);
  t.isotropic = t.tau <= 1e-14 * std::max(y0.p_a, std::fabs(t.p));
  t.s_hat = t.isotropic ? Vector6::Zero() : Vector6(dev_tr / t.tau);
  res.extrapolated = !surface_.in_valid_range(rp_n);

  const double f_tr = surface_.f(t.p, t.tau, rp_n);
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
  };

  // Tension cut-off: p held at p_cut of the current rho_plast (perfectly plastic, purely
  // volumetric opening that does not change rho_plast); tau elastic, or on Eq. (14) at p_cut.
  auto tension = [&]() {
    res.tension_cutoff = true;
    res.plastic = false;
    const double tau_max = surface_.tau_on_surface(y0.p_cut, rp_n);
    const bool corner = t.tau > tau_max;
    const double tau = corner ? tau_max : t.tau;
    finish(y0.p_cut, tau, rp_n);
    if (D) {
      const Matrix6 A = trial_tangent(t);
      if (!corner) *D = Pdev() * A;
      else if (t.isotropic) D->setZero();
      else *D = (tau / t.tau) * (Pdev() - t.s_hat * t.s_hat.transpose()) * A;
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
  detail::Context c;
  c.apex = &surface_.apex();
  c.tau1 = params_.yield.tau1;
  c.tau2 = params_.yield.tau2;
  c.rho_min = params_.yield.rho_plast_min;
  c.rho_max = params_.yield.rho_plast_max;
  c.set_flow(params_.flow);
  c.scale = std::max(y0.p_a, std::fabs(t.p));
  History h{pressure(s_old), tau_norm(s_old), rp_n, old.path_dp, old.path_dtau};
  if (t.isotropic) h.tau_n = 0.0;  // no deviator direction to measure a tau increment along
  const double K = t.mod.K_GPa, G2 = t.mod.G2_GPa, rho_new = t.rho_new;

  using D3 = Dual<3>;
  double x[3];
  detail::LocalOut<D3> o;
  const double tol = options_.tolerance;
  auto eval3 = [&](const double* xv) {
    return detail::residual<D3>(c, h, D3::variable(xv[0], 0), D3::variable(xv[1], 1), D3::variable(xv[2], 2),
                                D3(t.p), D3(t.tau), D3(K), D3(G2), D3(rho_new));
  };
  auto merit = [](const detail::LocalOut<D3>& r) {
    return r.R[0].v * r.R[0].v + r.R[1].v * r.R[1].v + r.R[2].v * r.R[2].v;
  };
  auto admissible = [&](const detail::LocalOut<D3>& r) {
    return std::isfinite(r.R[0].v) && std::isfinite(r.R[1].v) && std::isfinite(r.R[2].v) && r.rho_plast.v > 0.0 &&
           r.rho_plast.v < 2.0;
  };
  auto newton = [&]() {
    x[0] = t.p;
    x[1] = t.isotropic ? 0.0 : t.tau;
    x[2] = 0.0;
    o = eval3(x);
    double phi = merit(o);
    for (int it = 0; it < options_.max_iterations; ++it) {
      if (std::fabs(o.R[0].v) < tol && std::fabs(o.R[1].v) < tol && std::fabs(o.R[2].v) < tol)
        return x[2] >= -1e-14;
      ++res.iterations;
      Eigen::Matrix3d J;
      Eigen::Vector3d R;
      for (int i = 0; i < 3; ++i) {
        R[i] = o.R[i].v;
        for (int j = 0; j < 3; ++j) J(i, j) = o.R[i].d[j];
      }
      if (t.isotropic) {  // tau is not an unknown: R1 reads tau = 0
        J.row(1).setZero();
        J(1, 1) = 1.0;
        R[1] = 0.0;
      }
      const Eigen::Vector3d dx = Eigen::PartialPivLU<Eigen::Matrix3d>(J).solve(-R);
      if (!dx.allFinite()) return false;
      double alpha = 1.0;
      bool accepted = false;
      for (int ls = 0; ls < 30; ++ls, alpha *= 0.5) {
        const double xt[3] = {x[0] + alpha * dx[0], x[1] + alpha * dx[1], x[2] + alpha * dx[2]};
        const detail::LocalOut<D3> ot = eval3(xt);
        if (!admissible(ot)) continue;
        const double phit = merit(ot);
        if (phit <= (1.0 - 1e-4 * alpha) * phi) {
          std::copy(xt, xt + 3, x);
          o = ot;
          phi = phit;
          accepted = true;
          break;
        }
      }
      if (!accepted) return false;
    }
    return false;
  };
  bool converged = newton();
  if (!converged) {
    c.implicit_direction = false;
    res.lagged_direction = true;
    converged = newton();
  }
  if (!converged) {
    res.success = false;
    res.reason = "return mapping did not converge";
    return res;
  }
  const double lam = std::max(x[2], 0.0);
  double p = x[0], tau = t.isotropic ? 0.0 : x[1];
  if (tau < 0.0) {
    if (tau < -1e-10 * c.scale) {
      res.success = false;
      res.reason = "return crossed the hydrostatic axis";
      return res;
    }
    tau = 0.0;
  }
  const double rp = o.rho_plast.v;
  const YieldPoint y1 = surface_.at(rp);
  if (p < y1.p_cut) return tension();

  res.plastic = true;
  res.lambda = lam;
  res.omega = o.omega.v;
  res.yield_value = o.R[2].v;
  res.extrapolated = res.extrapolated || !surface_.in_valid_range(rp);
  finish(p, tau, rp);
  {
    const double dp = p - h.p_n, dtau = tau - h.tau_n, len = std::hypot(dp, dtau);
    if (len > 1e-12 * c.scale) {
      out.path_dp = dp / len;
      out.path_dtau = dtau / len;
    }
  }

  if (D) {
    // Consistent tangent: dx/dy = -R_x^{-1} R_y from one evaluation on 8-slot duals.
    using D8 = Dual<8>;
    const detail::LocalOut<D8> o8 = detail::residual<D8>(
        c, h, D8::variable(p, 0), D8::variable(x[1], 1), D8::variable(lam, 2), D8::variable(t.p, 3),
        D8::variable(t.tau, 4), D8::variable(K, 5), D8::variable(G2, 6), D8::variable(rho_new, 7));
    Eigen::Matrix3d J;
    Eigen::Matrix<double, 3, 5> B;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) J(i, j) = o8.R[i].d[j];
      for (int j = 0; j < 5; ++j) B(i, j) = o8.R[i].d[3 + j];
    }
    if (t.isotropic) {
      J.row(1).setZero();
      J(1, 1) = 1.0;
      B.row(1).setZero();
    }
    const Eigen::Matrix<double, 3, 5> dxdy = -Eigen::PartialPivLU<Eigen::Matrix3d>(J).solve(B);
    const Matrix6 A = trial_tangent(t);
    Eigen::Matrix<double, 5, 6> Y;
    Y.row(0) = -(I1().transpose() * A) / 3.0;
    Y.row(1) = t.isotropic ? Eigen::Matrix<double, 1, 6>::Zero() : Eigen::Matrix<double, 1, 6>(t.s_hat.transpose() * A);
    Y.row(2) = (-t.rho_new * t.mod.dK_drho_new) * I1().transpose();
    Y.row(3) = (-t.rho_new * t.mod.dG2_drho_new) * I1().transpose();
    Y.row(4) = -t.rho_new * I1().transpose();
    const Eigen::Matrix<double, 1, 6> dp = dxdy.row(0) * Y, dtau = dxdy.row(1) * Y;
    if (t.isotropic) {
      // tau = r tau_tr near the axis with r = d tau / d tau_tr, evaluated with tau free
      Eigen::Matrix3d Jf;
      Eigen::Vector3d Bf;
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) Jf(i, j) = o8.R[i].d[j];
        Bf[i] = o8.R[i].d[4];
      }
      const double ratio = -Eigen::PartialPivLU<Eigen::Matrix3d>(Jf).solve(Bf)[1];
      *D = -I1() * dp + ratio * Pdev() * A;
    } else {
      *D = -I1() * dp + t.s_hat * dtau + (tau / t.tau) * (Pdev() - t.s_hat * t.s_hat.transpose()) * A;
    }
  }
  return res;
}

}  // namespace nanopress::constitutive
