#include "nanopress/dem/aggregation.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "nanopress/dem/random.hpp"

namespace nanopress::dem {

namespace {

/// Uniform grid over the cubic cell for overlap and collision queries during aggregation.
class Grid {
 public:
  Grid(double box, double min_cell) : box_(box) {
    n_ = std::max(1, static_cast<int>(std::floor(box / min_cell)));
    cells_.resize(std::size_t(n_) * n_ * n_);
    for (int o = -1; o <= 1; ++o) offsets_.push_back(o);
    if (n_ < 3) offsets_ = n_ == 2 ? std::vector<int>{0, 1} : std::vector<int>{0};
  }
  int cell_of(const Vec3& x) const {
    int c[3];
    for (int a = 0; a < 3; ++a) c[a] = std::min(n_ - 1, static_cast<int>(x[a] / box_ * n_));
    return (c[2] * n_ + c[1]) * n_ + c[0];
  }
  void insert(int particle, int cell) { cells_[cell].push_back(particle); }
  void remove(int particle, int cell) {
    auto& v = cells_[cell];
    v.erase(std::find(v.begin(), v.end(), particle));
  }
  template <class F>
  void for_neighbours(int cell, F&& f) const {
    const int cx = cell % n_, cy = (cell / n_) % n_, cz = cell / (n_ * n_);
    for (int dz : offsets_)
      for (int dy : offsets_)
        for (int dx : offsets_) {
          const int c = (((cz + dz + n_) % n_) * n_ + (cy + dy + n_) % n_) * n_ + (cx + dx + n_) % n_;
          for (int q : cells_[c]) f(q);
        }
  }

 private:
  double box_;
  int n_;
  std::vector<std::vector<int>> cells_;
  std::vector<int> offsets_;
};

double wrap(double x, double box) {
  x -= box * std::floor(x / box);
  return x >= box ? 0.0 : x;
}

}  // namespace

AggregationResult aggregate(const AggregationSettings& s, Particles& p, PeriodicCell& cell) {
  if (s.particles < 2) throw std::invalid_argument("aggregation needs at least 2 particles");
  if (!(s.density > 0.0 && s.density < 0.35))
    throw std::invalid_argument("aggregation density must lie in (0, 0.35) (random sequential addition)");
  const double d = s.diameter;
  const std::size_t n = s.particles;
  const double box = std::cbrt(M_PI / 6.0 * double(n) * d * d * d / s.density);
  cell.length = {box, box, box};
  const double step = s.step * d;
  if (2.0 * (d + step) >= box) throw std::runtime_error("aggregation: too few particles for the cell");

  Random rng(s.seed);
  Grid grid(box, d + step);
  std::vector<Vec3> x(n);
  std::vector<int> cell_of(n);
  auto image = [box](double v) { return v - box * std::nearbyint(v / box); };

  // 1. random sequential addition
  for (std::size_t i = 0; i < n; ++i) {
    for (long attempt = 0;; ++attempt) {
      if (attempt > 100000) throw std::runtime_error("aggregation: random sequential addition jammed");
      const Vec3 c{rng.uniform() * box, rng.uniform() * box, rng.uniform() * box};
      bool overlap = false;
      grid.for_neighbours(grid.cell_of(c), [&](int q) {
        const double dx = image(c[0] - x[q][0]), dy = image(c[1] - x[q][1]), dz = image(c[2] - x[q][2]);
        overlap |= dx * dx + dy * dy + dz * dz < d * d;
      });
      if (!overlap) {
        x[i] = c;
        cell_of[i] = grid.cell_of(c);
        grid.insert(int(i), cell_of[i]);
        break;
      }
    }
  }

  // 2. cluster-cluster aggregation
  std::vector<int> cluster_of(n);
  std::vector<std::vector<int>> members(n);
  std::vector<int> active(n);
  std::vector<int> active_pos(n);
  for (std::size_t i = 0; i < n; ++i) {
    cluster_of[i] = int(i);
    members[i] = {int(i)};
    active[i] = int(i);
    active_pos[i] = int(i);
  }
  AggregationResult result;
  while (active.size() > 1) {
    if (++result.moves > s.max_moves) throw std::runtime_error("aggregation: did not finish within max_moves");
    const int c = active[rng.below(active.size())];
    Vec3 u;
    rng.direction(u[0], u[1], u[2]);
    double t_hit = step;
    int hit_a = -1, hit_q = -1;
    for (int a : members[c]) {
      grid.for_neighbours(cell_of[a], [&](int q) {
        if (cluster_of[q] == c) return;
        const double r[3] = {image(x[a][0] - x[q][0]), image(x[a][1] - x[q][1]), image(x[a][2] - x[q][2])};
        const double b = r[0] * u[0] + r[1] * u[1] + r[2] * u[2];
        if (b >= 0.0) return;  // moving apart
        const double c0 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2] - d * d;
        const double disc = b * b - c0;
        if (disc < 0.0) return;
        const double t = std::max(0.0, -b - std::sqrt(disc));
        if (t < t_hit) {
          t_hit = t;
          hit_a = a;
          hit_q = q;
        }
      });
    }
    for (int a : members[c]) {
      for (int k = 0; k < 3; ++k) x[a][k] = wrap(x[a][k] + t_hit * u[k], box);
      const int nc = grid.cell_of(x[a]);
      if (nc != cell_of[a]) {
        grid.remove(a, cell_of[a]);
        grid.insert(a, nc);
        cell_of[a] = nc;
      }
    }
    if (hit_a < 0) continue;
    result.bonds.emplace_back(hit_a, hit_q);
    int keep = cluster_of[hit_q], gone = c;
    if (members[keep].size() < members[gone].size()) std::swap(keep, gone);
    for (int q : members[gone]) cluster_of[q] = keep;
    members[keep].insert(members[keep].end(), members[gone].begin(), members[gone].end());
    members[gone].clear();
    members[gone].shrink_to_fit();
    const int pos = active_pos[gone];
    active[pos] = active.back();
    active_pos[active[pos]] = pos;
    active.pop_back();
  }

  // 3. Labels in cell order (z slowest, cells of one diameter): a relabelling, the structure is
  // the same. Compaction is nearly affine, so neighbours keep nearby indices for the whole run:
  // a thread's block of rows (static schedule, the same block in every per-particle loop) reads
  // and writes mostly its own particles. In generation order (random in space) every thread read
  // the positions the other had just written, and two threads ran at the speed of one
  // (docs/performance.md).
  std::vector<int> order(n);
  {
    const Grid by_diameter(box, d);
    std::vector<int> key(n);
    for (std::size_t i = 0; i < n; ++i) key[i] = by_diameter.cell_of(x[i]), order[i] = int(i);
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return key[a] < key[b]; });
  }
  std::vector<int> label(n);
  for (std::size_t k = 0; k < n; ++k) label[order[k]] = int(k);
  for (auto& [a, b] : result.bonds) a = label[a], b = label[b];
  p.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const Vec3& xi = x[order[k]];
    p.sx[k] = xi[0] / box;
    p.sy[k] = xi[1] / box;
    p.sz[k] = xi[2] / box;
  }
  return result;
}

}  // namespace nanopress::dem
