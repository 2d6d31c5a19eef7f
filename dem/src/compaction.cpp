#include "nanopress/dem/compaction.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "nanopress/common/branch_landing.hpp"
#include "nanopress/dem/aggregation.hpp"

namespace nanopress::dem {

namespace {
template <class T>
void require(bool ok, const char* key, T value, const char* range) {
  if (ok) return;
  std::ostringstream msg;
  msg << key << " = " << value << " is out of range: allowed " << range;
  throw std::invalid_argument(msg.str());
}
}  // namespace

void CompactionSettings::validate() const {
  nanopress::dem::validate(material);  // first: the ranges below (skin) are in units of d_g
  require(particles >= 2 && particles <= 10000000, "particles", particles, "[2, 10^7]");
  require(initial_density > 0 && initial_density < 0.35, "initial_density", initial_density, "(0, 0.35)");
  require(p_max > 0 && std::isfinite(p_max), "pmax", p_max, "> 0 GPa");
  require(strain_step > 0 && strain_step <= 0.05, "strain_step", strain_step, "(0, 0.05]");
  require(max_steps >= 1, "max_steps", max_steps, ">= 1");
  require(dense_step_factor >= 1 && dense_step_factor <= 10, "dense_step_factor", dense_step_factor, "[1, 10]");
  require(dense_density > 0 && dense_density <= 1, "dense_density", dense_density, "(0, 1]");
  require(dilute_step_factor >= 1 && dilute_step_factor <= 10, "dilute_step_factor", dilute_step_factor, "[1, 10]");
  require(dilute_density > 0 && dilute_density <= 1, "dilute_density", dilute_density, "(0, 1]");
  require(strain_step * dilute_step_factor <= 0.05, "strain_step x dilute_step_factor", strain_step * dilute_step_factor,
          "(0, 0.05]");
  require(strain_step * dense_step_factor <= 0.05, "strain_step x dense_step_factor",
          strain_step * dense_step_factor, "(0, 0.05]");
  require(aggregation_step > 0 && aggregation_step <= 2, "aggregation_step", aggregation_step, "(0, 2] d_g");
  require(skin > 0 && skin <= material.diameter, "skin", skin, "(0, d_g] nm");
  const auto& r = relaxation;
  require(r.force_tolerance > 0, "force_tolerance", r.force_tolerance, "> 0");
  require(r.torque_tolerance > 0, "torque_tolerance", r.torque_tolerance, "> 0");
  require(r.max_iterations >= 1, "max_iterations", r.max_iterations, ">= 1");
  require(r.dt_start > 0 && r.dt_start <= r.dt_max, "fire_dt_start", r.dt_start, "(0, fire_dt_max]");
  require(r.dt_max > 0 && r.dt_max <= 2.0, "fire_dt_max", r.dt_max, "(0, 2] sqrt(m/k_max)");
  require(initial_dt_max > 0 && initial_dt_max <= 2.0, "initial_dt_max", initial_dt_max, "(0, 2] sqrt(m/k_max)");
  require(r.alpha_start > 0 && r.alpha_start < 1, "fire_alpha_start", r.alpha_start, "(0, 1)");
  require(r.n_delay >= 0, "fire_n_delay", r.n_delay, ">= 0");
  require(r.rotational_inertia > 0, "rotational_inertia", r.rotational_inertia, "> 0");
}

CompactionRun::CompactionRun(const CompactionSettings& s) : settings_(s) {
  settings_.validate();
  system_ = std::make_unique<System>(settings_.material, settings_.skin);
}

CurveRow CompactionRun::record(const EvaluationSummary& eq, long iterations, double res_f, double res_t) const {
  const System& sys = *system_;
  CurveRow row;
  row.step = state_.step;
  row.phase = state_.phase == 1 ? 1 : 0;
  row.eps_xx = std::log(sys.cell.length[0] / state_.initial_length[0]);
  row.eps_yy = std::log(sys.cell.length[1] / state_.initial_length[1]);
  row.eps_zz = std::log(sys.cell.length[2] / state_.initial_length[2]);
  row.density = sys.density();
  const StressInvariants inv = invariants(eq.stress);
  row.p_x = inv.p_x;
  row.p_y = inv.p_y;
  row.p_z = inv.p_z;
  row.p = inv.p;
  row.tau = inv.tau;
  row.coordination = sys.size() ? 2.0 * double(eq.contacts) / double(sys.size()) : 0.0;
  row.bonded_fraction = eq.contacts ? double(eq.bonded) / double(eq.contacts) : 0.0;
  row.iterations = iterations;
  row.residual = res_f;
  row.torque_residual = res_t;
  return row;
}

void CompactionRun::initialize() {
  const auto t0 = std::chrono::steady_clock::now();
  AggregationSettings ag;
  ag.particles = settings_.particles;
  ag.density = settings_.initial_density;
  ag.diameter = settings_.material.diameter;
  ag.step = settings_.aggregation_step;
  ag.seed = settings_.seed;
  System& sys = *system_;
  const AggregationResult agg = aggregate(ag, sys.particles, sys.cell);
  state_ = CompactionState{};
  state_.aggregation_moves = agg.moves;
  sys.rebuild_list();
  const EvaluationSummary first = sys.field().evaluate(sys.particles, sys.cell, sys.list);
  RelaxationSettings initial = settings_.relaxation;
  initial.dt_max = settings_.initial_dt_max;
  initial.dt_start = std::min(initial.dt_start, initial.dt_max);
  const RelaxationResult rel = relax(sys, initial, first);
  if (!std::isfinite(rel.force_residual) || !std::isfinite(rel.torque_residual))
    throw NonFiniteState("non-finite forces while relaxing the initial cluster (check the material parameters)");
  state_.initial_structure = analyse_structure(sys.particles, sys.cell, sys.list);
  state_.initial_length = sys.cell.length;
  state_.last = invariants(rel.summary.stress);
  curve_.clear();
  CurveRow row = record(rel.summary, rel.iterations, rel.force_residual, rel.torque_residual);
  row.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  curve_.push_back(row);
  state_.elapsed_seconds += row.seconds;
}

double CompactionRun::step_length() const {
  const double rho = curve_.empty() ? settings_.initial_density : curve_.back().density;
  const double factor = rho >= settings_.dense_density  ? settings_.dense_step_factor
                        : rho < settings_.dilute_density ? settings_.dilute_step_factor
                                                         : 1.0;
  const double h = settings_.strain_step * factor;
  if (!settings_.land_on_ends || curve_.size() < 2) return h;
  // the last step (a -> b, taken in b's phase) must belong to the current branch: the first
  // unloading step follows a loading one, whose slope has the other sign
  const CurveRow &a = curve_[curve_.size() - 2], &b = curve_.back();
  if (b.phase != state_.phase) return h;
  // floor 5 % of the step: a tinier step's slope would be dominated by the relaxation's noise
  return common::landing_step(h, std::fabs(b.eps_zz - a.eps_zz), b.p_z - a.p_z,
                              (state_.phase == 0 ? settings_.p_max : 0.0) - b.p_z, 0.05);
}

bool CompactionRun::advance() {
  if (finished()) return false;
  const auto t0 = std::chrono::steady_clock::now();
  System& sys = *system_;
  const double sign = state_.phase == 0 ? -1.0 : 1.0;  // loading compresses along z
  sys.deform(settings_.process.increment(sign * step_length()));
  ++state_.step;

  // Elastic probe: the affine step has moved every pair; no particle has relaxed yet. This
  // evaluation also starts the relaxation, so the probe costs nothing extra.
  const EvaluationSummary probe = sys.evaluate();
  const StressInvariants pr = invariants(probe.stress);
  const RelaxationResult rel = relax(sys, settings_.relaxation, probe);

  CurveRow row = record(rel.summary, rel.iterations, rel.force_residual, rel.torque_residual);
  row.dp_x_ela = pr.p_x - state_.last.p_x;
  row.dp_y_ela = pr.p_y - state_.last.p_y;
  row.dp_z_ela = pr.p_z - state_.last.p_z;
  state_.last = invariants(rel.summary.stress);
  row.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  state_.elapsed_seconds += row.seconds;
  curve_.push_back(row);

  if (!std::isfinite(row.p_z) || !std::isfinite(row.residual) || !std::isfinite(row.torque_residual)) {
    std::ostringstream msg;
    msg << "non-finite stress or residual at step " << state_.step << " (p_z = " << row.p_z
        << ", residual = " << row.residual << ")";
    const Particles& p = sys.particles;
    for (std::size_t k = 0; k < p.size(); ++k)
      if (!std::isfinite(p.fx[k] + p.fy[k] + p.fz[k] + p.tx[k] + p.ty[k] + p.tz[k])) {
        msg << "; first particle with a non-finite force or torque: " << k << " at x = ("
            << p.sx[k] * sys.cell.length[0] << ", " << p.sy[k] * sys.cell.length[1] << ", "
            << p.sz[k] * sys.cell.length[2] << ") nm";
        break;
      }
    throw NonFiniteState(msg.str());
  }
  if (state_.phase == 0 && row.p_z >= settings_.p_max) state_.phase = settings_.unload ? 1 : 2;
  else if (state_.phase == 1 && row.p_z <= 0.0) state_.phase = 2;
  if (state_.step >= settings_.max_steps) state_.phase = 2;
  return !finished();
}

void CompactionRun::restore(const CompactionState& st, std::vector<CurveRow> curve, const Vec3& cell_length,
                            Particles particles, NeighborList saved_contacts) {
  state_ = st;
  curve_ = std::move(curve);
  System& sys = *system_;
  sys.cell.length = cell_length;
  sys.particles = std::move(particles);
  sys.list = std::move(saved_contacts);
  sys.rebuild_list();  // merges the saved histories into a fresh list
}

}  // namespace nanopress::dem
