#pragma once
// The calibrated material run along each DEM process (nanopress point's driver) against the
// averaged DEM curve: the check that the model file reproduces the data it came from.
#include <string>
#include <vector>

#include "nanopress/constitutive/calibration.hpp"

namespace nanopress::constitutive::calibration {

struct ValidationRow {
  std::string process;
  double rho_pmax_dem = 0, rho_pmax_model = 0;          ///< density at p_z = p_max
  double rho_unloaded_dem = 0, rho_unloaded_model = 0;  ///< density after unloading to p_z = 0
  double tau_pmax_dem = 0, tau_pmax_model = 0;          ///< [GPa]
  std::string error;  ///< non-empty where the material failed along the path
  bool held_out = false;  ///< a process the calibration left out (`calibrate --hold-out`)
};

/// Each process from the averaged curve's first density, stress free, strain step `strain_step`.
std::vector<ValidationRow> validate_against_dem(const ModelParameters& model, const std::vector<ProcessCurve>& curves,
                                                double p_max_GPa, double strain_step,
                                                FlowDirection flow = FlowDirection::implicit);

}  // namespace nanopress::constitutive::calibration
