#pragma once
// Cell list + Verlet list (half list, i < j) in a deforming periodic cell. The list holds every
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
  /// Entries of particle i are [row_begin[i], row_begin[i+1]); partners sorted ascending, all > i.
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
