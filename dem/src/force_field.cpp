#include "nanopress/dem/force_field.hpp"

#include <cmath>

#include "nanopress/dem/deterministic_sum.hpp"

namespace nanopress::dem {

namespace {

inline double dot(const double* a, const double* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

/// Removes the normal part of v and restores its length: the history vector follows the
/// rotation of the tangent plane instead of shrinking. The length factor is
/// 1/sqrt(1 - e), e = (v.n)^2/|v|^2; between two evaluations e is tiny, and the series
/// 1 + e/2 + 3e^2/8 is exact to 1e-16 for e < 1e-6 (error 5e^3/16) and saves a square root.
inline void rotate_into_plane(double* v, const double* n) {
  const double len2 = dot(v, v);
  if (len2 == 0.0) return;
  const double vn = dot(v, n);
  const double e = vn * vn / len2;
  const double scale = e < 1e-6 ? 1.0 + e * (0.5 + 0.375 * e) : (e < 1.0 ? 1.0 / std::sqrt(1.0 - e) : 0.0);
  for (int a = 0; a < 3; ++a) v[a] = (v[a] - vn * n[a]) * scale;
}

/// Caps |k v| at `limit`, keeping only the elastic part of v (sliding discards the rest). The
/// comparison is on squares, so a contact that does not slide costs no square root.
inline void cap_spring(double* v, double k, double limit) {
  const double f2 = k * k * dot(v, v);
  if (f2 > limit * limit) {
    const double f = std::sqrt(f2);
    const double scale = limit > 0.0 ? limit / f : 0.0;
    for (int a = 0; a < 3; ++a) v[a] *= scale;
  }
}

}  // namespace

ForceField::ForceField(const Material& m) : material_(m), attraction_(m), bond_(m) {}

double ForceField::max_stiffness(double h) const {
  const double kn = laws::elastic_stiffness(bond_.elastic, h);
  const double kt = material_.tangential ? laws::tangential_stiffness(material_, laws::contact_radius(h, material_.diameter)) : 0.0;
  return std::max(kn, kt);
}

void ForceField::diagonal_stiffness(const Particles& p, const PeriodicCell& cell, const NeighborList& list,
                                    std::vector<double>& k_translation, std::vector<double>& k_rotation) const {
  const std::size_t n = p.size();
  k_translation.assign(n, 0.0);
  k_rotation.assign(n, 0.0);
  const Material& mat = material_;
  const double d = mat.diameter, R = 0.5 * d, d2 = d * d;
  const double L[3] = {cell.length[0], cell.length[1], cell.length[2]};
  // Serial: a few percent of one relaxation iteration, done once per relaxation.
  for (std::size_t e = 0; e < list.size(); ++e) {
    const int i = list.first[e], j = list.second[e];
    double r_vec[3] = {p.sx[i] - p.sx[j], p.sy[i] - p.sy[j], p.sz[i] - p.sz[j]};
    for (int a = 0; a < 3; ++a) r_vec[a] = (r_vec[a] - std::nearbyint(r_vec[a])) * L[a];
    const double r2 = dot(r_vec, r_vec);
    if (r2 >= d2) continue;
    const ContactHistory& hist = list.history[e];
    const double h = d - std::sqrt(r2);
    // a stretched bond answers with the slope of its unloading line, set by r_min
    const double h_eff = hist.is_touching() ? std::max(h, d - hist.r_min) : h;
    const double a_c = laws::contact_radius(h_eff, d);
    double kn = laws::elastic_stiffness(bond_.elastic, h_eff);
    if (hist.is_bonded() && bond_.unloading != BondUnloading::hertz_slope)
      kn = std::max(kn, laws::elastic_force(bond_.elastic, h_eff) / bond_.bond_compression);
    const double kt = mat.tangential ? laws::tangential_stiffness(mat, a_c) : 0.0;
    const double kr = (mat.rolling ? laws::rolling_stiffness(mat, a_c) : 0.0) +
                      (mat.twisting ? laws::twisting_stiffness(mat, a_c) : 0.0);
    const double kt_sum = kn + kt, kr_sum = kt * R * R + kr;
    k_translation[std::size_t(i)] += kt_sum;
    k_translation[std::size_t(j)] += kt_sum;
    k_rotation[std::size_t(i)] += kr_sum;
    k_rotation[std::size_t(j)] += kr_sum;
  }
}

EvaluationSummary ForceField::evaluate(Particles& p, const PeriodicCell& cell, NeighborList& list) {
  pair_forces_.resize(list.size());
  const Material& mat = material_;
  const double d = mat.diameter, inv_d = 1.0 / d;
  const double rc2 = attraction_.cutoff() * attraction_.cutoff();
  const double L[3] = {cell.length[0], cell.length[1], cell.length[2]};
  const double inv_volume = 1.0 / cell.volume();

  // Chunks of particles (rows), not of entries: the summation order of the stress then does not
  // depend on which non-interacting pairs the list happens to hold, so a resumed run (whose list
  // was built at another moment) reproduces the uninterrupted one bit for bit.
  const std::size_t n_particles = p.size();
  EvaluationSummary summary = chunked_reduce<EvaluationSummary>(n_particles, [&](std::size_t row_first,
                                                                                 std::size_t row_last,
                                                                                 EvaluationSummary& acc) {
    const std::size_t begin = std::size_t(list.row_begin[row_first]), end = std::size_t(list.row_begin[row_last]);
    for (std::size_t e = begin; e < end; ++e) {
      const int i = list.first[e], j = list.second[e];
      ContactHistory& hist = list.history[e];
      PairForce& out = pair_forces_[e];
      double r_vec[3] = {p.sx[i] - p.sx[j], p.sy[i] - p.sy[j], p.sz[i] - p.sz[j]};
      for (int a = 0; a < 3; ++a) r_vec[a] = (r_vec[a] - std::nearbyint(r_vec[a])) * L[a];
      const double r2 = dot(r_vec, r_vec);
      if (r2 >= rc2 || r2 == 0.0) {
        if (hist.flags) hist.reset();
        out = PairForce{};
        continue;
      }
      const double r = std::sqrt(r2);
      const double inv_r = 1.0 / r;
      const double n[3] = {r_vec[0] * inv_r, r_vec[1] * inv_r, r_vec[2] * inv_r};
      const double f_a = attraction_(r);

      if (r >= d) {  // apart: attraction only, and any contact (or bond) has ended
        if (hist.flags) hist.reset();
        out = PairForce{};
        for (int a = 0; a < 3; ++a) out.force[a] = -f_a * n[a];
      } else {
        if (!hist.is_touching()) {
          hist.reset();
          hist.flags = ContactHistory::touching;
          hist.r_min = r;
          for (int a = 0; a < 3; ++a) hist.r_prev[a] = r_vec[a];
        }
        const double h = d - r;
        const double x = h * inv_d, sqrt_x = std::sqrt(x);
        laws::NormalMemory mem{hist.r_min, hist.is_bonded()};
        const double f_e = laws::normal_elastic_force(bond_, r, mem, x, sqrt_x);
        hist.r_min = mem.r_min;
        if (mem.bonded) hist.flags |= ContactHistory::bonded;
        const bool bonded = mem.bonded;
        const double a_c = 0.5 * d * sqrt_x;  // contact radius sqrt(h d_g)/2

        double f_t[3] = {0.0, 0.0, 0.0};
        double moment[3] = {0.0, 0.0, 0.0};
        const double dphi_i[3] = {p.dphix[i], p.dphiy[i], p.dphiz[i]};
        const double dphi_j[3] = {p.dphix[j], p.dphiy[j], p.dphiz[j]};
        if (mat.tangential) {
          // relative displacement of the contact point: pair-vector change minus the surface
          // motion from both spheres' rotations, arms r/2 each
          const double sum_phi[3] = {dphi_i[0] + dphi_j[0], dphi_i[1] + dphi_j[1], dphi_i[2] + dphi_j[2]};
          const double half_r = 0.5 * r;
          double du[3] = {r_vec[0] - hist.r_prev[0] - half_r * (sum_phi[1] * n[2] - sum_phi[2] * n[1]),
                          r_vec[1] - hist.r_prev[1] - half_r * (sum_phi[2] * n[0] - sum_phi[0] * n[2]),
                          r_vec[2] - hist.r_prev[2] - half_r * (sum_phi[0] * n[1] - sum_phi[1] * n[0])};
          const double dun = dot(du, n);
          rotate_into_plane(hist.slide, n);
          for (int a = 0; a < 3; ++a) hist.slide[a] += du[a] - dun * n[a];
          const double k_t = laws::tangential_stiffness(mat, a_c);
          cap_spring(hist.slide, k_t, laws::tangential_limit(mat, a_c, f_e, bonded));
          for (int a = 0; a < 3; ++a) f_t[a] = -k_t * hist.slide[a];
        }
        const double rel_phi[3] = {dphi_i[0] - dphi_j[0], dphi_i[1] - dphi_j[1], dphi_i[2] - dphi_j[2]};
        const double rel_n = dot(rel_phi, n);
        if (mat.twisting) {
          hist.twist += rel_n;
          const double k_p = laws::twisting_stiffness(mat, a_c);
          const double limit = laws::twisting_limit(mat, a_c, f_e, bonded);
          if (k_p * std::fabs(hist.twist) > limit) hist.twist = std::copysign(limit / k_p, hist.twist);
          for (int a = 0; a < 3; ++a) moment[a] -= k_p * hist.twist * n[a];
        }
        if (mat.rolling) {
          rotate_into_plane(hist.roll, n);
          for (int a = 0; a < 3; ++a) hist.roll[a] += rel_phi[a] - rel_n * n[a];
          const double k_r = laws::rolling_stiffness(mat, a_c);
          cap_spring(hist.roll, k_r, laws::rolling_limit(a_c, f_e));
          for (int a = 0; a < 3; ++a) moment[a] -= k_r * hist.roll[a];
        }
        for (int a = 0; a < 3; ++a) hist.r_prev[a] = r_vec[a];

        const double f_n = f_e - f_a;
        const double half_r = 0.5 * r;
        for (int a = 0; a < 3; ++a) out.force[a] = f_n * n[a] + f_t[a];
        // torque of f_t about each centre: arm -r/2 n for i, +r/2 n for j (with -f_t) -> equal
        out.torque_common[0] = -half_r * (n[1] * f_t[2] - n[2] * f_t[1]);
        out.torque_common[1] = -half_r * (n[2] * f_t[0] - n[0] * f_t[2]);
        out.torque_common[2] = -half_r * (n[0] * f_t[1] - n[1] * f_t[0]);
        for (int a = 0; a < 3; ++a) out.moment[a] = moment[a];

        ++acc.contacts;
        if (bonded) ++acc.bonded;
        acc.elastic_force_sum += f_e;
        acc.max_overlap = std::max(acc.max_overlap, h);
      }
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) acc.stress[3 * a + b] -= out.force[a] * r_vec[b] * inv_volume;
    }
  });

