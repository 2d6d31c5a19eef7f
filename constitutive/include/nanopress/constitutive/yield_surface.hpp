#pragma once
// Yield surface, Eq. (14), in the squared form that is smooth at the apex:
//   f = (tau/p_a)^2 - (tau1 + tau2 x)^2 phi(x),   x = p / p_a,   phi = 1 - x in Eq. (14),
// f <= 0 admissible. Its zero set is Eq. (14) for p_tip <= p <= p_a; beyond the apex f > 0
// and its gradient there is (along p) nonzero, so the normal is defined at tau = 0. With
// `yield.apex_steepness` phi(x; k) = (1 - x) E(k (x - 1)) / E(-k) (apex_shape.hpp): a cap at
// the apex for large k, Eq. (14) at k = 0.
#include <cstdint>
#include <limits>
#include <vector>

#include "nanopress/constitutive/model_parameters.hpp"

namespace nanopress::constitutive {

/// p_a(rho_plast): monotone cubic (Fritsch-Carlson PCHIP) in ln p_a. Outside the table ln p_a
/// continues linearly with the end slope (stated extrapolation: p_a stays positive and
/// increasing, the hardening never stops).
class ApexTable {
 public:
  /// The floor below the table, as a fraction of its first p_a. A table that starts where the
  /// DEM's 1:1 curve leaves p = 0 (about 10 kPa at rho 0.246 on data/dem) rises there with a
  /// ln p_a slope of ~140: extrapolated at that slope, rho_plast = 0.06 (fuzzed states) gets p_a
  /// = 1e-16 GPa and the return's scales span 1e17. 1e-3: 27 Pa on data/dem, no hardening the
  /// powder below its jamming density would show.
  static constexpr double kBelowTableFloor = 1e-3;
  ApexTable() = default;
  explicit ApexTable(const YieldParameters& y);
  /// ln p_a and its derivative d ln p_a / d rho_plast.
  void evaluate(double rho_plast, double& ln_p_a, double& dln_p_a) const {
    // Inline inside the table, where the return evaluates it (about 7 times per cold update):
    // the call and the vectors' separate loads were half of its cost
    if (!(rho_plast > x_front_ && rho_plast < x_back_)) return evaluate_outside(rho_plast, ln_p_a, dln_p_a);
    // (a signed conversion: the unsigned one is a branch and two more on x86-64 without AVX-512)
    std::size_t k = bucket_first_[std::int64_t((rho_plast - bucket_origin_) * bucket_scale_)];
    while (cells_[k].x1 <= rho_plast) ++k;  // rho_plast < x_back_ here, so this stops inside the table
    const Cell& c = cells_[k];
    const double t = (rho_plast - c.x0) * c.inv_h;
    ln_p_a = c.y0 + t * (c.a1 + t * (c.a2 + t * c.a3));
    dln_p_a = (c.a1 + t * (2.0 * c.a2 + 3.0 * t * c.a3)) * c.inv_h;
  }
  double p_a_GPa(double rho_plast) const;
  /// rho_plast with p_a(rho_plast) = p (inverse, for initial states on the surface).
  double rho_plast_at(double p_a_GPa) const;
  /// The first node: below it p_a is the floored extrapolation, backed by no DEM row.
  double first_rho_plast() const { return x_.front(); }
  double first_p_a_GPa() const { return p_a_first_; }

