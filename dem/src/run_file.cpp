#include "nanopress/dem/run_file.hpp"

#include <algorithm>
#include <stdexcept>

#include "nanopress/dem/atomic_file.hpp"
#include "nanopress/dem/hdf5_io.hpp"

namespace nanopress::dem {

nlohmann::json settings_to_json(const CompactionSettings& s) {
  const Material& m = s.material;
  const RelaxationSettings& r = s.relaxation;
  return {
      {"process", s.process.name()},
      {"particles", s.particles},
      {"seed", s.seed},
      {"initial_density", s.initial_density},
      {"pmax_GPa", s.p_max},
      {"strain_step", s.strain_step},
      {"unload", s.unload},
      {"land_on_ends", s.land_on_ends},
      {"dense_step_factor", s.dense_step_factor},
      {"dense_density", s.dense_density},
      {"dilute_step_factor", s.dilute_step_factor},
      {"dilute_density", s.dilute_density},
      {"max_steps", s.max_steps},
      {"aggregation_step_dg", s.aggregation_step},
      {"skin_nm", s.skin},
      {"material",
       {{"diameter_nm", m.diameter}, {"young_GPa", m.young}, {"poisson", m.poisson},
        {"hamaker_nd03", m.hamaker_nd03}, {"alpha_d0_nm", m.alpha_d0}, {"epsilon_aJ", m.epsilon},
        {"friction", m.friction}, {"shear_strength_GPa", m.shear_strength},
        {"bond_compression_nm", m.bond_compression}, {"normal_law", to_string(m.normal_law)},
        {"tangential_law", to_string(m.tangential_law)}, {"bond_unloading", to_string(m.bond_unloading)},
        {"adhesion", m.adhesion}, {"tangential", m.tangential}, {"twisting", m.twisting},
        {"rolling", m.rolling}, {"bonds", m.bonds}, {"adhesion_cutoff_nm", m.adhesion_cutoff},
        {"adhesion_switch_width_nm", m.adhesion_switch_width}}},
      {"relaxation",
       {{"force_tolerance", r.force_tolerance}, {"torque_tolerance", r.torque_tolerance},
        {"max_iterations", r.max_iterations}, {"fire_dt_start", r.dt_start}, {"fire_dt_max", r.dt_max},
        {"fire_dt_min", r.dt_min}, {"fire_n_delay", r.n_delay}, {"fire_f_inc", r.f_inc},
        {"fire_f_dec", r.f_dec}, {"fire_alpha_start", r.alpha_start}, {"fire_f_alpha", r.f_alpha},
        {"rotational_inertia", r.rotational_inertia}, {"initial_fire_dt_max", s.initial_dt_max},
        {"fire_preconditioner", r.preconditioner == RelaxationSettings::Preconditioner::jacobi ? "jacobi" : "none"},
        {"fire_preconditioner_interval", r.preconditioner_interval}}},
  };
}

namespace {

void flatten_attributes(const h5::Object& loc, const nlohmann::json& j, const std::string& prefix) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string key = prefix.empty() ? it.key() : prefix + "." + it.key();
    if (it->is_object()) flatten_attributes(loc, *it, key);
    else if (it->is_string()) h5::attribute(loc, key, it->get<std::string>());
    else if (it->is_boolean()) h5::attribute(loc, key, it->get<bool>() ? 1.0 : 0.0);
    else h5::attribute(loc, key, it->get<double>());
  }
}

}  // namespace

