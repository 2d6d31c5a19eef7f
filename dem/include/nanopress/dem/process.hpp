#pragma once
// A compaction process "kx;ky": diagonal strain increments d_eps = d_eps_zz (kx, ky, 1),
// Oz the axis of largest compression (section 2).
#include <string>

#include "nanopress/dem/periodic_cell.hpp"

namespace nanopress::dem {

struct Process {
  double kappa_x = 1.0, kappa_y = 1.0;

  /// Parses "kx:ky", "kx;ky" or "kx,ky"; throws std::invalid_argument with the allowed forms.
  static Process parse(const std::string& text);
  /// Name for the command line ("0:-0.3") and for files ("kx0_ky-0.3").
  std::string name() const;
  std::string file_tag() const;

  Vec3 increment(double d_eps_zz) const { return {kappa_x * d_eps_zz, kappa_y * d_eps_zz, d_eps_zz}; }
  /// gamma / |eps| of the strain increment: plain norm of its deviator over |trace|.
  double gamma_over_eps() const;
  /// I_3 = sign(det gamma) |det gamma|^{1/3} / eps (model notes).
  double third_invariant() const;
};

}  // namespace nanopress::dem
