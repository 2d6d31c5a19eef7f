#!/usr/bin/env bash
# usage: point_run.sh <nanopress> <workdir> <source dir>
# A material-point run through an input file: CSV header contract and checked values
# (uniform compression reaches p_z = p_max on the apex with tau = 0; unloading ends at p_z <= 0),
# stress control (isostatic) and --compare against the shipped small DEM curve.
set -eu
exe=$1; dir=$2; src=$3
mkdir -p "$dir" && cd "$dir"
cat > point.toml <<TOML
model = "$src/data/models/paper.json"
process = "1:1"
pmax = 1.0
strain-step = 0.001
csv = "point.csv"
TOML
"$exe" point --input point.toml
header=$(head -1 point.csv)
for col in step phase eps_xx eps_yy eps_zz density p_x p_y p_z p tau density_plast plastic; do
  grep -q "\(^\|,\)$col\(,\|$\)" <<<"$header" || { echo "missing column $col in: $header"; exit 1; }
done
python3 - point.csv <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
load = [r for r in rows if r["phase"] == "load"]
top = load[-1]
assert float(top["p_z"]) >= 1.0 and float(top["p_z"]) < 1.1, top["p_z"]
assert abs(float(top["tau"])) < 1e-9, top["tau"]
assert abs(float(top["p_x"]) - float(top["p_z"])) < 1e-9
assert float(top["density_plast"]) < float(top["density"])
assert float(rows[-1]["p_z"]) <= 0.0 and rows[-1]["phase"] == "unload"
assert float(rows[-1]["density"]) < float(top["density"])
print("ok: rho at p_max", top["density"], "unloaded", rows[-1]["density"])
PY
"$exe" point --model "$src/data/models/paper.json" --isostatic --pmax 0.5 --stress-steps 20 --csv iso.csv
python3 - iso.csv <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
for r in rows:
    assert abs(float(r["p_x"]) - float(r["p_z"])) < 1e-9 and abs(float(r["p_y"]) - float(r["p_z"])) < 1e-9, r
assert abs(float(rows[20]["p_z"]) - 0.5) < 1e-9, rows[20]["p_z"]
print("ok: isostatic stress path,", len(rows), "rows")
PY
out=$("$exe" point --model "$src/data/models/paper.json" --compare "$src/tests/data/dem_kx0_ky0_n500.csv" --compare-out cmp)
echo "$out"
grep -q "strain process 0:0" <<<"$out" || { echo "process not taken from the DEM file"; exit 1; }
grep -q "load   p_z" <<<"$out" || { echo "no p_z error line"; exit 1; }
# a single run has no _sem columns: the density bands give rows and relative errors, no share
grep -Eq "rho 0\.30-0\.35: +[0-9]+ rows, [+-][0-9.]+ %" <<<"$out" || { echo "no density band line"; exit 1; }
if grep -q " within, " <<<"$out"; then echo "a within-2-SEM count without SEM columns"; exit 1; fi
[ -s cmp.csv ] || { echo "no comparison table"; exit 1; }
# a fill far below the model's p_a table is run, and warned about on stderr; the data's own fill is not
warn=$("$exe" point --model "$src/data/models/paper.json" --process "1:1" --pmax 0.01 --density0 0.2 --quiet 2>&1 >/dev/null)
grep -q "density0 (model .*paper.json) = 0.2 lies below the model's p_a table" <<<"$warn" || { echo "no fill warning: $warn"; exit 1; }
warn=$("$exe" point --model "$src/data/models/paper.json" --process "1:1" --pmax 0.01 --density0 0.24 --quiet 2>&1 >/dev/null)
[ -z "$warn" ] || { echo "fill warning at the data's own fill 0.24: $warn"; exit 1; }
echo "ok"
