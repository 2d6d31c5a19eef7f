#include "nanopress/dem/neighbor_list.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>
#include <stdexcept>

namespace nanopress::dem {

namespace {

double wrap_unit(double s) {
  s -= std::floor(s);
  return s >= 1.0 ? 0.0 : s;  // floor can round 1 - 1e-17 up
}

struct CellGrid {
  int n[3];
  std::vector<std::int32_t> cell_begin, cell_particles;

  int index(int a, int b, int c) const { return (c * n[1] + b) * n[0] + a; }
};

}  // namespace

void NeighborList::build(const Particles& p, const PeriodicCell& cell, double cutoff, double skin) {
  const double reach = cutoff + skin;
  if (2.0 * reach >= cell.min_length()) {
    std::ostringstream msg;
    msg << "periodic cell edge " << cell.min_length() << " nm is shorter than twice the neighbour reach "
        << reach << " nm (cutoff + skin); use more particles or a smaller attraction cutoff";
    throw std::runtime_error(msg.str());
  }
  // Positions are never wrapped here: the physics must not depend on when the list was rebuilt
  // (checkpoint/resume reproduces runs bit for bit); only the cell index uses the wrapped value.
  const std::size_t n = p.size();

  CellGrid grid;
  for (int a = 0; a < 3; ++a) grid.n[a] = std::max(1, static_cast<int>(std::floor(cell.length[a] / reach)));
  const int ncells = grid.n[0] * grid.n[1] * grid.n[2];
  std::vector<std::int32_t> cell_of(n);
  std::vector<std::int32_t> count(ncells + 1, 0);
  const double* s[3] = {p.sx.data(), p.sy.data(), p.sz.data()};
  for (std::size_t i = 0; i < n; ++i) {
    int c[3];
    for (int a = 0; a < 3; ++a) c[a] = std::min(grid.n[a] - 1, static_cast<int>(wrap_unit(s[a][i]) * grid.n[a]));
    cell_of[i] = grid.index(c[0], c[1], c[2]);
    ++count[cell_of[i] + 1];
  }
  std::partial_sum(count.begin(), count.end(), count.begin());
  grid.cell_begin = count;
  grid.cell_particles.resize(n);
  {
    std::vector<std::int32_t> fill(grid.cell_begin.begin(), grid.cell_begin.end() - 1);
    for (std::size_t i = 0; i < n; ++i) grid.cell_particles[fill[cell_of[i]]++] = static_cast<std::int32_t>(i);
  }

  // Neighbour cell offsets, deduplicated when a direction has fewer than 3 cells.
  auto offsets_along = [&](int a) {
    std::vector<int> o;
    if (grid.n[a] >= 3) o = {-1, 0, 1};
    else if (grid.n[a] == 2) o = {0, 1};
    else o = {0};
    return o;
  };
  const auto ox = offsets_along(0), oy = offsets_along(1), oz = offsets_along(2);
  const double reach2 = reach * reach;

  // Two passes (count, fill) over rows so the list is identical whatever the thread count.
  std::vector<std::vector<std::int32_t>> rows(n);
#pragma omp parallel for schedule(dynamic, 64)
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 si{p.sx[i], p.sy[i], p.sz[i]};
    const int ci = cell_of[i];
    const int cx = ci % grid.n[0], cy = (ci / grid.n[0]) % grid.n[1], cz = ci / (grid.n[0] * grid.n[1]);
    auto& row = rows[i];
    row.clear();
    for (int dz : oz)
      for (int dy : oy)
        for (int dx : ox) {
          const int c = grid.index((cx + dx + grid.n[0]) % grid.n[0], (cy + dy + grid.n[1]) % grid.n[1],
                                   (cz + dz + grid.n[2]) % grid.n[2]);
          for (int k = grid.cell_begin[c]; k < grid.cell_begin[c + 1]; ++k) {
            const std::int32_t j = grid.cell_particles[k];
            if (static_cast<std::size_t>(j) == i || !row_holds(i, std::size_t(j), n)) continue;
            const Vec3 r = cell.minimum_image(si, {p.sx[j], p.sy[j], p.sz[j]});
            if (r[0] * r[0] + r[1] * r[1] + r[2] * r[2] < reach2) row.push_back(j);
          }
        }
    std::sort(row.begin(), row.end());
  }

  std::vector<std::int32_t> new_begin(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i) new_begin[i + 1] = new_begin[i] + static_cast<std::int32_t>(rows[i].size());
  const std::size_t m = static_cast<std::size_t>(new_begin[n]);
  std::vector<std::int32_t> new_first(m), new_second(m);
  std::vector<ContactHistory> new_history(m);
  const bool have_old = row_begin.size() == n + 1;
#pragma omp parallel for schedule(dynamic, 64)
  for (std::size_t i = 0; i < n; ++i) {
    std::int32_t e = new_begin[i];
    std::int32_t old = have_old ? row_begin[i] : 0;
    const std::int32_t old_end = have_old ? row_begin[i + 1] : 0;
    for (std::int32_t j : rows[i]) {
      new_first[e] = static_cast<std::int32_t>(i);
      new_second[e] = j;
      new_history[e].reset();
      while (old < old_end && second[old] < j) ++old;
      if (old < old_end && second[old] == j) new_history[e] = history[old];
      ++e;
    }
  }
  row_begin.swap(new_begin);
  first.swap(new_first);
  second.swap(new_second);
  history.swap(new_history);

  as_second_begin.assign(n + 1, 0);
  for (std::int32_t j : second) ++as_second_begin[j + 1];
  std::partial_sum(as_second_begin.begin(), as_second_begin.end(), as_second_begin.begin());
  as_second_entry.resize(m);
  {
    std::vector<std::int32_t> fill(as_second_begin.begin(), as_second_begin.end() - 1);
    for (std::size_t e = 0; e < m; ++e) as_second_entry[fill[second[e]]++] = static_cast<std::int32_t>(e);
  }

  ref_sx_ = p.sx;
  ref_sy_ = p.sy;
  ref_sz_ = p.sz;
  ref_length_ = cell.length;
  cutoff_ = cutoff;
  skin_ = skin;
  ++builds_;
}

NeighborList::DisplacementLimit NeighborList::displacement_limit(const Particles& p, const PeriodicCell& cell) const {
  DisplacementLimit lim;
  if (ref_sx_.size() != p.size()) return lim;
  double lambda_min = 1.0;
  for (int a = 0; a < 3; ++a) lambda_min = std::min(lambda_min, cell.length[a] / ref_length_[a]);
  const double allowed = 0.5 * (lambda_min * (cutoff_ + skin_) - cutoff_);
  if (allowed <= 0.0) return lim;
  lim.always = false;
  lim.allowed2 = allowed * allowed;
  for (int a = 0; a < 3; ++a) lim.length[a] = cell.length[a];
  lim.ref[0] = ref_sx_.data();
  lim.ref[1] = ref_sy_.data();
  lim.ref[2] = ref_sz_.data();
  return lim;
}

bool NeighborList::needs_rebuild(const Particles& p, const PeriodicCell& cell) const {
  const DisplacementLimit lim = displacement_limit(p, cell);
  if (lim.always) return true;
  const std::size_t n = p.size();
  int bad = 0;
#pragma omp parallel for reduction(| : bad) schedule(static)
  for (std::size_t i = 0; i < n; ++i) bad |= lim.exceeded(i, p.sx[i], p.sy[i], p.sz[i]) ? 1 : 0;
  return bad != 0;
}

}  // namespace nanopress::dem
