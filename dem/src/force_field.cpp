#include "nanopress/dem/force_field.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>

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

namespace {

/// Entries per pre-pass block: the block's geometry (about 12 kB) stays in L1 between the passes.
constexpr std::size_t pair_block = 128;

/// Geometry of one block of list entries, structure of arrays (filled by the vectorised pre-pass).
struct PairBlock {
  alignas(64) double rx[pair_block], ry[pair_block], rz[pair_block];  ///< minimum-image x_i - x_j [nm]
  alignas(64) double r[pair_block], inv_r[pair_block];                 ///< |r_vec| and 1/|r_vec| (0 if r = 0)
  alignas(64) double fa[pair_block];      ///< attraction magnitude f_a(r) [nN]
  alignas(64) double x[pair_block];       ///< overlap h/d_g, clamped to >= 0
  alignas(64) double sqrt_x[pair_block];  ///< sqrt(x)
  alignas(64) double bulk[pair_block];    ///< series of the bulk term of (4) at x (valid for x <= 0.05)
  std::int32_t contact[pair_block];       ///< block offsets of touching pairs (0 < r < d_g), ascending
  std::int32_t apart[pair_block];         ///< block offsets of the others, ascending
};

}  // namespace

EvaluationSummary ForceField::evaluate(Particles& p, const PeriodicCell& cell, NeighborList& list,
                                      const GatheredChunk& after_gather) {
  const std::size_t m = list.size();
  pair_forces_.resize(m);
  const Material& mat = material_;
  const bool moments = mat.twisting || mat.rolling;
  if (moments) torque_i_.resize(m);
  else torque_i_.clear();
  const double inv_volume = 1.0 / cell.volume();
  // material constants of the stiffnesses (5)-(7): k = coefficient * a^k, no division per contact
  const double kt_coef = laws::tangential_stiffness(mat, 1.0);
  const double kp_coef = laws::twisting_stiffness(mat, 1.0);
  const double kr_coef = laws::rolling_stiffness(mat, 1.0);


  // Chunks of particles (rows), not of entries: the summation order of the stress then does not
  // depend on which non-interacting pairs the list happens to hold, so a resumed run (whose list
  // was built at another moment) reproduces the uninterrupted one bit for bit. Within a chunk the
  // entries go in blocks through three passes (geometry for all, apart pairs, contacts); each
  // entry's result does not depend on the blocking, and the stress is summed in entry order.
  const std::size_t n_particles = p.size();
  EvaluationSummary summary = chunked_reduce<EvaluationSummary>(n_particles, [&](std::size_t row_first,
                                                                                 std::size_t row_last,
                                                                                 EvaluationSummary& acc) {
    const std::size_t begin = std::size_t(list.row_begin[row_first]), end = std::size_t(list.row_begin[row_last]);
    // locals, not captured references, so that the pre-pass vectorises
    const double* __restrict sx = p.sx.data();
    const double* __restrict sy = p.sy.data();
    const double* __restrict sz = p.sz.data();
    const std::int32_t* __restrict first = list.first.data();
    const std::int32_t* __restrict second = list.second.data();
    ContactHistory* __restrict history = list.history.data();
    PairForce* __restrict pf = pair_forces_.data();
    std::array<double, 3>* __restrict ti = moments ? torque_i_.data() : nullptr;
    const double d = mat.diameter, inv_d = 1.0 / d;
    const double L0 = cell.length[0], L1 = cell.length[1], L2 = cell.length[2];
    const laws::Attraction attraction = attraction_;
    const bool adhesion = attraction.enabled();
    PairBlock blk;
    double stress[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};  // sum of force x r_vec, scaled by -1/V at the end
    std::size_t contacts = 0, bonded_contacts = 0;
    double elastic_sum = 0.0, max_overlap = acc.max_overlap;
    for (std::size_t b0 = begin; b0 < end; b0 += pair_block) {
      const int nb = int(std::min(pair_block, end - b0));

      // 1. geometry, attraction and the overlap terms of law (4) for every entry, vectorised
#pragma omp simd
      for (int k = 0; k < nb; ++k) {
        const std::size_t e = b0 + std::size_t(k);
        const int i = first[e], j = second[e];
        double dx = sx[i] - sx[j], dy = sy[i] - sy[j], dz = sz[i] - sz[j];
        dx = (dx - std::rint(dx)) * L0;  // rint = nearbyint in the default rounding mode
        dy = (dy - std::rint(dy)) * L1;
        dz = (dz - std::rint(dz)) * L2;
        const double r2 = dx * dx + dy * dy + dz * dz;
        const double r = std::sqrt(r2);
        blk.rx[k] = dx;
        blk.ry[k] = dy;
        blk.rz[k] = dz;
        blk.r[k] = r;
        blk.inv_r[k] = r2 > 0.0 ? 1.0 / r : 0.0;
        blk.fa[k] = adhesion ? attraction.select(r) : 0.0;
        const double x = r < d ? (d - r) * inv_d : 0.0;
        blk.x[k] = x;
        blk.sqrt_x[k] = std::sqrt(x);
        blk.bulk[k] = laws::bulk_series(std::min(x, laws::bulk_series_limit));
      }
      int n_contact = 0, n_apart = 0;
      for (int k = 0; k < nb; ++k) {  // branch-free split into contacts and the rest
        const bool touching = blk.r[k] < d && blk.inv_r[k] > 0.0;
        blk.contact[n_contact] = k;
        blk.apart[n_apart] = k;
        n_contact += touching;
        n_apart += !touching;
      }

      // 2. apart (or beyond the cutoff): attraction only, and any contact (or bond) has ended
      for (int q = 0; q < n_apart; ++q) {
        const int k = blk.apart[q];
        const std::size_t e = b0 + std::size_t(k);
        ContactHistory& hist = history[e];
        if (hist.flags) hist.reset();
        const double f = -blk.fa[k], inv_r = blk.inv_r[k];
        PairForce& out = pf[e];
        out.force[0] = f * (blk.rx[k] * inv_r);
        out.force[1] = f * (blk.ry[k] * inv_r);
        out.force[2] = f * (blk.rz[k] * inv_r);
        out.torque_j[0] = out.torque_j[1] = out.torque_j[2] = 0.0;
        if (moments) ti[e] = {0.0, 0.0, 0.0};
      }

      // 3. contacts
      for (int q = 0; q < n_contact; ++q) {
        const int k = blk.contact[q];
        const std::size_t e = b0 + std::size_t(k);
        const int i = first[e], j = second[e];
        ContactHistory& hist = history[e];
        const double r_vec[3] = {blk.rx[k], blk.ry[k], blk.rz[k]};
        const double r = blk.r[k], inv_r = blk.inv_r[k];
        const double n[3] = {r_vec[0] * inv_r, r_vec[1] * inv_r, r_vec[2] * inv_r};
        const double f_a = blk.fa[k];
        if (!hist.is_touching()) {
          hist.reset();
          hist.flags = ContactHistory::touching;
          hist.r_min = r;
          for (int a = 0; a < 3; ++a) hist.r_prev[a] = r_vec[a];
        }
        const double h = d - r;
        const double x = blk.x[k], sqrt_x = blk.sqrt_x[k];
        const double bulk = x > laws::bulk_series_limit ? laws::bulk_term(x) : blk.bulk[k];
        laws::NormalMemory mem{hist.r_min, hist.is_bonded()};
        const double f_e =
            laws::normal_elastic_force_fx(bond_, r, mem, laws::elastic_force_xb(bond_.elastic, x, sqrt_x, bulk));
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
          const double k_t = kt_coef * a_c;
          cap_spring(hist.slide, k_t, laws::tangential_limit(mat, a_c, f_e, bonded));
          for (int a = 0; a < 3; ++a) f_t[a] = -k_t * hist.slide[a];
        }
        if (moments) {
          const double rel_phi[3] = {dphi_i[0] - dphi_j[0], dphi_i[1] - dphi_j[1], dphi_i[2] - dphi_j[2]};
          const double rel_n = dot(rel_phi, n);
          const double a3 = a_c * a_c * a_c;
          if (mat.twisting) {
            hist.twist += rel_n;
            const double k_p = kp_coef * a3;
            const double limit = laws::twisting_limit(mat, a_c, f_e, bonded);
            if (k_p * std::fabs(hist.twist) > limit) hist.twist = std::copysign(limit / k_p, hist.twist);
            for (int a = 0; a < 3; ++a) moment[a] -= k_p * hist.twist * n[a];
          }
          if (mat.rolling) {
            rotate_into_plane(hist.roll, n);
            for (int a = 0; a < 3; ++a) hist.roll[a] += rel_phi[a] - rel_n * n[a];
            const double k_r = kr_coef * a3;
            cap_spring(hist.roll, k_r, laws::rolling_limit(a_c, f_e));
            for (int a = 0; a < 3; ++a) moment[a] -= k_r * hist.roll[a];
          }
        }
        for (int a = 0; a < 3; ++a) hist.r_prev[a] = r_vec[a];

        const double f_n = f_e - f_a;
        const double half_r = 0.5 * r;
        PairForce& out = pf[e];
        for (int a = 0; a < 3; ++a) out.force[a] = f_n * n[a] + f_t[a];
        // torque of f_t about each centre: arm -r/2 n for i, +r/2 n for j (with -f_t) -> equal
        const double tc[3] = {-half_r * (n[1] * f_t[2] - n[2] * f_t[1]), -half_r * (n[2] * f_t[0] - n[0] * f_t[2]),
                              -half_r * (n[0] * f_t[1] - n[1] * f_t[0])};
        for (int a = 0; a < 3; ++a) out.torque_j[a] = tc[a] - moment[a];
        if (moments) ti[e] = {tc[0] + moment[0], tc[1] + moment[1], tc[2] + moment[2]};

        ++contacts;
        if (bonded) ++bonded_contacts;
        elastic_sum += f_e;
        max_overlap = std::max(max_overlap, h);
      }

      // 4. Love formula in entry order
      for (int k = 0; k < nb; ++k) {
        const double* f = pf[b0 + std::size_t(k)].force;
        const double rv[3] = {blk.rx[k], blk.ry[k], blk.rz[k]};
        for (int a = 0; a < 3; ++a)
          for (int c = 0; c < 3; ++c) stress[3 * a + c] += f[a] * rv[c];
      }
    }
    for (int k = 0; k < 9; ++k) acc.stress[k] -= stress[k] * inv_volume;
    acc.contacts += contacts;
    acc.bonded += bonded_contacts;
    acc.elastic_force_sum += elastic_sum;
    acc.max_overlap = max_overlap;
  });

  // Gather in a fixed order: first the entries where the particle is second (sorted by partner),
  // then its own row (sorted by partner). By reduction chunks, statically: the same particles per
  // thread as the pair pass above, so each thread reads the pair forces it has just written.
  const PairForce* __restrict pf = pair_forces_.data();
  const std::array<double, 3>* __restrict ti = moments ? torque_i_.data() : nullptr;
  const std::size_t chunks = chunk_count(n_particles);
