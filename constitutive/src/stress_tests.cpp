#include "nanopress/constitutive/stress_tests.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <random>

namespace nanopress::constitutive {

namespace {

Vector6 diag(double a, double b, double c) {
  Vector6 v = Vector6::Zero();
  v << a, b, c, 0, 0, 0;
  return v;
}

Eigen::Matrix3d rotation(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Quaterniond q(g(rng), g(rng), g(rng), g(rng));
  q.normalize();
  return q.toRotationMatrix();
}

/// A state seen in rotated axes: the stress and the fabric (a deviatoric tensor in Mandel form)
/// turn together. Rotating the stress alone left a reverse-loading state outside its own
/// surface (the fabric no longer along the deviator that made it).
void rotate(MaterialState& s, const Eigen::Matrix3d& Q) {
  s.stress = Q * s.stress * Q.transpose();
  const Eigen::Matrix3d m = from_mandel(s.fabric);
  s.fabric = to_mandel(Eigen::Matrix3d(Q * m * Q.transpose()));
}

Vector6 random_direction(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Vector6 v;
  for (int i = 0; i < 6; ++i) v[i] = g(rng);
  return v / v.norm();
}

}  // namespace

MaterialState random_loaded_state(const NanopowderMaterial& mat, std::uint64_t seed, double pz_max,
                                  double unload_fraction) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double kx = -0.3 + 1.3 * u(rng), ky = -0.3 + 1.3 * u(rng);
  MaterialState s = mat.initial_state(0.32), next;
  const Vector6 de = diag(kx, ky, 1.0) * -0.002;
  for (int k = 0; k < 4000 && -s.stress(2, 2) < pz_max; ++k) {
    if (!mat.update(s, de, next, nullptr).success) break;
    s = next;
  }
  const double target = -s.stress(2, 2) * (1.0 - unload_fraction);
  for (int k = 0; k < 4000 && -s.stress(2, 2) > target; ++k) {
    if (!mat.update(s, Vector6(-de * 0.05), next, nullptr).success) break;
    s = next;
  }
  return s;
}

