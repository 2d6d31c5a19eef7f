#pragma once
// Reductions whose result does not depend on the number of OpenMP threads: the index range is
// cut into fixed chunks, each chunk is summed in order, and the chunk sums are added in order.
// Thread-count independence of whole runs rests on this (tests/test_compaction.cpp).
#include <cstddef>
#include <vector>

namespace nanopress::dem {

inline constexpr std::size_t reduction_chunk = 256;

inline std::size_t chunk_count(std::size_t n) { return (n + reduction_chunk - 1) / reduction_chunk; }

/// Sums `Acc` objects produced per chunk by `body(begin, end, acc)`; Acc needs += and default init.
template <class Acc, class Body>
Acc chunked_reduce(std::size_t n, Body&& body) {
  const std::size_t chunks = chunk_count(n);
  std::vector<Acc> partial(chunks);
  // static, contiguous blocks of chunks: each thread keeps the particles whose rows it evaluates
  // in its own cache, the same ones the other per-particle loops (static over particles) update.
  // With dynamic chunks the rows moved between threads every iteration and the positions,
  // velocities and pair forces crossed between the cores' caches: two threads ran at the speed
  // of one (docs/performance.md). Which thread sums a chunk does not change the result.
#pragma omp parallel for schedule(static)
  for (std::size_t c = 0; c < chunks; ++c) {
    const std::size_t begin = c * reduction_chunk;
    const std::size_t end = std::min(n, begin + reduction_chunk);
    Acc local{};  // on this thread's stack: neighbouring chunks' sums would share cache lines
    body(begin, end, local);
    partial[c] = local;
  }
  Acc total{};
  for (const Acc& p : partial) total += p;
  return total;
}

}  // namespace nanopress::dem
