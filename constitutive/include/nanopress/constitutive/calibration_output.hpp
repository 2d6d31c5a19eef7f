#pragma once
// What `nanopress calibrate` writes: the model file (the material's schema plus a provenance
// block), CSV tables for scripts/calibration_figures.py, and the generated report.
#include <string>
#include <vector>

#include "nanopress/constitutive/calibration.hpp"
#include "nanopress/constitutive/calibration_validation.hpp"

namespace nanopress::constitutive::calibration {

struct RunInfo {
  std::string data_directory;
  std::string campaign_version;  ///< README version line
  std::string command;           ///< the command line, for the report
  std::vector<std::string> processes_realizations;  ///< "0:0 (3)", the processes fitted
  std::vector<std::string> held_out_realizations;  ///< the processes left out of every fit, checked only
  Settings settings;
  int bootstrap_seed = 0;
  /// `calibrate --bootstrap-model`: the whole calibration per replicate (bootstrap_model());
  /// requested 0 where not run
  BootstrapResult model_bootstrap;
  std::vector<ValidationRow> validation;  ///< the calibrated material along the DEM processes
  std::string validation_note;            ///< why there is none
};

/// The paper's value for a scalar name of Result::scalars(), or NaN where it reports none.
double paper_value(const std::string& name);

/// The fits beyond the sequential one that `s` runs ("shear hardening, reverse loading and joint
/// refinement", the subset asked for, or "none"): what a bootstrap_model() replicate includes.
std::string fits_beyond_sequential(const Settings& s);

/// JSON text of the model file; readable by read_model_file().
std::string model_json(const Result& r, const BootstrapResult& b, const RunInfo& info);

/// CSV tables into `dir` (created): processes.csv, points.csv, levels.csv, pa_table.csv,
/// coefficients.csv, k_fit.csv.
void write_tables(const Result& r, const BootstrapResult& b, const std::string& dir);

/// Markdown report (docs/calibration.md); `figures_rel` is the figure folder relative to it.
std::string report_markdown(const Result& r, const BootstrapResult& b, const RunInfo& info,
                            const std::string& model_path, const std::string& figures_rel);

/// A model file's JSON text with its p_a table (and rho_plast_range) replaced, marked in its
/// provenance as taken from the "1:1" curve of `data_directory`; all other fields as they were.
std::string model_with_apex_table(const std::string& model_text, const std::vector<double>& rho_plast,
                                  const std::vector<double>& p_a_GPa, const std::string& data_directory,
                                  const std::string& campaign_version);

}  // namespace nanopress::constitutive::calibration
