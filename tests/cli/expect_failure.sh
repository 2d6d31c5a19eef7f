#!/usr/bin/env bash
# usage: expect_failure.sh <regex> <command...>
# Passes when the command exits non-zero and its output matches <regex>.
set -u
pattern=$1; shift
out=$("$@" 2>&1); rc=$?
if [ $rc -eq 0 ]; then echo "expected a non-zero exit, got 0; output:"; echo "$out"; exit 1; fi
if ! grep -Eq -- "$pattern" <<<"$out"; then echo "exit $rc but output lacks /$pattern/:"; echo "$out"; exit 1; fi
echo "ok: exit $rc, message: $(grep -E -- "$pattern" <<<"$out" | head -1)"
