#!/usr/bin/env bash
# usage: calibrate_hold_out.sh <nanopress> <workdir> <source dir>
# `nanopress calibrate --hold-out`: a process left out of every fit (a cross-validation). The held
# model's provenance and fit residuals carry no trace of the process, its coefficients differ
# from the all-in fit's (the data really left), and the report runs the model along the held-out
# process too, marked as such.
set -eu
exe=$1; dir=$2; src=$3
rm -rf "$dir" && mkdir -p "$dir" && cd "$dir"
data="$src/tests/data/calibration_small"
"$exe" calibrate --data "$data" --bootstrap 0 --refine 0 --out all.json --quiet
"$exe" calibrate --data "$data" --bootstrap 2 --refine 0 --hold-out "0;-0.2" --out held.json --report held.md --quiet
python3 - <<'PY'
import json
a = json.load(open("all.json"))
h = json.load(open("held.json"))
pa, ph = a["provenance"], h["provenance"]
assert "held_out_processes" not in pa, pa.keys()
assert "0:-0.2 (3)" in pa["processes"], pa["processes"]
assert ph["held_out_processes"] == ["0:-0.2 (3)"], ph.get("held_out_processes")
assert not any(p.startswith("0:-0.2 ") for p in ph["processes"]), ph["processes"]
assert len(ph["processes"]) == len(pa["processes"]) - 1
assert all(q["process"] != "0:-0.2" for q in ph["fit_residuals"]["points"])
assert any(q["process"] == "0:-0.2" for q in pa["fit_residuals"]["points"])
# the iso-level points of 0:-0.2 entered the all-in surface fit, so the laws move without them
d = abs(a["yield"]["tau1"]["c0"] - h["yield"]["tau1"]["c0"]) + abs(a["yield"]["tau2"]["c0"] - h["yield"]["tau2"]["c0"])
assert d > 1e-3, d
md = open("held.md").read()
assert "- Held out (`--hold-out`" in md and "`0:-0.2 (3)`" in md
rows = [l for l in md.splitlines() if l.startswith("| 0:-0.2 (*held out*) |")]
assert len(rows) == 1 and "failed" not in rows[0], rows
cells = [c.strip() for c in rows[0].strip("|").split("|")]
assert all(float(c) > 0 for c in cells[1:3] + cells[5:7]), cells
assert "| 0:0 |" in md  # a fitted process, not marked
print("hold-out ok")
PY
