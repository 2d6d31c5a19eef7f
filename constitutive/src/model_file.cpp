// Model file reader: strict (unknown keys are errors, so a misspelt key cannot silently fall
// back to a default) and explicit about ranges.
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <stdexcept>

#include "nanopress/constitutive/model_parameters.hpp"

namespace nanopress::constitutive {

namespace {

using nlohmann::json;

struct Reader {
  std::string name;

  [[noreturn]] void fail(const std::string& key, const std::string& why) const {
    throw std::invalid_argument(name + ": " + key + " " + why);
  }

  void only_keys(const json& obj, const std::string& where, const std::set<std::string>& allowed) const {
    if (!obj.is_object()) fail(where, "must be an object");
    for (auto it = obj.begin(); it != obj.end(); ++it)
      if (!allowed.count(it.key())) {
        std::string list;
        for (const std::string& a : allowed) list += (list.empty() ? "" : ", ") + a;
        fail(where.empty() ? it.key() : where + "." + it.key(), "is not a known key (allowed: " + list + ")");
      }
  }

  const json& need(const json& obj, const std::string& where, const std::string& key) const {
    if (!obj.contains(key)) fail(where + "." + key, "is missing");
    return obj.at(key);
  }

  double number(const json& obj, const std::string& where, const std::string& key, double lo, double hi,
                bool required = true, double fallback = 0.0) const {
    if (!obj.contains(key)) {
      if (required) fail(where + "." + key, "is missing");
      return fallback;
    }
    const json& v = obj.at(key);
    if (!v.is_number()) fail(where + "." + key, "must be a number");
    const double x = v.get<double>();
    if (!std::isfinite(x) || x < lo || x > hi) {
      std::ostringstream s;
      s << "= " << x << " is out of range [" << lo << ", " << hi << "]";
      fail(where + "." + key, s.str());
    }
    return x;
  }

  std::vector<double> numbers(const json& obj, const std::string& where, const std::string& key) const {
    const json& v = need(obj, where, key);
    if (!v.is_array() || v.empty()) fail(where + "." + key, "must be a non-empty array of numbers");
    std::vector<double> out;
    for (const json& e : v) {
      if (!e.is_number() || !std::isfinite(e.get<double>())) fail(where + "." + key, "must hold finite numbers only");
      out.push_back(e.get<double>());
    }
    return out;
  }

