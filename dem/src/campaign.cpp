#include "nanopress/dem/campaign.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

#include "nanopress/dem/process.hpp"

namespace nanopress::dem {

namespace {

long parse_long(const ParameterFile& f, const ParameterEntry& e, long lo, long hi) {
  char* end = nullptr;
  const long v = std::strtol(e.value.c_str(), &end, 10);
  if (e.value.empty() || *end != '\0' || v < lo || v > hi)
    throw std::invalid_argument(f.where(e) + "'" + e.key + "' = '" + e.value + "' must be an integer in [" +
                                std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return v;
}

double parse_double(const ParameterFile& f, const ParameterEntry& e, double lo, double hi) {
  char* end = nullptr;
  const double v = std::strtod(e.value.c_str(), &end);
  if (e.value.empty() || *end != '\0' || !(v > lo) || !(v <= hi))
    throw std::invalid_argument(f.where(e) + "'" + e.key + "' = '" + e.value + "' must be a number in (" +
                                std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return v;
}

std::string hostname() {
  char buf[256] = {0};
  ::gethostname(buf, sizeof buf - 1);
  return buf;
}

}  // namespace

bool path_exists(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0;
}

void make_directories(const std::string& path) {
  std::string partial;
  std::istringstream in(path);
  std::string part;
  if (!path.empty() && path[0] == '/') partial = "/";
  while (std::getline(in, part, '/')) {
    if (part.empty()) continue;
    partial += part + "/";
    if (::mkdir(partial.c_str(), 0777) != 0 && errno != EEXIST)
      throw std::runtime_error("cannot create directory '" + partial + "'");
  }
}

CampaignSpec read_campaign_file(const std::string& path) { return campaign_from_parameters(read_parameter_file(path)); }

CampaignSpec campaign_from_parameters(const ParameterFile& f) {
  const std::string& path = f.path;
  CampaignSpec s;
  s.source = path;
  bool have_processes = false;
  static const char* allowed =
      "processes, realizations, first seed, output directory, work directory, threads per run, density spacing, "
      "pressure spacing, and 'subsection dem run'";
  for (const ParameterEntry& e : f.entries) {
    if (e.section == "dem run") {
      s.run_options.push_back(e);
      continue;
    }
    if (!e.section.empty())
      throw std::invalid_argument(f.where(e) + "unknown subsection '" + e.section + "' (allowed: 'dem run')");
    if (e.key == "processes") {
      std::string text = e.value;
      std::replace(text.begin(), text.end(), ',', ' ');
      std::istringstream in(text);
      std::string p;
      while (in >> p) {
        if (p.find(':') == std::string::npos)
          throw std::invalid_argument(f.where(e) + "process '" + p + "' must be written kx:ky (e.g. 0:-0.3)");
        try {
          Process::parse(p);  // validates; the text itself is kept so no digit is lost
          s.processes.push_back(p);
        } catch (const std::invalid_argument& err) {
          throw std::invalid_argument(f.where(e) + "'processes': " + err.what());
        }
      }
      if (s.processes.empty()) throw std::invalid_argument(f.where(e) + "'processes' lists no process");
      // Each process must have runs of its own: the file names (and the averaged curve's name)
      // carry kx, ky to 6 significant digits, so two entries equal to that precision would
      // share curves, locks and checkpoints, and one would count as done because of the other.
      std::map<std::string, std::string> by_tag;  // file tag -> the process as written
      for (const std::string& q : s.processes) {
        const std::string tag = Process::parse(q).file_tag();
        const auto [it, fresh] = by_tag.emplace(tag, q);
        if (fresh) continue;
        if (it->second == q) throw std::invalid_argument(f.where(e) + "'processes': '" + q + "' is listed twice");
        throw std::invalid_argument(f.where(e) + "'processes': '" + it->second + "' and '" + q +
                                    "' name the same runs ('" + tag +
                                    "_seed<k>': file names keep kx, ky to 6 significant digits); list the process once");
      }
      have_processes = true;
    } else if (e.key == "realizations") {
      s.realizations = int(parse_long(f, e, 1, 1000));
    } else if (e.key == "first seed") {
      s.first_seed = std::uint64_t(parse_long(f, e, 1, 1L << 40));
    } else if (e.key == "output directory") {
      s.output_directory = e.value;
    } else if (e.key == "work directory") {
      s.work_directory = e.value;
    } else if (e.key == "threads per run") {
      s.threads_per_run = int(parse_long(f, e, 0, 1024));
    } else if (e.key == "density spacing") {
      s.density_spacing = parse_double(f, e, 0.0, 0.1);
    } else if (e.key == "pressure spacing") {
      s.pressure_spacing = parse_double(f, e, 0.0, 10.0);
    } else {
      throw std::invalid_argument(f.where(e) + "unknown key '" + e.key + "' (allowed: " + allowed + ")");
    }
  }
  if (!have_processes) throw std::invalid_argument(path + ": 'set processes = ...' is missing");
  if (s.output_directory.empty() || s.work_directory.empty())
    throw std::invalid_argument(path + ": 'output directory' and 'work directory' must not be empty");
  return s;
}

std::vector<CampaignTask> campaign_tasks(const CampaignSpec& spec) {
  std::vector<std::pair<double, CampaignTask>> ranked;
  for (const std::string& name : spec.processes) {
    const Process p = Process::parse(name);
    // steps to a given density scale with 1 / |volume strain per step| = 1 / (1 + kx + ky)
    const double cost = 1.0 / std::max(0.05, 1.0 + p.kappa_x + p.kappa_y);
    for (int k = 0; k < spec.realizations; ++k) {
      CampaignTask t;
      t.process = name;
      t.seed = spec.first_seed + std::uint64_t(k);
      t.tag = p.file_tag() + "_seed" + std::to_string(t.seed);
      ranked.push_back({cost, t});
    }
  }
  std::stable_sort(ranked.begin(), ranked.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  std::vector<CampaignTask> out;
  for (auto& r : ranked) out.push_back(r.second);
  return out;
}

CampaignPaths campaign_paths(const CampaignSpec& spec, const CampaignTask& task) {
  CampaignPaths p;
  p.curve = spec.output_directory + "/runs/" + task.tag + ".csv.gz";
  p.run_file = spec.work_directory + "/" + task.tag + ".h5";
  p.work_csv = spec.work_directory + "/" + task.tag + ".csv";
  p.lock = spec.work_directory + "/" + task.tag + ".lock";
  p.failed = spec.work_directory + "/" + task.tag + ".failed";
  return p;
}

bool try_lock(const std::string& path) {
  const std::string me = hostname() + " " + std::to_string(::getpid()) + "\n";
  for (int attempt = 0; attempt < 2; ++attempt) {
    const int fd = ::open(path.c_str(), O_CREAT | O_EXCL | O_WRONLY, 0644);
    if (fd >= 0) {
      const bool ok = ::write(fd, me.data(), me.size()) == ssize_t(me.size());
      ::close(fd);
      if (!ok) throw std::runtime_error("cannot write lock '" + path + "'");
      return true;
    }
    if (errno != EEXIST) throw std::runtime_error("cannot create lock '" + path + "'");
    std::ifstream in(path);
    std::string host;
    long pid = 0;
    in >> host >> pid;
    const bool dead_here = host == hostname() && pid > 0 && ::kill(pid_t(pid), 0) != 0 && errno == ESRCH;
    if (!dead_here) return false;
    std::remove(path.c_str());  // its owner was killed: take the run over (it resumes from its checkpoint)
  }
  return false;
}

void unlock(const std::string& path) { std::remove(path.c_str()); }

}  // namespace nanopress::dem
