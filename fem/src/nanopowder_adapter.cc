// The one place where deal.II tensors meet the material of constitutive/: conversions between
// SymmetricTensor<2,3>/<4,3> and the material's Eigen 3x3 / Mandel 6x6 forms.
#include <nanopress/constitutive/material.hpp>
#include <nanopress/constitutive/model_parameters.hpp>

#include <algorithm>
#include <sstream>

#include "nanopress/fem/material.hpp"

namespace nanopress::fem {

namespace cm = nanopress::constitutive;

namespace {

// Mandel order (xx, yy, zz, yz, xz, xy) of constitutive/tensor.hpp
constexpr unsigned kI[6] = {0, 1, 2, 1, 0, 0};
constexpr unsigned kJ[6] = {0, 1, 2, 2, 2, 1};
constexpr double kF[6] = {1, 1, 1, cm::sqrt2, cm::sqrt2, cm::sqrt2};

Eigen::Matrix3d to_eigen(const SymmetricTensor<2, 3>& t) {
  Eigen::Matrix3d m;
  for (unsigned i = 0; i < 3; ++i)
    for (unsigned j = 0; j < 3; ++j) m(i, j) = t[i][j];
  return m;
}

SymmetricTensor<2, 3> to_deal(const Eigen::Matrix3d& m) {
  SymmetricTensor<2, 3> t;
  for (unsigned i = 0; i < 3; ++i)
    for (unsigned j = i; j < 3; ++j) t[i][j] = 0.5 * (m(i, j) + m(j, i));
  return t;
}

cm::MaterialState to_material(const MaterialState& s) {
  cm::MaterialState m;
  m.stress = to_eigen(s.stress);
  m.density = s.density;
  m.density_plast = s.density_plast;
  m.path_dp = s.internal[0];    // the stress-path direction of the last plastic step
  m.path_dtau = s.internal[1];  // (sets omega of the next one)
  for (int k = 0; k < 6; ++k) m.fabric[k] = s.internal[2 + k];  // reverse-loading fabric (Mandel)
  m.tau_load = s.internal[8];  // the largest deviator of a forward plastic step
  m.shear_offset = s.internal[9];  // shear hardening: the offset and its applied part
  m.shear_applied = s.internal[10];
  m.path_ratio = s.internal[11];  // the shear hardening's path memory
  return m;
}

void from_material(const cm::MaterialState& m, MaterialState& s) {
  s.stress = to_deal(m.stress);
  s.density = m.density;
  s.density_plast = m.density_plast;
  s.internal[0] = m.path_dp;
  s.internal[1] = m.path_dtau;
  for (int k = 0; k < 6; ++k) s.internal[2 + k] = m.fabric[k];
  s.internal[8] = m.tau_load;
  s.internal[9] = m.shear_offset;
  s.internal[10] = m.shear_applied;
  s.internal[11] = m.path_ratio;
}

class NanopowderAdapter final : public Material {
 public:
  NanopowderAdapter(const std::string& file, cm::UpdateOptions options)
      : law_(cm::read_model_file(file), options), file_(file) {}
  std::string name() const override { return "nanopowder"; }
  std::string fill_warning(double density) const override {
    return law_.fill_warning(density, "Material/Initial density (model " + file_ + ")");
  }
  double unloading_factor(const MaterialState& s) const override { return law_.unloading_factor(to_material(s)); }
  MaterialState initial_state(double density) const override {
    const cm::MaterialState m = law_.initial_state(density, 0.0);
    MaterialState s;
    from_material(m, s);
    return s;
  }
  LocalResult update(const MaterialState& old, const SymmetricTensor<2, 3>& deps,
                     MaterialState& updated, SymmetricTensor<4, 3>* tangent,
                     const LocalRoot* start_root) const override {
    cm::MaterialState out;
    cm::Matrix6 D;
    cm::ReturnStart start;
    const bool have_start = start_root && start_root->valid;
    if (have_start) {
      std::copy(start_root->x.begin(), start_root->x.end(), start.root);
      start.has_sensitivity = start_root->has_sensitivity;
      if (start.has_sensitivity) {
        for (int i = 0; i < 3; ++i)
          std::copy(start_root->sensitivity.begin() + 6 * i, start_root->sensitivity.begin() + 6 * (i + 1),
                    start.sensitivity[i]);
        std::copy(start_root->strain_increment.begin(), start_root->strain_increment.end(), start.strain_increment);
      }
    }
    const cm::Vector6 deps_mandel = cm::to_mandel(to_eigen(deps));
    const cm::UpdateResult r =
        law_.update(to_material(old), deps_mandel, out, tangent ? &D : nullptr, have_start ? &start : nullptr);
    LocalResult res;
    res.ok = r.success;
    res.iterations = r.iterations;
    res.root.valid = r.success && r.has_root;
    std::copy(r.root, r.root + 3, res.root.x.begin());
    res.root.has_sensitivity = res.root.valid && r.has_root_sensitivity;
    if (res.root.has_sensitivity) {
      for (int i = 0; i < 3; ++i)
        std::copy(r.root_sensitivity[i], r.root_sensitivity[i] + 6, res.root.sensitivity.begin() + 6 * i);
      for (int j = 0; j < 6; ++j) res.root.strain_increment[j] = deps_mandel[j];
    }
    if (!r.success) {
      std::ostringstream m;
      m << "nanopowder return failed: " << r.reason << " (old: p " << -dealii::trace(old.stress) / 3
        << " tau " << dealii::deviator(old.stress).norm() << " rho " << old.density << " rho_plast "
        << old.density_plast << "; increment tr " << dealii::trace(deps) << " |dev| "
        << dealii::deviator(deps).norm() << ")";
      res.message = m.str();
      return res;
    }
    updated = old;
    from_material(out, updated);
    updated.plastic = r.plastic;
    if (tangent) {
      // Mandel D_IJ = f_I f_J C_ijkl (f = sqrt 2 for shear); deal.II stores C_ijkl itself
      for (unsigned I = 0; I < 6; ++I)
        for (unsigned J = 0; J < 6; ++J)
          (*tangent)[kI[I]][kJ[I]][kI[J]][kJ[J]] = D(I, J) / (kF[I] * kF[J]);
    }
    return res;
  }

 private:
  cm::NanopowderMaterial law_;
  std::string file_;
};

}  // namespace

std::unique_ptr<Material> make_nanopowder_material(const std::string& model_file,
                                                   const std::string& flow_direction, double local_tolerance) {
  cm::UpdateOptions options;
  if (!(local_tolerance > 0.0 && local_tolerance < 1.0))
    throw std::invalid_argument("Local tolerance " + std::to_string(local_tolerance) + ": allowed (0, 1)");
  options.tolerance = local_tolerance;
  options.flow_direction = cm::parse_flow_direction(flow_direction, "Flow direction");
  return std::make_unique<NanopowderAdapter>(model_file, options);
}
bool nanopowder_material_available() { return true; }

}  // namespace nanopress::fem
