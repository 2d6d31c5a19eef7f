#include "nanopress/dem/system.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "nanopress/dem/deterministic_sum.hpp"

namespace nanopress::dem {

double System::density() const {
  const double d = material().diameter;
  return M_PI / 6.0 * double(size()) * d * d * d / cell.volume();
}

EvaluationSummary System::evaluate() {
  if (list.needs_rebuild(particles, cell)) rebuild_list();
  return field_.evaluate(particles, cell, list);
}

EvaluationSummary System::evaluate_checked(bool moved_too_far, const ForceField::GatheredChunk& after_gather) {
  if (moved_too_far) rebuild_list();
  return field_.evaluate(particles, cell, list, after_gather);
}

namespace {

struct ParticleSums {
  double power = 0, v2 = 0, f2 = 0, force = 0, torque = 0;
  ParticleSums& operator+=(const ParticleSums& o) {
    power += o.power; v2 += o.v2; f2 += o.f2; force += o.force; torque += o.torque;
    return *this;
  }
};

/// Force scale of the residuals: mean f_e over contacts, never below the adhesion force that
/// holds a loose packing together (at rho0 the net contact forces are near zero by design).
double force_scale(const System& sys, const EvaluationSummary& s) {
  return std::max(s.mean_elastic_force(), std::max(sys.field().attraction().max_force(), 1e-12));
}

/// Inverse masses and inertias, uniform or per particle.
struct Inertia {
  bool uniform = true;
  double inv_m = 1.0, inv_i = 1.0;
  std::vector<double> inv_m_k, inv_i_k;
  double im(std::size_t k) const { return uniform ? inv_m : inv_m_k[k]; }
  double ii(std::size_t k) const { return uniform ? inv_i : inv_i_k[k]; }
};

void add_particle_sums(const Particles& p, const Inertia& in, std::size_t b, std::size_t e, ParticleSums& acc) {
  for (std::size_t k = b; k < e; ++k) {
    const double inv_m = in.im(k), inv_i = in.ii(k);
    const double f2 = p.fx[k] * p.fx[k] + p.fy[k] * p.fy[k] + p.fz[k] * p.fz[k];
    const double t2 = p.tx[k] * p.tx[k] + p.ty[k] * p.ty[k] + p.tz[k] * p.tz[k];
    acc.power += p.fx[k] * p.vx[k] + p.fy[k] * p.vy[k] + p.fz[k] * p.vz[k] + p.tx[k] * p.wx[k] +
                 p.ty[k] * p.wy[k] + p.tz[k] * p.wz[k];
    // mass-weighted norms so translation and rotation mix consistently in FIRE
    acc.v2 += (p.vx[k] * p.vx[k] + p.vy[k] * p.vy[k] + p.vz[k] * p.vz[k]) / inv_m +
              (p.wx[k] * p.wx[k] + p.wy[k] * p.wy[k] + p.wz[k] * p.wz[k]) / inv_i;
    acc.f2 += f2 * inv_m + t2 * inv_i;
    acc.force += std::sqrt(f2);
    acc.torque += std::sqrt(t2);
  }
}

ParticleSums particle_sums(const Particles& p, const Inertia& in) {
  return chunked_reduce<ParticleSums>(
      p.size(), [&](std::size_t b, std::size_t e, ParticleSums& acc) { add_particle_sums(p, in, b, e, acc); });
}

/// Jacobi masses: each particle's translational and rotational stiffness sums, floored by the
/// stiffness of a fresh contact so that a particle without contacts cannot become so light
/// that its first contact is unstable at the common time step.
void jacobi_inertia(System& sys, double rotational_factor, Inertia& in) {
  std::vector<double> kt, kr;
  sys.field().diagonal_stiffness(sys.particles, sys.cell, sys.list, kt, kr);
  const double R = sys.material().radius();
  const double floor_t = sys.field().max_stiffness(sys.material().bond_compression);
  const double floor_r = floor_t * R * R;
  in.uniform = false;
  in.inv_m_k.resize(kt.size());
  in.inv_i_k.resize(kt.size());
  for (std::size_t k = 0; k < kt.size(); ++k) {
    in.inv_m_k[k] = 1.0 / std::max(kt[k], floor_t);
    in.inv_i_k[k] = 1.0 / (rotational_factor * std::max(kr[k], floor_r));
  }
}

}  // namespace

RelaxationResult relax(System& sys, const RelaxationSettings& st, const EvaluationSummary& current) {
  Particles& p = sys.particles;
  const std::size_t n = p.size();
  const double R = sys.material().radius();
  const bool jacobi = st.preconditioner == RelaxationSettings::Preconditioner::jacobi;

  RelaxationResult res;
  res.summary = current;
  Inertia in;
  double t0 = 1.0;
  if (jacobi) {
    jacobi_inertia(sys, st.rotational_inertia, in);  // m_k = sum of k: the time unit is 1
  } else {
    in.inv_m = 1.0;
    in.inv_i = 1.0 / (st.rotational_inertia * R * R);
    // Time unit: sqrt(m / k) at the stiffest contact now, so the FIRE settings are dimensionless.
    const double k_max = std::max(sys.field().max_stiffness(std::max(current.max_overlap, 0.01)), 1e-9);
    t0 = std::sqrt(1.0 / k_max);
  }
  double dt = st.dt_start * t0;
  const double dt_max = st.dt_max * t0, dt_min = st.dt_min * t0;
  double alpha = st.alpha_start;
  int n_positive = 0;
  p.zero_motion();

  const double L[3] = {sys.cell.length[0], sys.cell.length[1], sys.cell.length[2]};
  // Three parallel loops per iteration, each over the same static blocks of reduction chunks (a
  // thread keeps its particles in its cache): the update, which also checks the list; the pair
  // pass; the gather, which also sums the next iteration's FIRE norms chunk by chunk. Summed in
  // chunk order, as particle_sums does, so the result is the same on any number of threads.
  const std::size_t chunks = chunk_count(n);
  std::vector<ParticleSums> chunk_sums(chunks);
  const ForceField::GatheredChunk sum_chunk = [&](std::size_t b, std::size_t e) {
    ParticleSums acc{};
    add_particle_sums(p, in, b, e, acc);
    chunk_sums[b / reduction_chunk] = acc;
  };
  ParticleSums s = particle_sums(p, in);
  for (;;) {
    if (jacobi && res.iterations > 0 && res.iterations % st.preconditioner_interval == 0) {
      jacobi_inertia(sys, st.rotational_inertia, in);
      s = particle_sums(p, in);
    }
    const double scale = force_scale(sys, res.summary);
    res.force_residual = s.force / double(n) / scale;
    res.torque_residual = s.torque / double(n) / (scale * R);
    if (res.force_residual <= st.force_tolerance && res.torque_residual <= st.torque_tolerance) {
      res.converged = true;
      break;
    }
    if (res.iterations >= st.max_iterations) break;
    if (!std::isfinite(res.force_residual) || !std::isfinite(res.torque_residual)) break;  // caller reports

    double mix_v = 0.0, mix_f = 1.0;
    bool mix = false;
    if (s.power > 0.0) {
      if (++n_positive > st.n_delay) {
        dt = std::min(dt * st.f_inc, dt_max);
        alpha *= st.f_alpha;
      }
      mix = true;
    } else {
      n_positive = 0;
      dt = std::max(dt * st.f_dec, dt_min);
      alpha = st.alpha_start;
    }
    const bool uphill = !(s.power > 0.0);
    if (mix && s.f2 > 0.0) {
      mix_v = alpha * std::sqrt(s.v2 / s.f2);
      mix_f = 1.0 - alpha;
    }
    const NeighborList::DisplacementLimit limit = sys.list.displacement_limit(p, sys.cell);
    int moved_too_far = limit.always ? 1 : 0;
#pragma omp parallel for reduction(| : moved_too_far) schedule(static)
    for (std::size_t c = 0; c < chunks; ++c) {
      const std::size_t chunk_end = std::min(n, (c + 1) * reduction_chunk);
      for (std::size_t k = c * reduction_chunk; k < chunk_end; ++k) {
        const double inv_m = in.im(k), inv_i = in.ii(k);
        if (uphill) {
          // FIRE 2.0: step back half a step, stop
          p.sx[k] -= 0.5 * dt * p.vx[k] / L[0];
          p.sy[k] -= 0.5 * dt * p.vy[k] / L[1];
          p.sz[k] -= 0.5 * dt * p.vz[k] / L[2];
          p.dphix[k] -= 0.5 * dt * p.wx[k];
          p.dphiy[k] -= 0.5 * dt * p.wy[k];
          p.dphiz[k] -= 0.5 * dt * p.wz[k];
          p.phix[k] -= 0.5 * dt * p.wx[k];
          p.phiy[k] -= 0.5 * dt * p.wy[k];
          p.phiz[k] -= 0.5 * dt * p.wz[k];
          p.vx[k] = p.vy[k] = p.vz[k] = 0.0;
          p.wx[k] = p.wy[k] = p.wz[k] = 0.0;
        }
        // mixing with the norms of this state (Bitzek et al. 2006), then a semi-implicit Euler step
        double v[3] = {p.vx[k], p.vy[k], p.vz[k]};
        double w[3] = {p.wx[k], p.wy[k], p.wz[k]};
        if (mix) {
          v[0] = mix_f * v[0] + mix_v * inv_m * p.fx[k];
          v[1] = mix_f * v[1] + mix_v * inv_m * p.fy[k];
          v[2] = mix_f * v[2] + mix_v * inv_m * p.fz[k];
          w[0] = mix_f * w[0] + mix_v * inv_i * p.tx[k];
          w[1] = mix_f * w[1] + mix_v * inv_i * p.ty[k];
          w[2] = mix_f * w[2] + mix_v * inv_i * p.tz[k];
        }
        v[0] += dt * inv_m * p.fx[k]; v[1] += dt * inv_m * p.fy[k]; v[2] += dt * inv_m * p.fz[k];
        w[0] += dt * inv_i * p.tx[k]; w[1] += dt * inv_i * p.ty[k]; w[2] += dt * inv_i * p.tz[k];
        p.vx[k] = v[0]; p.vy[k] = v[1]; p.vz[k] = v[2];
        p.wx[k] = w[0]; p.wy[k] = w[1]; p.wz[k] = w[2];
        p.sx[k] += dt * v[0] / L[0];
        p.sy[k] += dt * v[1] / L[1];
        p.sz[k] += dt * v[2] / L[2];
        p.dphix[k] += dt * w[0];
        p.dphiy[k] += dt * w[1];
        p.dphiz[k] += dt * w[2];
        p.phix[k] += dt * w[0];
        p.phiy[k] += dt * w[1];
        p.phiz[k] += dt * w[2];
        if (!limit.always) moved_too_far |= limit.exceeded(k, p.sx[k], p.sy[k], p.sz[k]) ? 1 : 0;
      }
    }
    res.summary = sys.evaluate_checked(moved_too_far != 0, sum_chunk);
    s = ParticleSums{};
    for (const ParticleSums& c : chunk_sums) s += c;
    ++res.iterations;
  }
  p.zero_motion();
  return res;
}

}  // namespace nanopress::dem
