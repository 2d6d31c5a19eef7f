#!/usr/bin/env bash
# usage: check_test_names.sh <tests dir>
# catch_discover_tests turns every Catch2 test case into a CTest test whose command line is the
# test name; a ';' in a name is CMake's list separator, so the name was cut there and the cut
# name matched no test case: CTest reported the test passed without running it (found in
# session 11: three FE checks and five others had not run in CTest, one of them failing).
set -eu
bad=$(perl -0ne 'while (/TEST_CASE\(\s*"([^"]*)"/g) { my $t = $1; print "$ARGV: $t\n" if $t =~ /[;\[\]]/ }' \
      $(find "$1" -name '*.cpp'))
if [ -n "$bad" ]; then
  echo "test names that CTest cannot run (';' or brackets):"
  echo "$bad"
  exit 1
fi
echo "ok: $(find "$1" -name '*.cpp' | xargs perl -0ne 'while (/TEST_CASE\(\s*"/g) { $n++ } END { print $n }') test cases"
