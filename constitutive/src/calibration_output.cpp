#include "nanopress/constitutive/calibration_output.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "nanopress/constitutive/elasticity.hpp"
#include "nanopress/common/atomic_write.hpp"

namespace nanopress::constitutive::calibration {

namespace {

using json = nlohmann::ordered_json;
const double nan_value = std::numeric_limits<double>::quiet_NaN();

std::string num(double v, const char* f = "%.6g") {
  if (!std::isfinite(v)) return "nan";
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

void write_file(const std::string& path, const std::string& text) { common::write_file_atomically(path, text); }

const Interval* find_interval(const BootstrapResult& b, const std::string& name) {
  auto it = b.intervals.find(name);
  return it == b.intervals.end() ? nullptr : &it->second;
}

json finite_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

}  // namespace

double paper_value(const std::string& n) {
  static const std::map<std::string, double> v = {
      {"k1_GPa", 10.987},         {"k2_GPa", 0.638},          {"k3", 5.744},
      {"tau1.c0", 2.40},          {"tau1.c1", -3.62},         {"tau2.c0", 0.51},
      {"tau2.c1", -0.42},         {"omega1", 0.9},            {"omega2", 1.0},
      {"1:1 drho_ela(pmax)", 0.1268}, {"1:1 rho_inf", 0.67},  {"0:-0.3 rho_inf", 0.72},
      {"1:1 drho_u", 0.145},      {"0:0 drho_u", 0.113},      {"0:0.5 rho(pmax)", 0.745}};
  auto it = v.find(n);
  return it == v.end() ? nan_value : it->second;
}

std::string fits_beyond_sequential(const Settings& s) {
  std::vector<std::string> f;
  if (s.shear_hardening) f.push_back("shear hardening");
  if (s.reverse_loading) f.push_back("reverse loading");
  if (s.refine_evaluations > 0) f.push_back("joint refinement");
  if (f.empty()) return "none";
  std::string out = f[0];
  for (std::size_t i = 1; i < f.size(); ++i) out += (i + 1 == f.size() ? " and " : ", ") + f[i];
  return out;
}

namespace {

/// provenance.confidence_intervals and model_confidence_intervals: each number with its interval
/// and sd where the bootstrap has one (and the paper's value, `with_paper`)
json interval_block(const char* method, const BootstrapResult& b, const std::vector<std::pair<std::string, double>>& values,
                    int seed, bool with_paper) {
  json ci;
  ci["method"] = method;
  ci["level_percent"] = b.level_percent;
  ci["replicates_requested"] = b.requested;
  ci["replicates_succeeded"] = b.succeeded;
  ci["seed"] = seed;
  json vals = json::object();
  for (const auto& [name, value] : values) {
    json e = {{"value", finite_or_null(value)}};
    if (const Interval* iv = find_interval(b, name)) e["interval"] = {iv->lo, iv->hi}, e["sd"] = iv->sd;
    const double pv = with_paper ? paper_value(name) : std::numeric_limits<double>::quiet_NaN();
    if (std::isfinite(pv)) e["paper"] = pv;
    vals[name] = e;
  }
  ci["values"] = vals;
  ci["failures"] = b.failures;
  return ci;
}

}  // namespace

std::string model_json(const Result& r, const BootstrapResult& b, const RunInfo& info) {
  const ModelParameters m = r.model();
  json j;
  j["format"] = "nanopress-model";
  j["version"] = 1;
  j["elastic"] = {{"law", "K_rho_eq15"},
                  {"k1_GPa", m.elastic.k1_GPa},
                  {"k2_GPa", m.elastic.k2_GPa},
                  {"k3", m.elastic.k3},
                  {"nu", {{"nu0", std::min(0.49, std::max(-0.99, m.elastic.nu0))}, {"nu1", m.elastic.nu1}}}};
  if (m.elastic.unload_softening())
    j["elastic"]["unloading"] = {
        {"g0", m.elastic.unload_g0},
        {"m", m.elastic.unload_m},
        {"level", m.elastic.unload_level == ElasticParameters::UnloadLevel::forward ? "forward" : "stress"}};
  j["yield"] = {{"interpolation", "pchip_log_p_a"},
                {"p_a_table", {{"rho_plast", m.yield.rho_plast}, {"p_a_GPa", m.yield.p_a_GPa}}},
                {"tau1", {{"c0", m.yield.tau1.c0}, {"c1", m.yield.tau1.c1}}},
                {"tau2", {{"c0", m.yield.tau2.c0}, {"c1", m.yield.tau2.c1}}},
                {"rho_plast_range", {m.yield.rho_plast_min, m.yield.rho_plast_max}}};
  if (m.yield.has_apex_steepness)
    j["yield"]["apex_steepness"] = {
        {"ln_k", {{"c0", m.yield.ln_apex_steepness.c0}, {"c1", m.yield.ln_apex_steepness.c1}}}};
  if (m.shear.active())
    j["yield"]["shear_hardening"] = {{"eta", m.shear.eta},
                                     {"threshold", m.shear.threshold},
                                     {"recovery_density", m.shear.recovery_density},
                                     {"fade_rho_plast", {m.shear.fade_start, m.shear.fade_end}},
                                     {"hardening_floor", m.shear.hardening_floor}};
  if (m.shear.path_in_force()) {
    const ShearPathMemory& pm = m.shear.path;
    j["yield"]["shear_hardening"]["path"] = {{"eta_ratio_slope", pm.eta_ratio_slope},
                                             {"eta_lode_slope", pm.eta_lode_slope},
                                             {"recovery_ratio_slope", pm.recovery_ratio_slope},
                                             {"reference_ratio", pm.reference_ratio},
                                             {"memory_strain", pm.memory_strain},
                                             {"ratio_max", pm.ratio_max}};
  }
  if (m.reverse.active())
    j["yield"]["reverse"] = {{"ratio", m.reverse.ratio},
                             {"memory_strain", m.reverse.memory_strain},
                             {"reference", m.reverse.reference == ReverseParameters::Reference::loading ? "loading" : "surface"}};
  j["flow"] = {{"omega1", m.flow.omega1},
               {"omega2", m.flow.omega2},
               {"clamp", {m.flow.omega_min, m.flow.omega_max}},
               {"tau_p_definition", m.flow.fitted_for_secant ? "secant_state" : "implicit_step_angle"}};
  j["tension"] = {{"cutoff_fraction_of_tip", m.tension.cutoff_fraction_of_tip}};
  json p;
  p["source"] = "nanopress calibrate (docs/calibration.md) from the DEM campaign in " + info.data_directory;
  p["notes"] =
      "K(rho) Eq. (12) fitted to the elastic probe (Eq. 9) of the processes in elastic_fit_processes; rho_plast by "
      "Eq. (13) with that K; p_a table = smoothed monotone rho_plast(p) of 1:1; tau1, tau2 per level by least squares on "
      "Eq. (14), then linear in rho_plast; omega by Eq. (21) with n = normal of the squared form, t = unit (dp, dtau) "
      "of the loading path, v = unit (-tr d eps^p, |dev d eps^p|) with Eq. (15); omega = omega1 - omega2 tau_p by "
      "least squares. elastic.unloading: g(s) = g0 + (1 - g0) s^m scales both moduli inside the surface (s = apex of the scaled "
      "level through the stress / p_a), fitted in rho to the relaxed unloading branch of 1:1. nu (law nu_rho only): straight line through nu_x of 0:0 (Eq. 11-a) above rho = 0.45.";
  if (r.refine.fitted)
    p["joint_refinement"] = {{"evaluations", r.refine.evaluations},
                             {"rounds", r.refine.rounds},
                             {"unknowns", r.refine.unknowns},
                             {"strain_step", r.refine.strain_step},
                             {"unload_weight", r.refine.unload_weight},
                             {"lateral_weight", r.refine.lateral_weight},
                             {"loss", {r.refine.loss_start, r.refine.loss}},
                             {"loading_rows_within_2sem", {r.refine.within_start, r.refine.within}},
                             {"unloaded_within_2sem", {r.refine.unloaded_within_start, r.refine.unloaded_within}},
                             {"note", "tau1, tau2, apex_steepness, shear_hardening.eta, omega1, omega2 and reverse.ratio (those "
                                      "the model has) moved together from the sequential fit's values (pairs: before, after)"}};
  p["data_directory"] = info.data_directory;
  p["campaign_version"] = info.campaign_version;
  p["processes"] = info.processes_realizations;
  if (!info.held_out_realizations.empty()) p["held_out_processes"] = info.held_out_realizations;
  p["elastic_fit_processes"] = r.K_processes;
  p["elastic_fit_excluded"] = r.K_excluded;
  p["levels_rho_plast"] = info.settings.levels;
  json res;
  res["elastic_K_rms_GPa"] = r.K.rms_GPa;
  json perp = json::object();
  for (const ProcessAnalysis& a : r.processes) perp[a.name] = finite_or_null(a.K_rms_GPa);
  res["elastic_K_rms_GPa_by_process"] = perp;
  json lev = json::array();
  for (const LevelFit& l : r.levels)
    lev.push_back({{"rho_plast", l.level}, {"p_a_GPa", l.p_a}, {"tau1", l.tau1}, {"tau2", l.tau2},
                   {"points", l.points}, {"tau_rms_GPa", l.rms_GPa}});
  res["yield_levels"] = lev;
  res["tau1_law_rms"] = r.tau1_law.rms;
  res["tau2_law_rms"] = r.tau2_law.rms;
  res["omega_law_rms"] = r.omega_law_rms;
  res["omega_law_from"] = r.omega_from_directions ? "flow directions" : "omega line";
  res["omega_from_flow_directions"] = {{"omega1", r.omega_directions.c0}, {"omega2", -r.omega_directions.c1},
                                       {"angle_rms_deg", r.omega_directions.rms}};
  res["omega_law_points"] = r.omega_law.points;
  json pts = json::array();
  for (const LevelPoint& q : r.points)
    pts.push_back({{"process", q.process}, {"rho_plast", q.level}, {"p_GPa", q.p}, {"tau_GPa", q.tau},
                   {"tau_residual_level_GPa", q.residual_level}, {"tau_residual_law_GPa", q.residual_law},
                   {"tau_p", q.has_flow ? json(q.tau_p) : json(nullptr)},
                   {"omega", q.has_flow ? json(q.omega) : json(nullptr)}});
  res["points"] = pts;
  p["fit_residuals"] = res;
  // the sequential fit's numbers beside the paper's, and (--bootstrap-model) the model file's own
  p["confidence_intervals"] = interval_block("percentile bootstrap over realizations, resampled with replacement per process",
                                             b, r.scalars(), info.bootstrap_seed, true);
  if (info.model_bootstrap.requested > 0) {
    const std::string method = "percentile bootstrap over realizations as confidence_intervals, each replicate the "
                               "whole calibration (fits beyond the sequential one: " +
                               fits_beyond_sequential(info.settings) + ")";
    p["model_confidence_intervals"] =
        interval_block(method.c_str(), info.model_bootstrap, r.model_scalars(), info.bootstrap_seed, false);
  }
  p["warnings"] = r.warnings;
  j["provenance"] = p;
  return j.dump(2) + "\n";
}

void write_tables(const Result& r, const BootstrapResult& b, const std::string& dir) {
  std::filesystem::create_directories(dir);
  std::ostringstream pr;
  pr << "process,kx,ky,in_K_fit,density,p,tau,p_x,p_y,p_z,K_probe,nu_x,nu_y,drho_ela,rho_plast,p_y_coaxial,eps_p_xx,eps_p_yy,"
        "eps_p_zz\n";
  for (const ProcessAnalysis& a : r.processes)
    for (std::size_t i = 0; i < a.density.size(); ++i)
      pr << a.name << ',' << num(a.kx) << ',' << num(a.ky) << ',' << int(a.in_K_fit) << ',' << num(a.density[i]) << ','
         << num(a.p[i]) << ',' << num(a.tau[i]) << ',' << num(a.p_x[i]) << ',' << num(a.p_y[i]) << ',' << num(a.p_z[i])
         << ',' << num(a.K_probe[i]) << ',' << num(a.nu_x[i]) << ',' << num(a.nu_y[i]) << ',' << num(a.drho_ela[i])
         << ',' << num(a.rho_plast[i]) << ',' << num(a.p_y_coaxial[i]) << ',' << num(a.eps_p_xx[i]) << ','
         << num(a.eps_p_yy[i]) << ',' << num(a.eps_p_zz[i]) << '\n';
  write_file(dir + "/processes.csv", pr.str());

  auto ci = [&](const std::string& name, std::ostringstream& o) {
    const Interval* iv = find_interval(b, name);
    o << ',' << (iv ? num(iv->lo) : "nan") << ',' << (iv ? num(iv->hi) : "nan");
  };
  std::ostringstream po;
  po << "process,rho_plast,density,p,p_lo,p_hi,tau,tau_lo,tau_hi,p_a,residual_level,residual_law,has_flow,v_e,v_g,n_p,"
        "n_t,t_p,t_t,tau_p,omega,omega_lo,omega_hi,p_y,p_y_coaxial,dpy_lo,dpy_hi\n";
  for (const LevelPoint& q : r.points) {
    char lv[32];
    std::snprintf(lv, sizeof lv, "%g", q.level);
    const std::string k = q.process + " @" + lv;
    po << q.process << ',' << num(q.level) << ',' << num(q.density) << ',' << num(q.p);
    ci(k + " p", po);
    po << ',' << num(q.tau);
    ci(k + " tau", po);
    po << ',' << num(q.p_a) << ',' << num(q.residual_level) << ',' << num(q.residual_law) << ',' << int(q.has_flow)
       << ',' << num(q.v[0]) << ',' << num(q.v[1]) << ',' << num(q.n[0]) << ',' << num(q.n[1]) << ',' << num(q.t[0])
       << ',' << num(q.t[1]) << ',' << (q.has_flow ? num(q.tau_p) : "nan") << ',' << (q.has_flow ? num(q.omega) : "nan");
    ci(k + " omega", po);
    po << ',' << num(q.p_y) << ',' << num(q.p_y_coaxial);
    ci(k + " p_y - p_y_ass", po);
    po << '\n';
  }
  write_file(dir + "/points.csv", po.str());

  std::ostringstream lo;
  lo << "rho_plast,p_a,tau1,tau1_lo,tau1_hi,tau2,tau2_lo,tau2_hi,tau1_law,tau2_law,points,rms,apex_k\n";
  for (const LevelFit& l : r.levels) {
    char lv[32];
    std::snprintf(lv, sizeof lv, "%g", l.level);
    const std::string k = std::string("level ") + lv;
    lo << num(l.level) << ',' << num(l.p_a) << ',' << num(l.tau1);
    ci(k + " tau1", lo);
    lo << ',' << num(l.tau2);
    ci(k + " tau2", lo);
    lo << ',' << num(r.tau1_law.c0 + r.tau1_law.c1 * l.level) << ',' << num(r.tau2_law.c0 + r.tau2_law.c1 * l.level)
       << ',' << l.points << ',' << num(l.rms_GPa) << ',' << num(r.apex_k(l.level)) << '\n';
  }
  write_file(dir + "/levels.csv", lo.str());

  std::ostringstream pa;
  pa << "rho_plast,p_a_GPa\n";
  for (std::size_t i = 0; i < r.pa_rho_plast.size(); ++i) pa << num(r.pa_rho_plast[i]) << ',' << num(r.pa_GPa[i]) << '\n';
  write_file(dir + "/pa_table.csv", pa.str());

  std::ostringstream co;
  co << "name,value,lo,hi,paper\n";
  for (const auto& [name, v] : r.scalars()) {
    co << '"' << name << "\"," << num(v);
    ci(name, co);
    co << ',' << num(paper_value(name)) << '\n';
  }
  write_file(dir + "/coefficients.csv", co.str());

  std::ostringstream kf;
  kf << "density,K_fit,K_paper\n";
  ElasticParameters ours, paper;
  ours.k1_GPa = r.K.k1_GPa, ours.k2_GPa = r.K.k2_GPa, ours.k3 = r.K.k3;
  for (int i = 0; i <= 100; ++i) {
    const double d = 0.25 + 0.55 * i / 100.0;
    kf << num(d) << ',' << num(bulk_modulus_GPa(ours, d)) << ',' << num(bulk_modulus_GPa(paper, d)) << '\n';
  }
  write_file(dir + "/k_fit.csv", kf.str());
}

std::string model_with_apex_table(const std::string& model_text, const std::vector<double>& rho_plast,
                                  const std::vector<double>& p_a_GPa, const std::string& data_directory,
                                  const std::string& campaign_version) {
  json j = json::parse(model_text);
  j["yield"]["p_a_table"] = {{"rho_plast", rho_plast}, {"p_a_GPa", p_a_GPa}};
  j["yield"]["rho_plast_range"] = {rho_plast.front(), rho_plast.back()};
  json& p = j["provenance"];
  const std::string old = p.contains("source") && p["source"].is_string() ? p["source"].get<std::string>() : "";
  const std::string source =
      "K(rho), tau1, tau2, omega1, omega2: Boltachev et al., Eqs. (12), (14), (22). p_a table: NOT from the "
      "paper: `nanopress calibrate --paper-model-out` from the 1:1 loading curve of " + data_directory +
      ", rho_plast by Eq. (13) with the paper's K(rho), smoothed and made monotone (docs/calibration.md)";
  p["source"] = source;
  // a refresh from the same kind of source keeps the notes as they are (they would nest)
  if (old != source) p["notes"] = "p_a table refreshed from " + data_directory + "; earlier source: " + old;
  p["p_a_data_directory"] = data_directory;
  p["p_a_campaign_version"] = campaign_version;
  return j.dump(2) + "\n";
}

}  // namespace nanopress::constitutive::calibration
