#include "nanopress/dem/structure_analysis.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <numeric>
#include <queue>

namespace nanopress::dem {

StructureReport analyse_structure(const Particles& p, const PeriodicCell& cell, const NeighborList& list) {
  std::vector<std::pair<int, int>> contacts;
  for (std::size_t e = 0; e < list.size(); ++e)
    if (list.history[e].is_touching()) contacts.emplace_back(list.first[e], list.second[e]);
  return analyse_structure(p, cell, contacts);
}

StructureReport analyse_structure(const Particles& p, const PeriodicCell& cell,
                                  const std::vector<std::pair<int, int>>& contacts) {
  StructureReport rep;
  const std::size_t n = p.size();
  std::vector<std::vector<std::pair<int, Vec3>>> adjacency(n);  // partner, x_self - x_partner
  for (const auto& [i, j] : contacts) {
    const Vec3 r = cell.minimum_image({p.sx[i], p.sy[i], p.sz[i]}, {p.sx[j], p.sy[j], p.sz[j]});
    const double len = std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) rep.fabric[3 * a + b] += r[a] * r[b] / (len * len);
    ++rep.contacts;
    adjacency[i].push_back({j, r});
    adjacency[j].push_back({i, {-r[0], -r[1], -r[2]}});
  }
  if (rep.contacts) {
    double dev2 = 0.0;
    for (int k = 0; k < 9; ++k) {
      rep.fabric[k] /= double(rep.contacts);
      const double dev = rep.fabric[k] - (k % 4 == 0 ? 1.0 / 3.0 : 0.0);
      dev2 += dev * dev;
    }
    rep.fabric_anisotropy = std::sqrt(dev2);
  }
  rep.coordination = n ? 2.0 * double(rep.contacts) / double(n) : 0.0;

  // Components by breadth-first search with unwrapped positions; an edge that closes a loop
  // with a non-zero lattice offset shows the component wraps around the cell.
  std::vector<int> component(n, -1);
  std::vector<Vec3> unwrapped(n);
  std::size_t best_size = 0;
  int spanning = 0;
  for (std::size_t start = 0; start < n; ++start) {
    if (component[start] >= 0) continue;
    const int id = int(rep.clusters++);
    std::size_t size = 0;
    Eigen::Matrix3d wraps = Eigen::Matrix3d::Zero();
    std::queue<int> queue;
    queue.push(int(start));
    component[start] = id;
    unwrapped[start] = {p.sx[start] * cell.length[0], p.sy[start] * cell.length[1], p.sz[start] * cell.length[2]};
    while (!queue.empty()) {
      const int i = queue.front();
      queue.pop();
      ++size;
      for (const auto& [j, r] : adjacency[i]) {
        const Vec3 uj{unwrapped[i][0] - r[0], unwrapped[i][1] - r[1], unwrapped[i][2] - r[2]};
        if (component[j] < 0) {
          component[j] = id;
          unwrapped[j] = uj;
          queue.push(j);
        } else {
          Eigen::Vector3d k;
          for (int a = 0; a < 3; ++a) k[a] = std::nearbyint((uj[a] - unwrapped[j][a]) / cell.length[a]);
          wraps += k * k.transpose();
        }
      }
    }
    if (size > best_size) {
      best_size = size;
      Eigen::FullPivLU<Eigen::Matrix3d> lu(wraps);
      lu.setThreshold(1e-9);
      spanning = int(lu.rank());
    }
  }
  rep.largest_cluster = best_size;
  rep.spanning_dimensions = spanning;

  constexpr int blocks = 4;
  std::vector<double> counts(blocks * blocks * blocks, 0.0);
  auto block = [](double s) {
    s -= std::floor(s);
    return std::min(blocks - 1, int(s * blocks));
  };
  for (std::size_t i = 0; i < n; ++i) counts[(block(p.sz[i]) * blocks + block(p.sy[i])) * blocks + block(p.sx[i])] += 1.0;
  const double mean = double(n) / double(counts.size());
  double var = 0.0;
  for (double c : counts) var += (c - mean) * (c - mean);
  var /= double(counts.size());
  rep.density_cv = mean > 0 ? std::sqrt(var) / mean : 0.0;
  return rep;
}

}  // namespace nanopress::dem
