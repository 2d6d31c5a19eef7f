// The joint refinement of a calibrated model (calibration_refine.cpp): from a perturbed start it
// finds its way back to the material that made the curves, and it never leaves a start it cannot
// improve on.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>
#include <utility>

#include "nanopress/constitutive/calibration.hpp"
#include "nanopress/constitutive/material.hpp"
#include "nanopress/constitutive/model_parameters.hpp"
#include "nanopress/constitutive/point_driver.hpp"

using namespace nanopress::constitutive;

namespace {

/// the curves of a calibrated model (tests/data/model_refine_truth.json: data/models/calibrated.json
/// of session 20, pinned) along four sheared processes and 1:1 (from its fill,
/// to 1 GPa and back, d eps 0.002), with error bars of 1 % of p_z and 5e-4 in density
std::vector<calibration::ProcessCurve> synthetic_campaign(const ModelParameters& truth) {
  PointSettings st;
  st.density0 = 0.30, st.p_max = 1.0, st.strain_step = 0.002;
  const NanopowderMaterial mat(truth);
  std::vector<calibration::ProcessCurve> curves;
  for (auto [kx, ky] : {std::pair{0.0, 0.0}, {0.0, 1.0}, {0.5, 1.0}, {0.0, -0.2}, {1.0, 1.0}}) {
    st.process.kappa_x = kx, st.process.kappa_y = ky;
    calibration::ProcessCurve c;
    c.kx = kx, c.ky = ky;
    c.name = st.process.name();
    auto& cols = c.avg.columns;
    for (const char* n : {"phase", "density", "p_x", "p_y", "p_z", "density_sem", "p_x_sem", "p_y_sem", "p_z_sem"})
      c.avg.add(n);
    for (const PointRow& r : run_point(mat, st)) {
      cols["phase"].push_back(r.phase);
      cols["density"].push_back(r.density);
      for (const auto& [name, v] : {std::pair{"p_x", r.p_x}, {"p_y", r.p_y}, {"p_z", r.p_z}}) {
        cols[name].push_back(v);
        cols[std::string(name) + "_sem"].push_back(0.01 * std::fabs(v));
      }
      cols["density_sem"].push_back(5e-4);
    }
    curves.push_back(c);
  }
  return curves;
}

calibration::Settings refine_settings(int evaluations) {
  calibration::Settings s;
  s.refine_evaluations = evaluations;
  s.refine_strain_step = 0.002;
  return s;
}

}  // namespace

TEST_CASE("joint refinement: from a perturbed start back to the material that made the curves",
          "[calibration][refine]") {
  const ModelParameters truth = read_model_file(std::string(NANOPRESS_SOURCE_DIR) + "/tests/data/model_refine_truth.json");
  const std::vector<calibration::ProcessCurve> curves = synthetic_campaign(truth);
  ModelParameters start = truth;
  start.yield.tau1 = {1.1 * truth.yield.tau1.c0, 1.1 * truth.yield.tau1.c1};
  start.yield.tau2 = {1.1 * truth.yield.tau2.c0, 1.1 * truth.yield.tau2.c1};
  start.shear.eta *= 1.3;
  start.flow.omega1 += 0.05;
  start.reverse.ratio *= 1.2;
  const calibration::RefineFit f = calibration::refine_jointly(curves, start, refine_settings(1500));
  INFO("loss " << f.loss_start << " -> " << f.loss << " within " << f.within_start << " -> " << f.within
               << ", unloaded " << f.unloaded_within_start << " -> " << f.unloaded_within << " of " << f.processes
               << ", " << f.evaluations << " evaluations, " << f.rounds << " rounds; eta " << f.model.shear.eta << " ratio "
               << f.model.reverse.ratio << " omega1 " << f.model.flow.omega1);
  REQUIRE(f.fitted);
  CHECK(f.unknowns == 10);
  CHECK(f.processes == 4);  // 1:1 is no sheared process
  CHECK(f.evaluations <= 1500);
  CHECK(f.refused + f.failed < f.evaluations);
  // the start misses most rows by several error bars; the refined model meets nearly all of them
  CHECK(f.within_start < 0.5);
  CHECK(f.within == 1.0);
  CHECK(f.loss < 0.01 * f.loss_start);
  CHECK(f.unloaded_within == 4);
  // eta comes back; the ratio, omega1 and the split of the surface into tau1 and tau2 are
  // determined only as far as the error bars go (measured: ratio 0.175 for 0.207, omega1 0.641
  // for 0.596, the loss at 1.6 with every row and end within 2 SEM), so they are not checked
  // against the truth
  CHECK(f.model.shear.eta == Approx(truth.shear.eta).epsilon(0.05));
}

