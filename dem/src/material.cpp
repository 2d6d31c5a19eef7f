#include "nanopress/dem/material.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace nanopress::dem {

namespace {
void require(bool ok, const char* key, double value, const char* range) {
  if (ok) return;
  std::ostringstream msg;
  msg << "material." << key << " = " << value << " is out of range: allowed " << range;
  throw std::invalid_argument(msg.str());
}
}  // namespace

void validate(const Material& m) {
  require(m.diameter > 0 && std::isfinite(m.diameter), "diameter", m.diameter, "> 0 nm");
  require(m.young > 0 && std::isfinite(m.young), "young", m.young, "> 0 GPa");
  require(m.poisson > -1.0 && m.poisson < 0.5, "poisson", m.poisson, "(-1, 0.5)");
  require(m.hamaker_nd03 >= 0, "hamaker_nd03", m.hamaker_nd03, ">= 0");
  require(m.alpha_d0 > 0, "alpha_d0", m.alpha_d0, "> 0 nm (the attraction pole sits at d_g - alpha_d0)");
  require(m.epsilon >= 0, "epsilon", m.epsilon, ">= 0 aJ");
  require(m.friction >= 0, "friction", m.friction, ">= 0");
  require(m.shear_strength >= 0, "shear_strength", m.shear_strength, ">= 0 GPa");
  require(m.bond_compression > 0 && m.bond_compression < m.diameter, "bond_compression", m.bond_compression,
          "(0, d_g) nm");
  require(m.adhesion_cutoff > m.diameter, "adhesion_cutoff", m.adhesion_cutoff, "> d_g nm");
  require(m.adhesion_switch_width >= 0 && m.adhesion_switch_width < m.adhesion_cutoff - m.diameter + 1e-12,
          "adhesion_switch_width", m.adhesion_switch_width, "[0, adhesion_cutoff - d_g] nm");
}

Material hertz_mindlin_material() {
  Material m;
  m.normal_law = NormalLaw::hertz;
  m.tangential_law = TangentialLaw::mindlin;
  m.adhesion = false;
  m.twisting = false;
  m.rolling = false;
  m.bonds = false;
  m.shear_strength = 1e30;  // pure Coulomb: no strength cap
  return m;
}

std::string to_string(NormalLaw l) {
  switch (l) {
    case NormalLaw::paper: return "paper";
    case NormalLaw::paper_textbook: return "paper-textbook";
    case NormalLaw::hertz: return "hertz";
  }
  return "?";
}
std::string to_string(TangentialLaw l) { return l == TangentialLaw::paper ? "paper" : "mindlin"; }
std::string to_string(BondUnloading b) {
  switch (b) {
    case BondUnloading::to_zero: return "to-zero";
    case BondUnloading::hertz_slope: return "hertz-slope";
    case BondUnloading::reversible: return "reversible";
  }
  return "?";
}

NormalLaw normal_law_from_string(const std::string& s) {
  if (s == "paper") return NormalLaw::paper;
  if (s == "paper-textbook") return NormalLaw::paper_textbook;
  if (s == "hertz") return NormalLaw::hertz;
  throw std::invalid_argument("normal law '" + s + "' unknown: allowed paper, paper-textbook, hertz");
}
TangentialLaw tangential_law_from_string(const std::string& s) {
  if (s == "paper") return TangentialLaw::paper;
  if (s == "mindlin") return TangentialLaw::mindlin;
  throw std::invalid_argument("tangential law '" + s + "' unknown: allowed paper, mindlin");
}
BondUnloading bond_unloading_from_string(const std::string& s) {
  if (s == "to-zero") return BondUnloading::to_zero;
  if (s == "hertz-slope") return BondUnloading::hertz_slope;
  if (s == "reversible") return BondUnloading::reversible;
  throw std::invalid_argument("bond unloading '" + s + "' unknown: allowed to-zero, hertz-slope, reversible");
}

}  // namespace nanopress::dem