FuzzReport run_fuzz(const NanopowderMaterial& mat, const FuzzSettings& fs) {
  std::mt19937_64 rng(fs.seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<MaterialState> pool;
  for (int k = 0; k < fs.states; ++k) {
    const double pz = std::exp(std::log(0.005) + u(rng) * std::log(4.0 / 0.005));
    const double unload = u(rng) < 0.3 ? 0.9 * u(rng) : 0.0;
    MaterialState s = random_loaded_state(mat, rng(), pz, unload);
    const Eigen::Matrix3d Q = rotation(rng);
    rotate(s, Q);
    pool.push_back(s);
  }
  FuzzReport r;
  long iterations = 0;
  std::mt19937_64 start_rng(fs.seed + 1);  // its own stream: the increments drawn are those without it
  const double lmin = std::log(fs.min_strain), lmax = std::log(fs.max_strain);
  Matrix6 D;
  for (long k = 0; k < fs.increments; ++k) {
    const std::size_t i = std::size_t(u(rng) * double(pool.size())) % pool.size();
    const MaterialState& s = pool[i];
    Vector6 dir = random_direction(rng);
    // half of the increments compress in every principal direction
    if (u(rng) < 0.5) {
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(from_mandel(dir));
      Eigen::Vector3d ev = -es.eigenvalues().cwiseAbs();
      dir = to_mandel(es.eigenvectors() * ev.asDiagonal() * es.eigenvectors().transpose());
      dir /= dir.norm();
    }
    const Vector6 de = std::exp(lmin + u(rng) * (lmax - lmin)) * dir;
    const Eigen::Vector3d principal = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(from_mandel(de)).eigenvalues();
    const bool compressive = principal.maxCoeff() <= 0.0;
    MaterialState n;
    const UpdateResult res = mat.update(s, de, n, fs.with_tangent ? &D : nullptr);
    ++r.increments;
    iterations += res.iterations;
    r.max_iterations = std::max(r.max_iterations, res.iterations);
    r.max_substeps = std::max(r.max_substeps, res.substeps);
    if (!res.success) {
      ++r.failed;
      if (r.failure_reasons.size() < 5) r.failure_reasons.push_back(res.reason);
      continue;
    }
    if (res.substeps > 1) ++r.substepped;
    if (res.lagged_direction) ++r.lagged_direction;
    if (!n.stress.allFinite() || !std::isfinite(n.density_plast) || (fs.with_tangent && !D.allFinite())) {
      ++r.non_finite;
      continue;
    }
    if (res.tension_cutoff) ++r.tension;
    else if (res.plastic) ++r.plastic;
    else ++r.elastic;
    // on the surface of the return (the fabric of the start of the step), never outside the
    // surface of the new fabric (material.hpp, yield_function)
    const double f = mat.yield_function(n), f_return = mat.yield_function(n, s);
    const bool on_return_surface = res.substeps == 1 || (n.fabric == s.fabric && n.tau_load == s.tau_load);
    if (res.plastic && res.substeps == 1) r.max_abs_f = std::max(r.max_abs_f, std::fabs(f_return));
    if ((res.plastic && on_return_surface && std::fabs(f_return) > fs.f_tolerance) || f > fs.f_tolerance)
      ++r.yield_violations;
    r.min_lambda = std::min(r.min_lambda, res.lambda);
    if (res.lambda < 0.0) ++r.negative_lambda;
    if (res.plastic && res.has_root && res.substeps == 1) {
      ReturnStart start;
      for (int c = 0; c < 3; ++c) start.root[c] = res.root[c] * (1.0 + 0.1 * (2.0 * u(start_rng) - 1.0));
      MaterialState m;
      Matrix6 Ds;  // with the tangent, as a finite-element iterate asks for it
      const UpdateResult again = mat.update(s, de, m, &Ds, &start);
      ++r.started;
      if (!again.success || !m.stress.allFinite() || !Ds.allFinite()) ++r.started_failed;
      else if ((again.plastic && again.substeps == 1 && std::fabs(mat.yield_function(m, s)) > fs.f_tolerance) ||
               mat.yield_function(m) > fs.f_tolerance || again.lambda < 0.0)
        ++r.started_violations;
      else if (mat.options().flow_direction == FlowDirection::secant &&
               (to_mandel(m.stress) - to_mandel(n.stress)).norm() > 1e-8 * std::max(1.0, to_mandel(n.stress).norm()))
        ++r.started_elsewhere;
    }
    if (compressive) {
      ++r.compressive_increments;
      if (n.density_plast < s.density_plast - 1e-14) ++r.rho_plast_decrease_in_compression;
    }
    // keep walking from some results: cycles, reversals, states deep in the table
    if (u(rng) < 0.3 && n.density > 0.25 && n.density < 0.85 && pressure(n.stress) < 8.0) pool[i] = n;
  }
  r.mean_iterations = double(iterations) / double(std::max(1L, r.increments));
  return r;
}

namespace {

MaterialState integrate(const NanopowderMaterial& mat, MaterialState s, const std::vector<double>& cuts) {
  // path: eps(t) for t in [0, 1]: uniaxial compression, then compression with shear
  auto eps = [](double t) {
    Vector6 e = Vector6::Zero();
    const double a = std::min(t, 0.5), b = std::max(t - 0.5, 0.0);
    e[2] = -0.02 * a - 0.01 * b;
    e[0] = 0.004 * b;
    e[5] = sqrt2 * 0.01 * b;
    return e;
  };
  MaterialState next;
  double t0 = 0.0;
  for (double t1 : cuts) {
    if (!mat.update(s, Vector6(eps(t1) - eps(t0)), next, nullptr).success) return MaterialState{};
    s = next;
    t0 = t1;
  }
  return s;
}

std::vector<double> equal_cuts(int n) {
  std::vector<double> c;
  for (int k = 1; k <= n; ++k) c.push_back(double(k) / n);
  // the kink of the path at t = 0.5 is a cut point for every even n
  return c;
}

}  // namespace

ConvergenceReport convergence_study(const NanopowderMaterial& mat, int max_steps, int reference_steps) {
  ConvergenceReport r;
  r.reference_steps = reference_steps;
  const MaterialState start = random_loaded_state(mat, 42, 0.5, 0.0);
  const Vector6 ref = to_mandel(integrate(mat, start, equal_cuts(reference_steps)).stress);
  for (int n = 2; n <= max_steps; n *= 2) {
    const Vector6 s = to_mandel(integrate(mat, start, equal_cuts(n)).stress);
    ConvergencePoint p;
    p.steps = n;
    p.strain_step = 0.0224 / n;  // |d eps| of the path (about 0.02 + 0.0108 over halves)
    p.error = (s - ref).norm() / ref.norm();
    r.points.push_back(p);
  }
  // order from the finest half of the points
  const std::size_t m = r.points.size(), from = m / 2;
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  int cnt = 0;
  for (std::size_t k = from; k < m; ++k) {
    const double x = std::log(r.points[k].strain_step), y = std::log(r.points[k].error);
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
    ++cnt;
  }
  r.order = (cnt * sxy - sx * sy) / (cnt * sxx - sx * sx);
  r.constant = r.points.back().error / r.points.back().strain_step;
  // same N, random unequal cuts (still cut at the kink)
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(0.5, 1.5);
  const int n = r.points.back().steps;
  std::vector<double> w(n);
  for (double& x : w) x = u(rng);
  std::vector<double> cuts;
  for (int half = 0; half < 2; ++half) {
    double sum = 0, acc = 0;
    for (int k = 0; k < n / 2; ++k) sum += w[half * n / 2 + k];
    for (int k = 0; k < n / 2; ++k) {
      acc += w[half * n / 2 + k];
      cuts.push_back(0.5 * half + 0.5 * acc / sum);
    }
  }
  cuts.back() = 1.0;
  const Vector6 a = to_mandel(integrate(mat, start, equal_cuts(n)).stress);
  const Vector6 b = to_mandel(integrate(mat, start, cuts).stress);
  r.cut_difference = (a - b).norm() / ref.norm();
  return r;
}

TangentCheck check_tangent(const NanopowderMaterial& mat, long samples, std::uint64_t seed, double tolerance) {
  TangentCheck c;
  c.tolerance = tolerance;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (long k = 0; k < samples; ++k) {
    const double pz = std::exp(std::log(0.01) + u(rng) * std::log(300.0));
    MaterialState s = random_loaded_state(mat, rng(), pz, u(rng) < 0.2 ? 0.5 * u(rng) : 0.0);
    const Eigen::Matrix3d Q = rotation(rng);
    rotate(s, Q);
    Vector6 de = random_direction(rng) * 1e-3;
    de.head<3>().array() -= 1.5e-3 * u(rng);
    Matrix6 D;
    MaterialState n;
    const UpdateResult r = mat.update(s, de, n, &D);
    ++c.samples;
    if (!r.success || r.substeps > 1) continue;
    // Central differences at h = 1e-7, then, where they miss, at 1e-8 and 1e-9: a state within h
    // of a kink of the response (a clamp of omega, the well-posedness cap, a change of root)
    // has one-sided quotients that differ by O(1), and no tangent matches their mean (measured:
    // calibrated model, implicit rule, 1 of 2000 samples missed at 1e-7 by 0.025, its one-sided
    // quotients 0.049 apart, and met at 1e-8 to 1.3e-10). A wrong tangent misses at every h.
    // Only a branch switch within the first h skips a sample; at the smaller h a sample is judged
    // by its best error (the flags may differ there without saving a sample that missed).
    double err = 0.0;
    bool changed = false, met = false;
    int refinements = 0;
    for (const double h : {1e-7, 1e-8, 1e-9}) {
      Matrix6 F;
      MaterialState a, b;
      bool switched = false;
      for (int j = 0; j < 6; ++j) {
        Vector6 e = Vector6::Zero();
        e[j] = h;
        const UpdateResult rp = mat.update(s, Vector6(de + e), a, nullptr);
        const UpdateResult rm = mat.update(s, Vector6(de - e), b, nullptr);
        // switching between the implicit and the lagged flow direction, or between one return and
        // sub-stepping, is a jump of the algorithm, not of the tangent: such samples are counted,
        // not checked (measured: session 21's calibrated model, secant rule, 1 of 2000 samples at
        // p = 0.010 GPa whose single return took 37 iterations while neighbours within 1e-9
        // failed it and sub-stepped in two, tau 1.3e-4 against 3.6e-4 GPa)
        switched |= rp.plastic != r.plastic || rm.plastic != r.plastic || rp.tension_cutoff != r.tension_cutoff ||
                    rm.tension_cutoff != r.tension_cutoff || rp.lagged_direction != r.lagged_direction ||
                    rm.lagged_direction != r.lagged_direction || rp.substeps != r.substeps ||
                    rm.substeps != r.substeps;
        F.col(j) = (to_mandel(a.stress) - to_mandel(b.stress)) / (2 * h);
      }
      if (switched && refinements == 0) {
        changed = true;
        break;
      }
      const double e_h = (D - F).norm() / D.norm();
      err = refinements == 0 ? e_h : std::min(err, e_h);
      if (e_h <= tolerance) {
        met = true;
        break;
      }
      ++refinements;
    }
    if (changed) {
      ++c.skipped_branch_change;
      continue;
    }
    ++c.checked;
    if (refinements > 0 && met) ++c.refined_h;
    c.max_relative_error = std::max(c.max_relative_error, err);
    if (!met) ++c.failed;
  }
  return c;
}

}  // namespace nanopress::constitutive
