#!/usr/bin/env bash
# Build the libFuzzer targets (fuzz/, clang, ASan + UBSan) and run each for a bounded time.
#
#   scripts/fuzz.sh [SECONDS_PER_TARGET] [TARGET ...]      (default 60 s, every target)
#
# Environment: BUILD_DIR (default build-fuzz), JOBS (build parallelism, default nproc),
# FUZZ_WORKERS (parallel fuzzing jobs per target, default 1), FUZZ_KEEP_GOING=1 (fork mode: go on
# after a crash and collect every finding of the time slot), CC/CXX (default clang/clang++).
# The corpus grows in $BUILD_DIR/corpus/<target> (seeded from fuzz/corpus/<target>, which is
# only read); crashing inputs land in $BUILD_DIR/artifacts/<target>/, logs in $BUILD_DIR/logs/.
# Before fuzzing, every input in fuzz/regressions/<target>/ (what once crashed it) is replayed.
# Prints executions, coverage and findings per target; exits 1 if any target found a crash,
# leak, timeout or out-of-memory input, 2 if the build failed.
set -uo pipefail
cd "$(dirname "$0")/.."
SECONDS_PER_TARGET=${1:-60}
shift $(( $# > 0 ? 1 : 0 ))
BUILD_DIR=${BUILD_DIR:-build-fuzz}
JOBS=${JOBS:-$(nproc)}
FUZZ_WORKERS=${FUZZ_WORKERS:-1}
ALL_TARGETS=(fuzz_parameter_file fuzz_campaign_file fuzz_model_file fuzz_input_file fuzz_return_mapping)
TARGETS=("$@")
[ ${#TARGETS[@]} -eq 0 ] && TARGETS=("${ALL_TARGETS[@]}")
declare -A DICT=([fuzz_parameter_file]=parameter_file [fuzz_campaign_file]=campaign_file
                 [fuzz_model_file]=model_file [fuzz_input_file]=input_file)

if ! cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release -DNANOPRESS_NATIVE=OFF -DNANOPRESS_FUZZ=ON \
      -DBUILD_TESTING=OFF -DCMAKE_C_COMPILER="${CC:-clang}" -DCMAKE_CXX_COMPILER="${CXX:-clang++}" \
      > "$BUILD_DIR.configure.log" 2>&1; then
  cat "$BUILD_DIR.configure.log"; echo "fuzz.sh: configure failed"; exit 2
fi
rm -f "$BUILD_DIR.configure.log"
if ! cmake --build "$BUILD_DIR" -j "$JOBS" --target "${TARGETS[@]}"; then
  echo "fuzz.sh: build failed"; exit 2
fi

mkdir -p "$BUILD_DIR/logs"
status=0
summary=()
for t in "${TARGETS[@]}"; do
  corpus="$BUILD_DIR/corpus/$t" artifacts="$BUILD_DIR/artifacts/$t"
  mkdir -p "$corpus" "$artifacts"
  log="$BUILD_DIR/logs/$t.log"
  before=$(find "$artifacts" -type f | wc -l)
  args=(-max_total_time="$SECONDS_PER_TARGET" -timeout=20 -rss_limit_mb=2048 -max_len=8192 -print_final_stats=1
        -artifact_prefix="$artifacts/")
  [ -n "${DICT[$t]:-}" ] && args+=(-dict="fuzz/dict/${DICT[$t]}.dict")
  if [ "$FUZZ_WORKERS" -gt 1 ] || [ "${FUZZ_KEEP_GOING:-0}" = 1 ]; then
    args+=(-fork="$FUZZ_WORKERS" -ignore_crashes=1 -ignore_timeouts=1 -ignore_ooms=1)
  fi
  # first the inputs that once crashed it (fuzz/regressions/<target>/): each must now pass
  if compgen -G "fuzz/regressions/$t/*" > /dev/null; then
    if ! "$BUILD_DIR/fuzz/$t" fuzz/regressions/$t/* > "$BUILD_DIR/logs/$t.regressions.log" 2>&1; then
      echo "$t: a regression input fails again, see $BUILD_DIR/logs/$t.regressions.log"
      summary+=("$t: REGRESSION (fuzz/regressions/$t)")
      status=1
      continue
    fi
    echo "$t: $(ls fuzz/regressions/$t | wc -l) regression input(s) pass"
  fi
  echo "== $t: ${SECONDS_PER_TARGET} s"
  ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1} UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1} \
    "$BUILD_DIR/fuzz/$t" "${args[@]}" "$corpus" "fuzz/corpus/$t" > "$log" 2>&1
  rc=$?
  runs=$(grep -oE 'Done [0-9]+ runs' "$log" | tail -1 | grep -oE '[0-9]+')
  [ -z "$runs" ] && runs=$(grep -oE 'stat::number_of_executed_units: *[0-9]+' "$log" | tail -1 | grep -oE '[0-9]+$')
  [ -z "$runs" ] && runs=$(grep -oE '^#[0-9]+' "$log" | tail -1 | tr -d '#')   # fork mode
  cov=$(grep -oE 'cov: [0-9]+ ft: [0-9]+ corp: [0-9]+/[0-9]+[a-zA-Z]*' "$log" | tail -1)
  after=$(find "$artifacts" -type f | wc -l)
  new=$((after - before))
  line="$t: ${runs:-?} executions in ${SECONDS_PER_TARGET} s, ${cov:-no coverage line}, new findings: $new, exit $rc"
  echo "$line"
  summary+=("$line")
  if [ "$rc" -ne 0 ] || [ "$new" -gt 0 ]; then
    status=1
    grep -E 'ERROR: (AddressSanitizer|LeakSanitizer|libFuzzer)|runtime error|fuzz property failed|SUMMARY' "$log" | head -5
    ls -t "$artifacts" | head -3 | sed "s|^|   artifact: $artifacts/|"
    echo "   log: $log"
  fi
done
echo "== summary"
printf '%s\n' "${summary[@]}"
exit $status
