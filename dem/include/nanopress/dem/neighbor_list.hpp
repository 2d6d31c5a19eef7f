#pragma once
// Cell list + Verlet list (half list) in a deforming periodic cell. The list holds every
// pair closer than cutoff + skin at build time; it stays valid while
//   lambda_min (cutoff + skin) - 2 max|u_nonaffine| >= cutoff,
// lambda_min being the smallest edge stretch since the build. Contact histories live beside
// the entries and are carried over by a sorted merge at each rebuild.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "nanopress/dem/contact_history.hpp"
#include "nanopress/dem/particles.hpp"
#include "nanopress/dem/periodic_cell.hpp"

namespace nanopress::dem {

class NeighborList {
 public:
  /// Which row holds the pair {i, j} of an n-particle list: row i iff j follows i by less than
  /// half the particles, counted cyclically (ties go to the smaller index). The plain rule
  /// "row min(i, j)" loaded the first rows with every pair that crosses the periodic boundary
  /// of the cell-ordered labels, and the first thread's rows held 56 % of the pairs (the two
  /// threads' shares of the pair kernel differed by 1.3x). Cyclically, each block of rows holds
  /// its own pairs plus those across its upper end, whichever block it is. Depends on the labels
  /// and n only, so a pair never changes rows between rebuilds and its history keeps its sign.
  static bool row_holds(std::size_t i, std::size_t j, std::size_t n) {
    const std::size_t ahead = j >= i ? j - i : j + n - i;
    return 2 * ahead < n || (2 * ahead == n && i < j);
  }

  /// Entries of particle i are [row_begin[i], row_begin[i+1]); partners j with row_holds(i, j),
  /// sorted ascending.
  std::vector<std::int32_t> row_begin;
  std::vector<std::int32_t> first;     ///< i of each entry
  std::vector<std::int32_t> second;    ///< j of each entry
  std::vector<ContactHistory> history;
  /// Transposed index: entries in which particle j is the second member, grouped by j, sorted by i.
  std::vector<std::int32_t> as_second_begin;
  std::vector<std::int32_t> as_second_entry;

  std::size_t size() const { return second.size(); }

  /// Rebuilds from the particles' positions, keeping the histories of pairs still listed.
  /// Throws std::runtime_error if the cell is too small for the cutoff.
  void build(const Particles& p, const PeriodicCell& cell, double cutoff, double skin);
  /// True if some pair closer than `cutoff` may be missing from the list.
  bool needs_rebuild(const Particles& p, const PeriodicCell& cell) const;

  /// The test behind needs_rebuild, one particle at a time, so that a loop that moves the
  /// particles can check each one where it moves it (no separate pass over the positions).
  struct DisplacementLimit {
    bool always = true;  ///< the cell stretched past the skin or the list is stale: rebuild anyway
    double allowed2 = 0.0;
    double length[3] = {0.0, 0.0, 0.0};
    const double* ref[3] = {nullptr, nullptr, nullptr};
    /// True if particle i, at reduced position (sx, sy, sz), moved too far since the build.
    bool exceeded(std::size_t i, double sx, double sy, double sz) const {
      const double dx = (sx - ref[0][i]) * length[0], dy = (sy - ref[1][i]) * length[1],
                   dz = (sz - ref[2][i]) * length[2];
      return dx * dx + dy * dy + dz * dz > allowed2;
    }
  };
  /// Valid while the cell keeps its shape (the relaxation's fixed cell).
  DisplacementLimit displacement_limit(const Particles& p, const PeriodicCell& cell) const;

  std::size_t builds() const { return builds_; }
  double cutoff() const { return cutoff_; }
  double skin() const { return skin_; }

 private:
  std::vector<double> ref_sx_, ref_sy_, ref_sz_;
  Vec3 ref_length_{};
  double cutoff_ = 0.0, skin_ = 0.0;
  std::size_t builds_ = 0;
};

}  // namespace nanopress::dem
