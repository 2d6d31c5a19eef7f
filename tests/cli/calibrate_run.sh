#!/usr/bin/env bash
# usage: calibrate_run.sh <nanopress> <workdir> <source dir>
# `nanopress calibrate` on the small committed campaign through an input file: the model file
# loads in the material (`nanopress point` runs it along 0:0), carries provenance with
# intervals, and the report and figure tables are written; --paper-model-out refreshes p_a.
set -eu
exe=$1; dir=$2; src=$3
rm -rf "$dir" && mkdir -p "$dir" && cd "$dir"
cat > calibrate.toml <<TOML
data = "$src/tests/data/calibration_small"
out = "model.json"
levels = "0.58,0.6,0.61,0.617,0.622,0.627"
bootstrap = 12
seed = 5
report = "calibration.md"
figures = "figures"
paper-model = "$src/data/models/paper.json"
paper-model-out = "paper_refreshed.json"
shear-fade = "0.40,0.56"
shear-recovery-density = 0.2
TOML
"$exe" calibrate --input calibrate.toml
for f in model.json calibration.md paper_refreshed.json figures/tables/points.csv figures/tables/levels.csv \
         figures/tables/processes.csv figures/tables/coefficients.csv figures/tables/pa_table.csv; do
  [ -s "$f" ] || { echo "missing $f"; exit 1; }
done
"$exe" point --model model.json --process 0:0 --pmax 1 --density0 0.34 --strain-step 0.002 --csv point.csv > /dev/null
"$exe" point --model paper_refreshed.json --process 1:1 --pmax 1 --density0 0.34 --strain-step 0.002 > /dev/null
python3 - <<'PY'
import json
m = json.load(open("model.json"))
p = m["provenance"]
assert p["data_directory"].endswith("calibration_small"), p["data_directory"]
assert "nanopress dem campaign" in p["campaign_version"], p["campaign_version"]
ci = p["confidence_intervals"]
assert ci["replicates_succeeded"] == 12, ci["replicates_succeeded"]
for k in ("k1_GPa", "k3", "tau1.c0", "tau2.c1", "omega1", "omega2"):
    v = ci["values"][k]
    assert "interval" in v and v["interval"][0] <= v["interval"][1], (k, v)
    assert "paper" in v, k
assert len(p["fit_residuals"]["points"]) > 10
sh = m["yield"]["shear_hardening"]  # the held settings reach the fitted model
assert sh["fade_rho_plast"] == [0.40, 0.56] and sh["recovery_density"] == 0.2, sh
r = json.load(open("paper_refreshed.json"))
assert r["elastic"]["k1_GPa"] == 10.987 and r["yield"]["tau1"]["c0"] == 2.4
assert "NOT from the paper" in r["provenance"]["source"]
md = open("calibration.md").read()
assert "## Coefficients beside the paper's" in md and ("inside" in md or "outside" in md)
print("calibrate ok")
PY
# the whole calibration bootstrapped (--bootstrap-model): intervals of the model file's own
# numbers, the refined ones included, in the provenance and the report
"$exe" calibrate --data "$src/tests/data/calibration_small" --levels 0.58,0.6,0.61,0.617,0.622,0.627 --refine 60 \
    --bootstrap 0 --bootstrap-model 2 --seed 5 --out model_bm.json --report bm.md --quiet
python3 - <<'PY'
import json
m = json.load(open("model_bm.json"))
mci = m["provenance"]["model_confidence_intervals"]
assert mci["replicates_requested"] == 2 and mci["replicates_succeeded"] == 2, mci
vals = mci["values"]
assert vals["model.yield.tau1.c0"]["value"] == m["yield"]["tau1"]["c0"], vals["model.yield.tau1.c0"]
for k, v in vals.items():
    assert "interval" in v and v["interval"][0] <= v["interval"][1], (k, v)
assert "model.yield.shear_hardening.eta" in vals and "model.yield.shear_hardening.path.eta_ratio_slope" in vals, sorted(vals)
assert ("model.yield.reverse.ratio" in vals) == ("reverse" in m["yield"]), sorted(vals)
md = open("bm.md").read()
assert "### The model file's numbers with intervals (`--bootstrap-model`)" in md
assert "| `yield.tau1.c0` |" in md
print("bootstrap-model ok")
PY
