#pragma once
// Structural checks of a packing: contact fabric (isotropy), clusters and whether the
// largest one spans the periodic cell (connectedness), homogeneity of the particle count.
#include <array>
#include <vector>

#include "nanopress/dem/neighbor_list.hpp"

namespace nanopress::dem {

struct StructureReport {
  std::array<double, 9> fabric{};  ///< <n n> over contacts; I/3 for an isotropic packing
  double fabric_anisotropy = 0;    ///< |fabric - I/3| (Frobenius)
  std::size_t contacts = 0;
  double coordination = 0;         ///< 2 contacts / N
  std::size_t clusters = 0;        ///< connected components through touching contacts
  std::size_t largest_cluster = 0;
  int spanning_dimensions = 0;     ///< rank of the largest cluster's wrapping vectors (3: spans the cell)
  double density_cv = 0;           ///< coefficient of variation of particle counts in 4x4x4 sub-cells
};

/// Uses the list's touching flags (evaluate the system first).
StructureReport analyse_structure(const Particles& p, const PeriodicCell& cell, const NeighborList& list);
/// Same, for an explicit set of contacts (e.g. the sticking events of the aggregation).
StructureReport analyse_structure(const Particles& p, const PeriodicCell& cell,
                                  const std::vector<std::pair<int, int>>& contacts);

}  // namespace nanopress::dem