  LinearLaw linear(const json& obj, const std::string& where, const std::string& key) const {
    const json& v = need(obj, where, key);
    const std::string w = where + "." + key;
    only_keys(v, w, {"c0", "c1"});
    return {number(v, w, "c0", -1e3, 1e3), number(v, w, "c1", -1e3, 1e3)};
  }
};

}  // namespace

void ModelParameters::validate() const {
  const Reader r{file.empty() ? std::string("model") : file};
  const YieldParameters& y = yield;
  if (y.rho_plast.size() != y.p_a_GPa.size())
    r.fail("yield.p_a_table", "must have as many p_a_GPa as rho_plast values");
  if (y.rho_plast.size() < 2) r.fail("yield.p_a_table", "needs at least 2 points");
  for (std::size_t k = 0; k < y.rho_plast.size(); ++k) {
    if (!(y.rho_plast[k] > 0.0 && y.rho_plast[k] < 1.0)) r.fail("yield.p_a_table.rho_plast", "values must lie in (0, 1)");
    if (!(y.p_a_GPa[k] > 0.0)) r.fail("yield.p_a_table.p_a_GPa", "values must be > 0 (p_a is interpolated in log p_a)");
    if (k > 0 && !(y.rho_plast[k] > y.rho_plast[k - 1]))
      r.fail("yield.p_a_table", "must be increasing in rho_plast (entry " + std::to_string(k) + ")");
    if (k > 0 && !(y.p_a_GPa[k] > y.p_a_GPa[k - 1]))
      r.fail("yield.p_a_table", "p_a_GPa must be increasing with rho_plast (entry " + std::to_string(k) + ")");
  }
  if (!(y.rho_plast_min < y.rho_plast_max)) r.fail("yield.rho_plast_range", "must be [min, max] with min < max");
  for (double rp : {y.rho_plast_min, y.rho_plast_max}) {
    if (!(y.tau1.at(rp) > 0.0))
      r.fail("yield.tau1", "must be > 0 over yield.rho_plast_range (Eq. 14 would exclude the stress-free state)");
    if (!(y.tau2.at(rp) > 0.0)) r.fail("yield.tau2", "must be > 0 over yield.rho_plast_range");
    if (y.has_apex_steepness && !(y.apex_steepness(rp) <= 200.0))
      r.fail("yield.apex_steepness.ln_k", "must give k = exp(c0 + c1 rho_plast) <= 200 over yield.rho_plast_range");
  }
  if (!(flow.omega_min >= 0.0 && flow.omega_min < flow.omega_max && flow.omega_max <= 1.0))
    r.fail("flow.clamp", "must be [lo, hi] with 0 <= lo < hi <= 1");
  if (!(flow.omega2 > 0.0)) r.fail("flow.omega2", "must be > 0");
  if (!(tension.cutoff_fraction_of_tip >= 0.0 && tension.cutoff_fraction_of_tip < 1.0))
    r.fail("tension.cutoff_fraction_of_tip", "must lie in [0, 1)");
  if (!(elastic.k1_GPa >= 0.0 && elastic.k2_GPa >= 0.0 && elastic.k1_GPa + elastic.k2_GPa > 0.0))
    r.fail("elastic.k1_GPa", "and k2_GPa must be >= 0 and not both 0");
  // the same ranges as the reader's, for models built in code (calibration, tests, the API)
  if (!(elastic.unload_g0 >= 0.01 && elastic.unload_g0 <= 1.0))
    r.fail("elastic.unloading.g0", "must lie in [0.01, 1]");
  if (!(elastic.unload_m >= 0.01 && elastic.unload_m <= 10.0))
    r.fail("elastic.unloading.m", "must lie in [0.01, 10]");
  if (!(reverse.ratio >= 0.02 && reverse.ratio <= 1.0)) r.fail("yield.reverse.ratio", "must lie in [0.02, 1]");
  if (!(reverse.memory_strain >= 1e-4 && reverse.memory_strain <= 10.0))
    r.fail("yield.reverse.memory_strain", "must lie in [1e-4, 10]");
  if (!(shear.eta >= 0.0 && shear.eta <= 100.0)) r.fail("yield.shear_hardening.eta", "must lie in [0, 100]");
  if (!(shear.threshold >= 0.0 && shear.threshold <= 100.0))
    r.fail("yield.shear_hardening.threshold", "must lie in [0, 100]");
  if (!(shear.eta * shear.threshold <= 0.4))
    r.fail("yield.shear_hardening.threshold", "eta x threshold must be at most 0.4 (the saturation bound)");
  if (shear.path.present) {
    const ShearPathMemory& pm = shear.path;
    const std::string k = "yield.shear_hardening.path.";
    if (!(std::fabs(pm.eta_ratio_slope) <= 5.0)) r.fail(k + "eta_ratio_slope", "must lie in [-5, 5]");
    if (!(std::fabs(pm.eta_lode_slope) <= 2.0)) r.fail(k + "eta_lode_slope", "must lie in [-2, 2]");
    if (!(std::fabs(pm.recovery_ratio_slope) <= 5.0)) r.fail(k + "recovery_ratio_slope", "must lie in [-5, 5]");
    if (!(pm.ratio_max >= 0.1 && pm.ratio_max <= 10.0)) r.fail(k + "ratio_max", "must lie in [0.1, 10]");
    if (!(pm.reference_ratio >= 0.0 && pm.reference_ratio <= pm.ratio_max))
      r.fail(k + "reference_ratio", "must lie in [0, ratio_max]");
    if (!(pm.memory_strain >= 1e-4 && pm.memory_strain <= 10.0)) r.fail(k + "memory_strain", "must lie in [1e-4, 10]");
    if (!(shear.eta * pm.eta_factor_max() * shear.threshold <= 0.4))
      r.fail(k + "eta_ratio_slope",
             "with eta_lode_slope: the largest eta they give (at psi = 0 or ratio_max, |l| = 1) x threshold must be at "
             "most 0.4 (the saturation bound)");
    if (!(shear.recovery_density * pm.recovery_factor_min() >= 1e-3))
      r.fail(k + "recovery_ratio_slope", "the least recovery density it gives must be at least 0.001");
  }
  if (!(shear.recovery_density >= 1e-3 && shear.recovery_density <= 1.0))
    r.fail("yield.shear_hardening.recovery_density", "must lie in [0.001, 1]");
  if (!(shear.fade_start > 0.0 && shear.fade_start + 0.01 <= shear.fade_end && shear.fade_end < 1.0))
    r.fail("yield.shear_hardening.fade_rho_plast", "must be [a, b] with 0 < a, a + 0.01 <= b < 1");
  if (!(shear.hardening_floor >= 0.05 && shear.hardening_floor <= 0.5))
    r.fail("yield.shear_hardening.hardening_floor", "must lie in [0.05, 0.5]");
}

ModelParameters parse_model_json(const std::string& text, const std::string& name) {
  const Reader r{name};
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {  // parse_error, and out_of_range for a number like 1e400
    throw std::invalid_argument(name + ": not valid JSON: " + e.what());
  }
  ModelParameters m;
  m.file = name;
  r.only_keys(j, "", {"format", "version", "elastic", "yield", "flow", "tension", "provenance"});
  if (j.contains("format") && j.at("format") != "nanopress-model")
    r.fail("format", "must be \"nanopress-model\"");
  if (j.contains("version") && j.at("version") != 1)
    r.fail("version", "= " + j.at("version").dump() + " is not supported (allowed: 1)");

  const json& e = r.need(j, "", "elastic");
  r.only_keys(e, "elastic", {"law", "k1_GPa", "k2_GPa", "k3", "nu", "unloading"});
  std::string law = "K_rho_eq15";
  if (e.contains("law")) {
    if (!e.at("law").is_string()) r.fail("elastic.law", "must be a string (allowed: K_rho_eq15, nu_rho)");
    law = e.at("law").get<std::string>();
  }
  if (law == "K_rho_eq15") m.elastic.law = ElasticLaw::k_rho_eq15;
  else if (law == "nu_rho") m.elastic.law = ElasticLaw::nu_rho;
  else r.fail("elastic.law", "= \"" + law + "\" is unknown (allowed: K_rho_eq15, nu_rho)");
  m.elastic.k1_GPa = r.number(e, "elastic", "k1_GPa", 0.0, 1e4);
  m.elastic.k2_GPa = r.number(e, "elastic", "k2_GPa", 0.0, 1e4);
  m.elastic.k3 = r.number(e, "elastic", "k3", -50.0, 50.0);
  if (e.contains("nu")) {
    const json& nu = e.at("nu");
    r.only_keys(nu, "elastic.nu", {"nu0", "nu1"});
    m.elastic.nu0 = r.number(nu, "elastic.nu", "nu0", -0.99, 0.49);
    m.elastic.nu1 = r.number(nu, "elastic.nu", "nu1", -10.0, 10.0, false, 0.0);
  } else if (m.elastic.law == ElasticLaw::nu_rho) {
    r.fail("elastic.nu", "is required for law nu_rho");
  }
  if (e.contains("unloading")) {
    const json& u = e.at("unloading");
    r.only_keys(u, "elastic.unloading", {"g0", "m", "level"});
    m.elastic.unload_g0 = r.number(u, "elastic.unloading", "g0", 0.01, 1.0);
    m.elastic.unload_m = r.number(u, "elastic.unloading", "m", 0.01, 10.0);
    if (u.contains("level")) {
      const json& lv = u.at("level");
      const std::string level = lv.is_string() ? lv.get<std::string>() : std::string();
      if (level == "stress") m.elastic.unload_level = ElasticParameters::UnloadLevel::stress;
      else if (level == "forward") m.elastic.unload_level = ElasticParameters::UnloadLevel::forward;
      else r.fail("elastic.unloading.level", "= " + lv.dump() + " is unknown (allowed: \"stress\", \"forward\")");
    }
  }

  const json& y = r.need(j, "", "yield");
  r.only_keys(y, "yield",
              {"p_a_table", "tau1", "tau2", "rho_plast_range", "interpolation", "reverse", "apex_steepness", "shear_hardening"});
  if (y.contains("interpolation") && y.at("interpolation") != "pchip_log_p_a")
    r.fail("yield.interpolation", "must be \"pchip_log_p_a\" (the only one implemented)");
  const json& tab = r.need(y, "yield", "p_a_table");
  r.only_keys(tab, "yield.p_a_table", {"rho_plast", "p_a_GPa"});
  m.yield.rho_plast = r.numbers(tab, "yield.p_a_table", "rho_plast");
  m.yield.p_a_GPa = r.numbers(tab, "yield.p_a_table", "p_a_GPa");
  m.yield.tau1 = r.linear(y, "yield", "tau1");
  m.yield.tau2 = r.linear(y, "yield", "tau2");
  const std::vector<double> range = r.numbers(y, "yield", "rho_plast_range");
  if (range.size() != 2) r.fail("yield.rho_plast_range", "must be [min, max]");
  m.yield.rho_plast_min = range[0];
  m.yield.rho_plast_max = range[1];
  if (y.contains("apex_steepness")) {
    const json& as = y.at("apex_steepness");
    r.only_keys(as, "yield.apex_steepness", {"ln_k"});
    m.yield.has_apex_steepness = true;
    m.yield.ln_apex_steepness = r.linear(as, "yield.apex_steepness", "ln_k");
  }
  if (y.contains("reverse")) {
    const json& rv = y.at("reverse");
    r.only_keys(rv, "yield.reverse", {"ratio", "memory_strain", "reference"});
    if (rv.contains("reference")) {
      const json& ref = rv.at("reference");
      if (ref == "surface") m.reverse.reference = ReverseParameters::Reference::surface;
      else if (ref == "loading") m.reverse.reference = ReverseParameters::Reference::loading;
      else r.fail("yield.reverse.reference", "= " + ref.dump() + " is unknown (allowed: \"surface\", \"loading\")");
    }
    m.reverse.ratio = r.number(rv, "yield.reverse", "ratio", 0.02, 1.0);
    m.reverse.memory_strain = r.number(rv, "yield.reverse", "memory_strain", 1e-4, 10.0);
  }
  if (y.contains("shear_hardening")) {
    const json& sh = y.at("shear_hardening");
    r.only_keys(sh, "yield.shear_hardening",
                {"eta", "threshold", "recovery_density", "fade_rho_plast", "hardening_floor", "path"});
    m.shear.eta = r.number(sh, "yield.shear_hardening", "eta", 0.0, 100.0);
    if (sh.contains("threshold")) m.shear.threshold = r.number(sh, "yield.shear_hardening", "threshold", 0.0, 100.0);
    if (sh.contains("recovery_density"))
      m.shear.recovery_density = r.number(sh, "yield.shear_hardening", "recovery_density", 1e-3, 1.0);
    if (sh.contains("hardening_floor"))
      m.shear.hardening_floor = r.number(sh, "yield.shear_hardening", "hardening_floor", 0.05, 0.5);
    if (sh.contains("fade_rho_plast")) {
      const std::vector<double> fade = r.numbers(sh, "yield.shear_hardening", "fade_rho_plast");
      if (fade.size() != 2 || !(fade[0] > 0.0 && fade[0] + 0.01 <= fade[1] && fade[1] < 1.0))
        r.fail("yield.shear_hardening.fade_rho_plast", "must be [a, b] with 0 < a, a + 0.01 <= b < 1");
      m.shear.fade_start = fade[0];
      m.shear.fade_end = fade[1];
    }
    if (sh.contains("path")) {
      const json& pj = sh.at("path");
      const std::string k = "yield.shear_hardening.path";
      r.only_keys(pj, k,
                  {"eta_ratio_slope", "eta_lode_slope", "recovery_ratio_slope", "reference_ratio", "memory_strain",
                   "ratio_max"});
      ShearPathMemory& pm = m.shear.path;
      pm.present = true;
      if (pj.contains("eta_ratio_slope")) pm.eta_ratio_slope = r.number(pj, k, "eta_ratio_slope", -5.0, 5.0);
      if (pj.contains("eta_lode_slope")) pm.eta_lode_slope = r.number(pj, k, "eta_lode_slope", -2.0, 2.0);
      if (pj.contains("recovery_ratio_slope"))
        pm.recovery_ratio_slope = r.number(pj, k, "recovery_ratio_slope", -5.0, 5.0);
      if (pj.contains("ratio_max")) pm.ratio_max = r.number(pj, k, "ratio_max", 0.1, 10.0);
      if (pj.contains("reference_ratio")) pm.reference_ratio = r.number(pj, k, "reference_ratio", 0.0, pm.ratio_max);
      if (pj.contains("memory_strain")) pm.memory_strain = r.number(pj, k, "memory_strain", 1e-4, 10.0);
    }
  }

  const json& f = r.need(j, "", "flow");
  r.only_keys(f, "flow", {"omega1", "omega2", "clamp", "tau_p_definition"});
  if (f.contains("tau_p_definition")) {
    const json& d = f.at("tau_p_definition");
    if (d != "implicit_step_angle" && d != "secant_state")
      r.fail("flow.tau_p_definition", "must be \"implicit_step_angle\" or \"secant_state\" (docs/material.md)");
    m.flow.fitted_for_secant = d == "secant_state";
  }
  m.flow.omega1 = r.number(f, "flow", "omega1", -10.0, 10.0);
  m.flow.omega2 = r.number(f, "flow", "omega2", -10.0, 10.0);
  if (f.contains("clamp")) {
    const std::vector<double> c = r.numbers(f, "flow", "clamp");
    if (c.size() != 2) r.fail("flow.clamp", "must be [lo, hi]");
    m.flow.omega_min = c[0];
    m.flow.omega_max = c[1];
  }
  if (j.contains("tension")) {
    const json& t = j.at("tension");
    r.only_keys(t, "tension", {"cutoff_fraction_of_tip"});
    m.tension.cutoff_fraction_of_tip = r.number(t, "tension", "cutoff_fraction_of_tip", 0.0, 0.999999);
  }
  if (j.contains("provenance")) {
    const json& p = j.at("provenance");
    if (!p.is_object()) r.fail("provenance", "must be an object");
    if (p.contains("source")) m.source = p.at("source").dump();
    if (p.contains("notes")) m.notes = p.at("notes").dump();
  }
  m.validate();
  return m;
}

ModelParameters read_model_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("model file '" + path + "' cannot be read");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_model_json(ss.str(), path);
}

}  // namespace nanopress::constitutive
