#!/usr/bin/env bash
# usage: press_vs_point.sh <nanopress> <workdir> <repo>
# The homogeneous block of `nanopress press` against `nanopress point` on the same DEM strain
# path, through the two commands and their CSV files: every row of the loading and unloading
# branches (the last of each shortened the same way) agrees in density, p_x, p_y and p_z.
set -eu
exe=$1; dir=$2; repo=$3
mkdir -p "$dir" && cd "$dir"
rm -rf out && mkdir out
model="$repo/data/models/paper.json"
"$exe" press "$repo/examples/die_single_action.prm" --set "Scene/Type=homogeneous" --set "Scene/Geometry=3d" \
  --set "Geometry/Shape=block" --set "Loading/Process=0;0.5" --set "Loading/Strain increment=0.005" \
  --set "Loading/Target pressure=1" --set "Mesh/Cells radial=1" --set "Mesh/Refinement=0" --set "Mesh/Degree=1" \
  --set "Solver/Newton tolerance=1e-11" --set "Material/Model file=$model" --set "Material/Flow direction=secant" \
  --set "Scene/Output directory=out" --set "Scene/Output name=block" --set "Scene/Write vtu=false" \
  --set "Solver/Verbosity=0" --set "Checkpoint/Interval=0" > press.log
"$exe" point --model "$model" --flow-direction secant --process 0:0.5 --pmax 1 --strain-step 0.005 \
  --csv out/point.csv -q
/usr/bin/python3 - out/block.csv out/point.csv <<'PY'
import csv, sys
fe = list(csv.DictReader(open(sys.argv[1])))
pt = [r for r in csv.DictReader(open(sys.argv[2])) if r["step"] != "0"]  # the point CSV starts at rest
if len(fe) != len(pt):
    sys.exit(f"press has {len(fe)} rows, point {len(pt)}")
worst = 0.0
for a, b in zip(fe, pt):
    if a["phase"] != b["phase"]:
        sys.exit(f"step {a['step']}: phase {a['phase']} against {b['phase']}")
    for col, scale in (("density", float(b["density"])), ("p_x", 1.0), ("p_y", 1.0), ("p_z", 1.0)):
        worst = max(worst, abs(float(a[col]) - float(b[col])) / scale)
print(f"{len(fe)} rows, largest difference {worst:.2e} (GPa, relative for density)")
if worst > 1e-7:
    sys.exit("press and point differ")
PY
