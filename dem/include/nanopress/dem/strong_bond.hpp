#pragma once
// Normal elastic force of a contact with the strong-bond memory of section 2 (model notes):
// r_min is the smallest centre distance the contact has reached; the bond forms once
// r_min <= d_g - dr_ch and changes how the contact answers to stretching.
#include <algorithm>

#include "nanopress/dem/contact_laws.hpp"

namespace nanopress::dem::laws {

struct NormalMemory {
  double r_min = 0.0;   ///< smallest centre distance reached [nm]
  bool bonded = false;
};

struct BondParameters {
  ElasticCoefficients elastic;
  double diameter = 10.0;
  double bond_compression = 0.1;  ///< dr_ch [nm]
  bool bonds = true;
  BondUnloading unloading = BondUnloading::hertz_slope;
  BondParameters() = default;
  explicit BondParameters(const Material& m)
      : elastic(m), diameter(m.diameter), bond_compression(m.bond_compression), bonds(m.bonds),
        unloading(m.bond_unloading) {}
};

/// Elastic normal force f_e [nN, repulsion positive] of a touching pair at centre distance r < d_g,
/// updating the memory. The caller ends the contact (and the bond) when r >= d_g.
/// This form takes f_x = law (4) at the current overlap, which is the answer unless a bond is
/// being stretched (the kernel evaluates (4) for a whole block of pairs at once).
inline double normal_elastic_force_fx(const BondParameters& b, double r, NormalMemory& mem, double f_x) {
  if (!mem.bonded) {
    mem.r_min = std::min(mem.r_min, r);
    if (b.bonds && mem.r_min <= b.diameter - b.bond_compression) mem.bonded = true;
    return f_x;
  }
  if (r <= mem.r_min) {  // further compression of a bond follows law (4)
    if (b.unloading != BondUnloading::reversible) mem.r_min = r;
    return f_x;
  }
  double stretch = r - mem.r_min;
  if (stretch > b.bond_compression) {  // partial destruction: r - r_min stays at its maximum dr_ch
    mem.r_min = r - b.bond_compression;
    stretch = b.bond_compression;
  }
  const double h_min = b.diameter - mem.r_min;
  const double f_min = elastic_force(b.elastic, h_min);
  if (b.unloading != BondUnloading::hertz_slope) return f_min * (1.0 - stretch / b.bond_compression);
  return f_min - elastic_stiffness(b.elastic, h_min) * stretch;
}

/// As below, with x = (d_g - r)/d_g > 0 and sqrt(x) given by the caller.
inline double normal_elastic_force(const BondParameters& b, double r, NormalMemory& mem, double x, double sqrt_x) {
  return normal_elastic_force_fx(b, r, mem, elastic_force_x(b.elastic, x, sqrt_x));
}

inline double normal_elastic_force(const BondParameters& b, double r, NormalMemory& mem) {
  const double x = (b.diameter - r) * b.elastic.inv_d;
  return normal_elastic_force(b, r, mem, x, std::sqrt(x));
}

}  // namespace nanopress::dem::laws
