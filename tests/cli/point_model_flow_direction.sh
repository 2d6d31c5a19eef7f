#!/usr/bin/env bash
# usage: point_model_flow_direction.sh <nanopress> <workdir> <source dir>
# `nanopress point --flow-direction model` (the default) runs the rule the model file was fitted
# for: a file with flow.tau_p_definition = secant_state runs the secant rule, one without the key
# or with implicit_step_angle the implicit one; and the two rules give different curves on a
# sheared path, so the comparison could fail.
set -eu
exe=$1; dir=$2; src=$3
rm -rf "$dir" && mkdir -p "$dir" && cd "$dir"
python3 - "$src/data/models/calibrated.json" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
assert m["flow"]["tau_p_definition"] == "implicit_step_angle"
m["flow"]["tau_p_definition"] = "secant_state"
json.dump(m, open("secant_defined.json", "w"))
m["flow"]["tau_p_definition"] = "linear"
json.dump(m, open("bad_definition.json", "w"))
PY
run() { "$exe" point --model "$1" --process 0:0 --pmax 0.5 --strain-step 0.002 --csv "$2" "${@:3}" > /dev/null; }
run secant_defined.json secant_default.csv
run secant_defined.json secant_explicit.csv --flow-direction secant
run secant_defined.json implicit_explicit.csv --flow-direction implicit
run "$src/data/models/calibrated.json" shipped_default.csv
cmp secant_default.csv secant_explicit.csv
cmp shipped_default.csv implicit_explicit.csv
if cmp -s secant_default.csv implicit_explicit.csv; then echo "the two rules gave the same curve"; exit 1; fi
if "$exe" point --model bad_definition.json > bad.txt 2>&1; then echo "accepted a bad tau_p_definition"; exit 1; fi
grep -q 'flow.tau_p_definition.*must be "implicit_step_angle" or "secant_state"' bad.txt || { cat bad.txt; exit 1; }
echo "flow direction from the model file ok"