  // Gather in a fixed order: first the entries where the particle is second (sorted by partner),
  // then its own row (sorted by partner).
#pragma omp parallel for schedule(static)
  for (std::size_t k = 0; k < n_particles; ++k) {
    double f[3] = {0, 0, 0}, t[3] = {0, 0, 0};
    for (int q = list.as_second_begin[k]; q < list.as_second_begin[k + 1]; ++q) {
      const PairForce& pf = pair_forces_[list.as_second_entry[q]];
      for (int a = 0; a < 3; ++a) {
        f[a] -= pf.force[a];
        t[a] += pf.torque_common[a] - pf.moment[a];
      }
    }
    for (int e = list.row_begin[k]; e < list.row_begin[k + 1]; ++e) {
      const PairForce& pf = pair_forces_[e];
      for (int a = 0; a < 3; ++a) {
        f[a] += pf.force[a];
        t[a] += pf.torque_common[a] + pf.moment[a];
      }
    }
    p.fx[k] = f[0]; p.fy[k] = f[1]; p.fz[k] = f[2];
    p.tx[k] = t[0]; p.ty[k] = t[1]; p.tz[k] = t[2];
    p.dphix[k] = p.dphiy[k] = p.dphiz[k] = 0.0;
  }
  return summary;
}

}  // namespace nanopress::dem
