#include <algorithm>
#include <cmath>
#include <set>

#include "nanopress/constitutive/calibration.hpp"

namespace nanopress::constitutive::calibration {

namespace {

/// splitmix64: a fixed, portable stream (std:: distributions differ between libraries).
struct Rng {
  std::uint64_t s;
  std::uint64_t next() {
    std::uint64_t z = (s += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  int below(int n) { return int(next() % std::uint64_t(n)); }
};

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double pos = q * double(v.size() - 1);
  const std::size_t i = std::size_t(std::floor(pos));
  const double w = pos - double(i);
  return i + 1 < v.size() ? v[i] + w * (v[i + 1] - v[i]) : v.back();
}

/// The replicates of bootstrap() and bootstrap_model(): `replicate_settings` fit each one, and
/// `collect` names the numbers whose intervals are taken.
BootstrapResult resample(const CampaignData& data, const Settings& s, const Settings& replicate_settings, int n,
                         std::uint64_t seed, std::vector<std::pair<std::string, double>> (*collect)(const Result&)) {
  BootstrapResult out;
  out.requested = n;
  std::map<std::string, std::vector<double>> samples;
  std::set<std::string> messages;
  for (int b = 0; b < n; ++b) {
    // One stream per replicate and process, keyed by the process tag: the draw never depends
    // on the order in which processes or files were listed.
    std::vector<std::vector<int>> picks(data.processes.size());
    for (std::size_t i = 0; i < data.processes.size(); ++i) {
      std::uint64_t h = seed * 0x100000001b3ULL + std::uint64_t(b);
      for (char c : data.processes[i].tag) h = (h ^ std::uint64_t(static_cast<unsigned char>(c))) * 0x100000001b3ULL;
      Rng rng{h};
      const int m = int(data.processes[i].runs.size());
      for (int k = 0; k < m; ++k) picks[i].push_back(rng.below(m));
    }
    try {
      const Result r = calibrate(average_campaign(data, s.average, &picks), replicate_settings);
      for (const auto& [name, v] : collect(r))
        if (std::isfinite(v)) samples[name].push_back(v);
      ++out.succeeded;
    } catch (const std::exception& e) {
      if (messages.size() < 20) messages.insert(e.what());
    }
  }
  out.failures.assign(messages.begin(), messages.end());
  const double a = (1.0 - out.level_percent / 100.0) / 2.0;
  for (auto& [name, v] : samples) {
    if (v.size() < 2) continue;
    Interval iv;
    iv.samples = int(v.size());
    iv.lo = percentile(v, a);
    iv.hi = percentile(v, 1.0 - a);
    double m = 0, ss = 0;
    for (double x : v) m += x;
    m /= double(v.size());
    for (double x : v) ss += (x - m) * (x - m);
    iv.sd = std::sqrt(ss / double(v.size() - 1));
    out.intervals[name] = iv;
  }
  return out;
}

}  // namespace

BootstrapResult bootstrap(const CampaignData& data, const Settings& s, int n, std::uint64_t seed) {
  // The reverse-loading fit runs the point driver on every sheared process (0.7 s; the rest of a
  // replicate, apex-steepness fit included, 1.1 s): the replicates leave it out, so yield.reverse
  // has no interval (docs/calibration.md).
  Settings replicate_settings = s;
  replicate_settings.reverse_loading = false;
  replicate_settings.refine_evaluations = 0;  // point runs again, hundreds of them
  replicate_settings.shear_hardening = false;  // the same: the point driver on every sheared process
  return resample(data, s, replicate_settings, n, seed, [](const Result& r) { return r.scalars(); });
}

BootstrapResult bootstrap_model(const CampaignData& data, const Settings& s, int n, std::uint64_t seed) {
  // the whole calibration per replicate: the shear hardening, reverse-loading and joint
  // refinement's numbers, which bootstrap() leaves out (about 45 s per replicate on data/dem)
  return resample(data, s, s, n, seed, [](const Result& r) { return r.model_scalars(); });
}

}  // namespace nanopress::constitutive::calibration
