// The joint refinement (calibration_refine.cpp) started from a given model file instead of the
// sequential fit, on data/dem with calibrate's secant settings; with per_process_refinement.patch
// applied, REFINE_ONLY=<process> restricts the loss to one process and REFINE_SLOTS=<numbers> the
// refined numbers to those slots (docs/material.md, "What is left", the per-process item).
//
// build (from the repository root, after building the library with the patch):
//   g++ -O2 -march=native -std=c++17 -fopenmp -I constitutive/include -I common/include -I /usr/include/eigen3 \
//       benchmarks/prototypes/refine_diag.cpp build/constitutive/libnanopress_constitutive.a -lz -o refine_diag
// usage: refine_diag MODEL EVALUATIONS
// prints the loss and the mean share of loading rows within 2 SEM (at the refinement's strain
// step 0.001) before and after, then the refined numbers
#include <cstdio>
#include <cstdlib>

#include "nanopress/constitutive/calibration.hpp"
#include "nanopress/constitutive/calibration_data.hpp"
#include "nanopress/constitutive/model_parameters.hpp"

namespace cal = nanopress::constitutive::calibration;
using namespace nanopress::constitutive;

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s MODEL EVALUATIONS\n", argv[0]);
    return 2;
  }
  const ModelParameters m = read_model_file(argv[1]);
  cal::Settings s;
  s.flow_direction = FlowDirection::secant;
  s.refine_evaluations = std::atoi(argv[2]);
  s.refine_shear_shape = true;
  const cal::CampaignData data = cal::read_campaign("data/dem");
  const auto curves = cal::average_campaign(data, s.average);
  const cal::RefineFit f = cal::refine_jointly(curves, m, s);
  std::printf("unknowns %d evaluations %d loss %.4f -> %.4f within %.4f -> %.4f unloaded %d -> %d\n", f.unknowns,
              f.evaluations, f.loss_start, f.loss, f.within_start, f.within, f.unloaded_within_start, f.unloaded_within);
  const ModelParameters& r = f.fitted ? f.model : m;
  const double lo = r.yield.rho_plast_min, hi = r.yield.rho_plast_max;
  std::printf("fade %.4f %.4f lnk %.3f %.3f eta %.4f thr %.3f rec %.4f tau1 %.4f %.4f tau2 %.4f %.4f om %.4f %.4f\n",
              r.shear.fade_start, r.shear.fade_end, r.yield.ln_apex_steepness.at(lo), r.yield.ln_apex_steepness.at(hi),
              r.shear.eta, r.shear.threshold, r.shear.recovery_density, r.yield.tau1.at(lo), r.yield.tau1.at(hi),
              r.yield.tau2.at(lo), r.yield.tau2.at(hi), r.flow.omega1, r.flow.omega2);
  return 0;
}
