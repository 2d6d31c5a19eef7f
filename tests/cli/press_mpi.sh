#!/usr/bin/env bash
# usage: press_mpi.sh <nanopress> <workdir> <scene.prm> [--set ...]
# The same small scene on 1 rank (no mpirun: a singleton) and on 2 ranks (mpirun -np 2):
# the curves must agree to solver tolerance, and both runs write the .pvd/.pvtu/.vtu fields.
set -eu
exe=$1; dir=$2; scene=$3; shift 3
mkdir -p "$dir" && cd "$dir"
rm -rf serial parallel
"$exe" press "$scene" --set "Scene/Output directory=serial" --set "Solver/Verbosity=0" "$@"
mpirun --allow-run-as-root --oversubscribe -np 2 "$exe" press "$scene" \
  --set "Scene/Output directory=parallel" --set "Solver/Verbosity=0" "$@"
name=$(sed -n 's/^ *set Output name *= *//p' "$scene" | head -1)
for d in serial parallel; do
  [ -s "$d/$name.csv" ] || { echo "no $d/$name.csv"; exit 1; }
  [ -s "$d/$name.pvd" ] || { echo "no $d/$name.pvd"; exit 1; }
  ls "$d"/*.pvtu > /dev/null || { echo "no pvtu in $d"; exit 1; }
done
ls parallel/*.1.vtu > /dev/null 2>&1 || ls parallel/*_*.vtu > /dev/null || { echo "no vtu"; exit 1; }
/usr/bin/python3 - "$name" <<'PY'
import csv, os, sys
name = sys.argv[1]
def rows(d):
    with open(f"{d}/{name}.csv") as f:
        return list(csv.DictReader(f))
s, p = rows("serial"), rows("parallel")
if os.environ.get("PRESS_MPI_COMPARE", "all") == "phases":
    # iterative solver: the increment (cut) history may differ; compare the end of each phase
    def ends(r):
        return [r[i] for i in range(len(r)) if i + 1 == len(r) or r[i + 1]["phase"] != r[i]["phase"]]
    s, p = ends(s), ends(p)
assert len(s) == len(p), f"{len(s)} increments serial, {len(p)} on 2 ranks"
worst = 0.0
for a, b in zip(s, p):
    for col in ("top_force", "bottom_force", "density", "min_density", "max_density", "volume"):
        x, y = float(a[col]), float(b[col])
        worst = max(worst, abs(x - y) / max(abs(x), 1e-12))
print(f"{len(s)} increments, largest relative difference serial vs 2 ranks: {worst:.2e}")
tol = float(os.environ.get("PRESS_MPI_TOL", "1e-6"))
assert worst < tol, f"serial and 2-rank runs differ by more than {tol}"
PY