TEST_CASE("joint refinement: the material's own model is kept, and off means off", "[calibration][refine]") {
  const ModelParameters truth = read_model_file(std::string(NANOPRESS_SOURCE_DIR) + "/tests/data/model_refine_truth.json");
  const std::vector<calibration::ProcessCurve> curves = synthetic_campaign(truth);
  // at the truth every row is met: the loss is that of less than one row one error bar off
  // (measured 0.19), and the refinement can only lower it
  const calibration::RefineFit at_truth = calibration::refine_jointly(curves, truth, refine_settings(60));
  INFO("loss " << at_truth.loss_start << " -> " << at_truth.loss);
  CHECK(at_truth.loss_start < 0.5);
  CHECK(at_truth.within_start == 1.0);
  CHECK(at_truth.unloaded_within_start == 4);
  CHECK(at_truth.evaluations <= 60);
  if (at_truth.fitted) CHECK(at_truth.loss <= at_truth.loss_start);
  // the lateral stresses in the loss as well: at the truth they are met too
  calibration::Settings lateral = refine_settings(20);
  lateral.refine_lateral_weight = 1.0;
  const calibration::RefineFit with_lateral = calibration::refine_jointly(curves, truth, lateral);
  CHECK(with_lateral.loss_start < 1.5);
  // and from a start whose surface is 10 % too large the lateral rows add to the loss
  ModelParameters larger = truth;
  larger.yield.tau1 = {1.1 * truth.yield.tau1.c0, 1.1 * truth.yield.tau1.c1};
  larger.yield.tau2 = {1.1 * truth.yield.tau2.c0, 1.1 * truth.yield.tau2.c1};
  const double only_pz = calibration::refine_jointly(curves, larger, refine_settings(1)).loss_start;
  CHECK(calibration::refine_jointly(curves, larger, lateral).loss_start > 1.5 * only_pz);
  // with the shear hardening's held numbers as well: fourteen unknowns, the budget kept
  calibration::Settings shape = refine_settings(30);
  shape.refine_shear_shape = true;
  const calibration::RefineFit with_shape = calibration::refine_jointly(curves, truth, shape);
  CHECK(with_shape.unknowns == 14);
  CHECK(with_shape.evaluations <= 30);
  if (with_shape.fitted) CHECK(with_shape.loss <= with_shape.loss_start);
  const calibration::RefineFit off = calibration::refine_jointly(curves, truth, refine_settings(0));
  CHECK_FALSE(off.fitted);
  CHECK(off.evaluations == 0);
  // a model without shear hardening and reverse loading: only its surface and omega move
  ModelParameters plain = truth;
  plain.shear = ShearHardening{};
  plain.reverse = ReverseParameters{};
  const calibration::RefineFit p = calibration::refine_jointly(curves, plain, refine_settings(40));
  CHECK(p.unknowns == 8);
  CHECK(p.evaluations == 40);
  if (p.fitted) {
    CHECK(p.model.shear.eta == 0.0);
    CHECK(p.model.reverse.ratio == 1.0);
    CHECK(p.loss < p.loss_start);
  }
}
