#pragma once
// Shared by the fuzz targets: a failed property is a finding, reported like a crash
// (message on stderr, then abort so that libFuzzer saves the input as crash-<sha1>).
#include <cstdio>
#include <cstdlib>
#include <string>

#define FUZZ_CHECK(cond, ...)                                                       \
  do {                                                                              \
    if (!(cond)) {                                                                  \
      std::fprintf(stderr, "fuzz property failed: %s (%s:%d)\n", #cond, __FILE__, __LINE__); \
      std::fprintf(stderr, __VA_ARGS__);                                            \
      std::fprintf(stderr, "\n");                                                   \
      std::abort();                                                                 \
    }                                                                               \
  } while (0)

inline bool fuzz_starts_with(const std::string& s, const std::string& prefix) { return s.rfind(prefix, 0) == 0; }
