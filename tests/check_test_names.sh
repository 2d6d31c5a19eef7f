#!/usr/bin/env bash
# usage: check_test_names.sh <tests dir>
# catch_discover_tests turns every Catch2 test case into a CTest test whose command line is the
# test name; a ';' in a name is CMake's list separator, so the name was cut there and the cut
# name matched no test case: CTest reported the test passed without running it (found in
# session 11: three FE checks and five others had not run in CTest, one of them failing).
# Brackets unbalance CMake's list splitting too. Names split over adjacent literals are joined.
set -eu
mapfile -t files < <(find "$1" -name '*.cpp')
[ ${#files[@]} -gt 0 ] || { echo "no test sources under $1"; exit 1; }
names=$(perl -0ne 'while (/\b(?:TEST_CASE|TEST_CASE_METHOD\(\s*\w+\s*,|SCENARIO)\(?\s*((?:"(?:[^"\\]|\\.)*"\s*)+)/g) {
                     my $t = $1; $t =~ s/"\s*"//g; $t =~ s/^"|"\s*$//g; print "$ARGV\t$t\n" }' "${files[@]}")
bad=$(awk -F'\t' '$2 ~ /[;\[\]]/ { print $1 ": " $2 }' <<<"$names")
if [ -n "$bad" ]; then
  echo "test names that CTest cannot run (';' or brackets):"
  echo "$bad"
  exit 1
fi
echo "ok: $(grep -c . <<<"$names") test cases"