#pragma omp parallel for schedule(static)
  for (std::size_t c = 0; c < chunks; ++c) {
    const std::size_t chunk_begin = c * reduction_chunk;
    const std::size_t chunk_end = std::min(n_particles, chunk_begin + reduction_chunk);
    for (std::size_t k = chunk_begin; k < chunk_end; ++k) {
      double f[3] = {0, 0, 0}, t[3] = {0, 0, 0};
      for (int q = list.as_second_begin[k]; q < list.as_second_begin[k + 1]; ++q) {
        const PairForce& o = pf[list.as_second_entry[q]];
        for (int a = 0; a < 3; ++a) {
          f[a] -= o.force[a];
          t[a] += o.torque_j[a];
        }
      }
      if (moments) {
        for (int e = list.row_begin[k]; e < list.row_begin[k + 1]; ++e) {
          for (int a = 0; a < 3; ++a) {
            f[a] += pf[e].force[a];
            t[a] += ti[e][a];
          }
        }
      } else {
        for (int e = list.row_begin[k]; e < list.row_begin[k + 1]; ++e) {
          for (int a = 0; a < 3; ++a) {
            f[a] += pf[e].force[a];
            t[a] += pf[e].torque_j[a];
          }
        }
      }
      p.fx[k] = f[0]; p.fy[k] = f[1]; p.fz[k] = f[2];
      p.tx[k] = t[0]; p.ty[k] = t[1]; p.tz[k] = t[2];
      p.dphix[k] = p.dphiy[k] = p.dphiz[k] = 0.0;
    }
    if (after_gather) after_gather(chunk_begin, chunk_end);
  }
  return summary;
}

}  // namespace nanopress::dem
