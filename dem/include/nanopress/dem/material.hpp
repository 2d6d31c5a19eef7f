#pragma once
// Particle material and interaction parameters of the paper (section 2), in nanopress units:
// length nm, force nN, stress GPa (= nN/nm^2), energy aJ (= nN nm).
#include <string>

namespace nanopress::dem {

inline constexpr double boltzmann_aJ_per_K = 1.380649e-5;

/// Which elastic normal law (4) to use.
enum class NormalLaw {
  paper,              ///< Eq. (4) as printed: first term over 3(1-nu)^2 (model notes' default)
  paper_textbook,     ///< Eq. (4) with the textbook Hertz prefactor 3(1-nu^2) in the first term
  hertz               ///< plain Hertz, f = E d^2 (h/d)^{3/2} / (3(1-nu^2)), no logarithmic term
};

/// Which tangential stiffness (5) to use.
enum class TangentialLaw {
  paper,    ///< 4 E a / ((2-nu)(1+nu)), Eq. (5) as printed
  mindlin   ///< textbook Mindlin 8 G* a with G* = G / (2(2-nu)) for identical spheres (half of paper)
};

/// How a strong bond unloads when stretched (section 2; model notes).
enum class BondUnloading {
  to_zero,        ///< f_e falls linearly from f_e(r_min) to 0 at r_min + dr_ch (the model notes' first reading)
  hertz_slope,    ///< f_e falls with the slope of (4) at r_min and may become tensile (default: docs/dem.md §8)
  reversible      ///< r_min stays where the bond formed: deeper compression is reversible (4),
                  ///< the linear branch only acts beyond that point (a third reading, see docs/dem.md)
};

struct Material {
  double diameter = 10.0;               ///< d_g [nm]
  double young = 382.0;                 ///< E [GPa]
  double poisson = 0.25;                ///< nu [-]
  double hamaker_nd03 = 1.4142135623730951;  ///< n d0^3 [-] (sqrt 2)
  double alpha_d0 = 0.1;                ///< alpha d0 [nm]
  double epsilon = 1224.0 * boltzmann_aJ_per_K;  ///< epsilon [aJ]
  double friction = 0.1;                ///< mu [-]
  double shear_strength = 0.02 * 382.0; ///< sigma_b [GPa]
  double bond_compression = 0.1;        ///< Delta r_ch [nm] (0.01 d_g)

  NormalLaw normal_law = NormalLaw::paper;
  TangentialLaw tangential_law = TangentialLaw::paper;
  BondUnloading bond_unloading = BondUnloading::hertz_slope;

  bool adhesion = true;       ///< Hamaker attraction (3)
  bool tangential = true;     ///< Cattaneo-Mindlin friction (5)
  bool twisting = true;       ///< Jaeger twisting moment (6)
  bool rolling = true;        ///< Lurie rolling moment (7)
  bool bonds = true;          ///< strong bonds

  /// Attraction cutoff [nm]; the force is switched smoothly to zero over the last `adhesion_switch_width`.
  double adhesion_cutoff = 12.0;
  double adhesion_switch_width = 1.0;

  double radius() const { return 0.5 * diameter; }
};

/// Throws std::invalid_argument naming the offending key and its allowed range.
void validate(const Material& m);

/// The paper's law with every refinement off: plain Hertz + textbook Mindlin + Coulomb friction,
/// no adhesion, no moments, no bonds; for comparison with other DEM codes.
Material hertz_mindlin_material();

std::string to_string(NormalLaw);
std::string to_string(TangentialLaw);
std::string to_string(BondUnloading);
NormalLaw normal_law_from_string(const std::string&);
TangentialLaw tangential_law_from_string(const std::string&);
BondUnloading bond_unloading_from_string(const std::string&);

}  // namespace nanopress::dem