void write_run_file(const std::string& path, const CompactionRun& run, const std::string& version) {
  AtomicFile atomic(path);
  {
    h5::Object file = h5::create_file(atomic.temporary_path());
    const nlohmann::json settings = settings_to_json(run.settings());
    h5::attribute(file, "nanopress_version", version);
    h5::attribute(file, "settings_json", settings.dump());
    h5::attribute(file, "complete", run.finished() ? 1.0 : 0.0);
    flatten_attributes(file, settings, "");

    {
      h5::Object curve = h5::create_group(file, "curve");
      const auto& cols = curve_columns();
      for (std::size_t k = 0; k < cols.size(); ++k) {
        std::vector<double> v;
        v.reserve(run.curve().size());
        for (const CurveRow& row : run.curve()) v.push_back(curve_value(row, k));
        h5::write(curve, cols[k].name, v, 1, cols[k].unit);
      }
      h5::attribute(curve, "phase_values", "0 = load, 1 = unload");
    }
    {
      const StructureReport& s = run.state().initial_structure;
      h5::Object g = h5::create_group(file, "initial_structure");
      h5::write(g, "fabric", std::vector<double>(s.fabric.begin(), s.fabric.end()), 3);
      h5::attribute(g, "fabric_anisotropy", s.fabric_anisotropy);
      h5::attribute(g, "coordination", s.coordination);
      h5::attribute(g, "clusters", double(s.clusters));
      h5::attribute(g, "largest_cluster", double(s.largest_cluster));
      h5::attribute(g, "spanning_dimensions", double(s.spanning_dimensions));
      h5::attribute(g, "density_cv_4x4x4", s.density_cv);
      h5::attribute(g, "aggregation_moves", double(run.state().aggregation_moves));
    }
    {
      const CompactionState& st = run.state();
      h5::Object g = h5::create_group(file, "driver");
      h5::attribute(g, "step", double(st.step));
      h5::attribute(g, "phase", double(st.phase));
      h5::write(g, "initial_length", std::vector<double>(st.initial_length.begin(), st.initial_length.end()), 1, "nm");
      h5::write(g, "last_stress", {st.last.p_x, st.last.p_y, st.last.p_z, st.last.p, st.last.tau}, 1, "GPa");
      h5::attribute(g, "elapsed_seconds", st.elapsed_seconds);
    }
    {
      const System& sys = run.system();
      const Particles& p = sys.particles;
      h5::Object g = h5::create_group(file, "state");
      h5::write(g, "cell_length", std::vector<double>(sys.cell.length.begin(), sys.cell.length.end()), 1, "nm");
      std::vector<double> s(3 * p.size()), x(3 * p.size());
      for (std::size_t i = 0; i < p.size(); ++i) {
        s[3 * i] = p.sx[i];
        s[3 * i + 1] = p.sy[i];
        s[3 * i + 2] = p.sz[i];
        for (int a = 0; a < 3; ++a) x[3 * i + a] = s[3 * i + a] * sys.cell.length[a];
      }
      h5::write(g, "reduced_positions", s, 3);
      std::vector<double> phi(3 * p.size());
      for (std::size_t i = 0; i < p.size(); ++i) {
        phi[3 * i] = p.phix[i];
        phi[3 * i + 1] = p.phiy[i];
        phi[3 * i + 2] = p.phiz[i];
      }
      h5::write(g, "rotations", phi, 3, "rad");
      h5::write(g, "positions", x, 3, "nm");
      // Only touching pairs carry history; the rest of the list is rebuilt on load.
      std::vector<std::int32_t> pairs;
      std::vector<double> hist;
      std::vector<std::uint32_t> flags;
      const NeighborList& l = sys.list;
      for (std::size_t e = 0; e < l.size(); ++e) {
        const ContactHistory& h = l.history[e];
        if (!h.flags) continue;
        pairs.push_back(l.first[e]);
        pairs.push_back(l.second[e]);
        const double v[12] = {h.r_prev[0], h.r_prev[1], h.r_prev[2], h.slide[0], h.slide[1], h.slide[2],
                              h.roll[0],   h.roll[1],   h.roll[2],   h.twist,    h.r_min,    0.0};
        hist.insert(hist.end(), v, v + 11);
        flags.push_back(h.flags);
      }
      h5::write(g, "contact_pairs", pairs, 2);
      h5::write(g, "contact_history", hist, 11);
      h5::write(g, "contact_flags", flags);
      h5::attribute(g, "contact_history_columns",
                    "r_prev_x,r_prev_y,r_prev_z [nm], slide_x,slide_y,slide_z [nm], roll_x,roll_y,roll_z [rad], "
                    "twist [rad], r_min [nm]");
      h5::attribute(g, "contact_flags_bits", "1 = touching, 2 = strong bond");
    }
  }
  atomic.commit();
}

