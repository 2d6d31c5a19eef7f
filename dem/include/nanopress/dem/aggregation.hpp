#pragma once
// Initial structure: a connected, isotropic, homogeneous periodic cluster at density rho0.
// Procedure (the paper's ref. [16] is not available; docs/dem.md explains the choice):
//  1. random sequential addition of N non-overlapping spheres in a cubic periodic cell;
//  2. cluster-cluster aggregation: a randomly chosen cluster (every cluster equally likely)
//     translates rigidly by a random isotropic step; if it would touch another particle on the
//     way it stops at first contact and the two clusters merge; until one cluster remains.
// The contacts are made at r = d_g exactly; relaxation afterwards pulls them to equilibrium.
#include <cstdint>
#include <utility>
#include <vector>

#include "nanopress/dem/particles.hpp"
#include "nanopress/dem/periodic_cell.hpp"

namespace nanopress::dem {

struct AggregationSettings {
  std::size_t particles = 4000;
  double density = 0.24;
  double diameter = 10.0;
  double step = 0.5;          ///< random-walk step of a cluster [d_g]
  std::uint64_t seed = 1;
  long max_moves = 50000000;  ///< safety stop
};

struct AggregationResult {
  long moves = 0;
  std::vector<std::pair<int, int>> bonds;  ///< the N-1 sticking contacts of the aggregation tree
};

/// Fills `p` (reduced coordinates) and `cell`; throws std::runtime_error if it cannot finish.
AggregationResult aggregate(const AggregationSettings& s, Particles& p, PeriodicCell& cell);

}  // namespace nanopress::dem
