#!/usr/bin/env bash
# The test suite under AddressSanitizer + UndefinedBehaviorSanitizer (NANOPRESS_SANITIZE=ON).
#
#   scripts/ci_sanitize.sh [CTEST ARGS ...]
#
# Environment: BUILD_DIR (default build-asan), JOBS (default nproc), TARGETS (build only these
# targets, e.g. "test_dem test_constitutive"; default everything, which includes the deal.II
# targets and takes long), OPT (optimisation flags, default "-O1 -g": asserts stay on, NDEBUG
# is not defined). The build type is Release because deal.II's setup macro knows only Debug and
# Release; OPT replaces Release's "-O3 -DNDEBUG".
# Quick variant, the non-deal.II unit tests only:
#   TARGETS="test_dem test_constitutive" scripts/ci_sanitize.sh -E '^(cli|fem)\.' -LE fem
# Any ASan or UBSan report fails the test that produced it (abort_on_error, halt_on_error);
# leaks are reported (detect_leaks=1) except the library-internal ones in scripts/lsan.supp.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build-asan}
JOBS=${JOBS:-$(nproc)}
OPT=${OPT:--O1 -g}
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS_RELEASE="$OPT" -DCMAKE_C_FLAGS_RELEASE="$OPT" \
  -DNANOPRESS_SANITIZE=ON -DNANOPRESS_NATIVE=OFF
if [ -n "${TARGETS:-}" ]; then
  # shellcheck disable=SC2086
  cmake --build "$BUILD_DIR" -j "$JOBS" --target $TARGETS
else
  cmake --build "$BUILD_DIR" -j "$JOBS"
fi
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:${ASAN_EXTRA_OPTIONS:-}"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
export LSAN_OPTIONS="suppressions=$PWD/scripts/lsan.supp:print_suppressions=0"
# OpenMPI under ASan: no shared-memory transport tricks, and run as root in containers
export OMPI_MCA_btl_vader_single_copy_mechanism=none OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
ctest --test-dir "$BUILD_DIR" --output-on-failure "$@"