void read_run_file(const std::string& path, CompactionRun& run) {
  h5::Object file = h5::open_file(path);
  const nlohmann::json saved_settings = nlohmann::json::parse(h5::read_attribute_string(file, "settings_json"));
  const nlohmann::json wanted = settings_to_json(run.settings());
  if (saved_settings != wanted) {
    const nlohmann::json diff = nlohmann::json::diff(saved_settings, wanted);
    throw std::runtime_error("'" + path + "' was written with other settings; differences: " + diff.dump());
  }
  std::vector<CurveRow> curve;
  {
    h5::Object g = h5::open_group(file, "curve");
    const auto& cols = curve_columns();
    for (std::size_t k = 0; k < cols.size(); ++k) {
      const std::vector<double> v = h5::read_doubles(g, cols[k].name);
      if (k == 0) curve.resize(v.size());
      if (v.size() != curve.size()) throw std::runtime_error("'" + path + "': curve columns differ in length");
      for (std::size_t r = 0; r < v.size(); ++r) set_curve_value(curve[r], k, v[r]);
    }
  }
  CompactionState st;
  {
    h5::Object g = h5::open_group(file, "driver");
    st.step = long(h5::read_attribute_double(g, "step"));
    st.phase = int(h5::read_attribute_double(g, "phase"));
    st.elapsed_seconds = h5::read_attribute_double(g, "elapsed_seconds");
    const auto len = h5::read_doubles(g, "initial_length");
    const auto last = h5::read_doubles(g, "last_stress");
    if (len.size() != 3 || last.size() != 5) throw std::runtime_error("'" + path + "': malformed /driver");
    st.initial_length = {len[0], len[1], len[2]};
    st.last = StressInvariants{last[0], last[1], last[2], last[3], last[4]};
  }
  {
    h5::Object g = h5::open_group(file, "initial_structure");
    StructureReport& s = st.initial_structure;
    const auto fabric = h5::read_doubles(g, "fabric");
    for (std::size_t k = 0; k < 9 && k < fabric.size(); ++k) s.fabric[k] = fabric[k];
    s.fabric_anisotropy = h5::read_attribute_double(g, "fabric_anisotropy");
    s.coordination = h5::read_attribute_double(g, "coordination");
    s.clusters = std::size_t(h5::read_attribute_double(g, "clusters"));
    s.largest_cluster = std::size_t(h5::read_attribute_double(g, "largest_cluster"));
    s.spanning_dimensions = int(h5::read_attribute_double(g, "spanning_dimensions"));
    s.density_cv = h5::read_attribute_double(g, "density_cv_4x4x4");
    st.aggregation_moves = long(h5::read_attribute_double(g, "aggregation_moves"));
  }
  h5::Object g = h5::open_group(file, "state");
  const auto len = h5::read_doubles(g, "cell_length");
  const auto s = h5::read_doubles(g, "reduced_positions");
  const auto phi = h5::read_doubles(g, "rotations");
  const auto pairs = h5::read_ints(g, "contact_pairs");
  const auto hist = h5::read_doubles(g, "contact_history");
  const auto flags = h5::read_uints(g, "contact_flags");
  const std::size_t n = s.size() / 3;
  if (len.size() != 3 || n != run.settings().particles || phi.size() != s.size() || pairs.size() != 2 * flags.size() ||
      hist.size() != 11 * flags.size())
    throw std::runtime_error("'" + path + "': malformed /state");
  Particles p;
  p.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    p.sx[i] = s[3 * i];
    p.sy[i] = s[3 * i + 1];
    p.sz[i] = s[3 * i + 2];
    p.phix[i] = phi[3 * i];
    p.phiy[i] = phi[3 * i + 1];
    p.phiz[i] = phi[3 * i + 2];
  }
  // Contact pairs only, each in the row that holds it now: files written before the cyclic
  // ownership rule (NeighborList::row_holds) hold every pair in row min(i, j).
  struct SavedPair {
    std::int32_t i, j;
    ContactHistory h;
  };
  std::vector<SavedPair> saved_pairs;
  saved_pairs.reserve(flags.size());
  for (std::size_t c = 0; c < flags.size(); ++c) {
    const int i = pairs[2 * c], j = pairs[2 * c + 1];
    if (i < 0 || j < 0 || i == j || std::size_t(i) >= n || std::size_t(j) >= n)
      throw std::runtime_error("'" + path + "': bad contact pair");
    ContactHistory h{};
    const double* v = &hist[11 * c];
    for (int a = 0; a < 3; ++a) {
      h.r_prev[a] = v[a];
      h.slide[a] = v[3 + a];
      h.roll[a] = v[6 + a];
    }
    h.twist = v[9];
    h.r_min = v[10];
    h.flags = flags[c];
    if (NeighborList::row_holds(std::size_t(i), std::size_t(j), n)) saved_pairs.push_back({i, j, h});
    else saved_pairs.push_back({j, i, h.reversed()});
  }
  std::sort(saved_pairs.begin(), saved_pairs.end(),
            [](const SavedPair& a, const SavedPair& b) { return a.i != b.i ? a.i < b.i : a.j < b.j; });
  NeighborList saved;
  saved.row_begin.assign(n + 1, 0);
  for (const SavedPair& sp : saved_pairs) {
    ++saved.row_begin[std::size_t(sp.i) + 1];
    saved.first.push_back(sp.i);
    saved.second.push_back(sp.j);
    saved.history.push_back(sp.h);
  }
  for (std::size_t i = 0; i < n; ++i) saved.row_begin[i + 1] += saved.row_begin[i];
  run.restore(st, std::move(curve), {len[0], len[1], len[2]}, std::move(p), std::move(saved));
}

}  // namespace nanopress::dem