 private:
  void derive_tables();
  /// NaN, below the first node (the floored extrapolation) and from the last node on
  void evaluate_outside(double rho_plast, double& ln_p_a, double& dln_p_a) const;
  std::vector<double> x_, y_, d_;
  /// One interval of the cubic in t = (rho_plast - x0) / h, in Horner form:
  /// ln p_a = y0 + t (a1 + t (a2 + t a3)), the Hermite cubic of the nodes' values and slopes
  /// (a third of the Hermite basis' operations; it meets the next interval's y0 to rounding)
  struct Cell {
    double x0, x1, inv_h, y0, a1, a2, a3;
  };
  std::vector<Cell> cells_;
  double x_front_ = 0, x_back_ = 0;
  /// Below the table p_a falls towards this floor (kBelowTableFloor x the first node's p_a)
  /// instead of without bound: p_a_floor_ + (P0 - p_a_floor_) exp(d0_below_ (r - x0)), the
  /// value and the slope of ln p_a continuous at x0 (d0_below_ = d0 P0 / (P0 - floor)).
  double p_a_floor_ = 0, p_a_first_ = 0, d0_below_ = 0;
  // The return evaluates p_a at every residual: the interval of rho_plast comes from a uniform
  // grid of buckets over the table (each bucket's first interval, then at most a few steps)
  // instead of a binary search, and each interval's 1/h is stored.
  std::vector<std::uint32_t> bucket_first_;
  double bucket_origin_ = 0, bucket_scale_ = 0;
};

/// Scalar view of the surface at given rho_plast, for drivers, tests and reports.
struct YieldPoint {
  double p_a = 0, tau1 = 0, tau2 = 0;
  double k = 0;      ///< apex steepness (0: Eq. 14's 1 - x)
  /// expm1(-k), which every phi at this surface divides by, where em_k_of == k (set by
  /// YieldSurface::at: the update evaluates f at its old surface three times and more)
  double em_k = 0, em_k_of = std::numeric_limits<double>::quiet_NaN();
  double p_tip = 0;  ///< where Eq. (14) closes on the tension side: -tau1 p_a / tau2
  double p_cut = 0;  ///< tension cut-off pressure
};

class YieldSurface {
 public:
  YieldSurface() = default;
  explicit YieldSurface(const ModelParameters& m);
  YieldPoint at(double rho_plast) const;
  /// at(rho_plast).p_cut for a p_a already known (the return has it from its last residual).
  double p_cut(double rho_plast, double p_a) const;
  /// f of the squared form (dimensionless).
  double f(double p, double tau, double rho_plast) const { return f(p, tau, at(rho_plast)); }
  /// Same at a surface already evaluated (one p_a lookup for several stresses).
  static double f(double p, double tau, const YieldPoint& y);
  /// tau on the surface at p (0 outside [p_tip, p_a]).
  double tau_on_surface(double p, double rho_plast) const { return tau_on_surface(p, at(rho_plast)); }
  static double tau_on_surface(double p, const YieldPoint& y);
  /// How far inside the surface a stress lies: s = P / p_a, where P is the apex of the surface
  /// scaled about the origin (same tau1, tau2, k) that passes through (p, tau). The scaled family
  /// is self-similar, so s(c p, c tau) = c s(p, tau); s = p / p_a at tau = 0, 1 on Eq. (14) (its
  /// tension side included), continuous across p = 0 (tau / (tau1 p_a) there), 0 only at zero
  /// stress, capped at 1 outside.
  double level_ratio(double p, double tau, double rho_plast) const { return level_ratio(p, tau, at(rho_plast)); }
  static double level_ratio(double p, double tau, const YieldPoint& y);
  /// f of the squared form at (x, q) = (p, tau) / p_a on the surface y = at(rho_plast), with its
  /// partials in x and q and in rho_plast at fixed x and q: the shape's own change (tau1, tau2,
  /// k), without p_a's, which the caller scales by exactly. 0 outside the valid range, where the
  /// shape is held. The secant return's start linearises the old surface by it (material.cpp).
  struct ShapeLinearisation {
    double f = 0, f_x = 0, f_q = 0, f_rho = 0;
  };
  ShapeLinearisation linearise_shape(double x, double q, double rho_plast, const YieldPoint& y) const;
  bool in_valid_range(double rho_plast) const { return rho_plast >= rho_min_ && rho_plast <= rho_max_; }
  const ApexTable& apex() const { return apex_; }
  double clamp_rho(double rho_plast) const;

 private:
  ApexTable apex_;
  LinearLaw tau1_, tau2_;
  double rho_min_ = 0, rho_max_ = 1, cutoff_ = 0.5;
  bool has_k_ = false;  ///< apex steepness: k = exp(ln_k_(rho_plast)), else 0
  LinearLaw ln_k_;
};

}  // namespace nanopress::constitutive
