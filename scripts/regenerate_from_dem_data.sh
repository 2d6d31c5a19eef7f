#!/usr/bin/env bash
# usage: scripts/regenerate_from_dem_data.sh [nanopress binary]
# Regenerates everything the repository derives from the committed DEM data set (data/dem/):
# the calibrated model (data/models/calibrated.json) with docs/calibration.md and its figures, the
# same fitted for the secant flow rule (data/models/calibrated_secant.json),
# the p_a table of the paper's model file (data/models/paper.json, from our "1;1" curve), and
# docs/dem_validation.md with its figures (including the to-zero bond data set, if present).
# Run from the repository root after a campaign has completed (3.9 min on 2 cores, session 25,
# 10.3 min in session 24 before the plastic-multiplier start of the return; session 24:
# the joint refinement with the shear hardening's shape, 3000 evaluations, takes about 4 min of
# the implicit fit and 2 min of the secant one; 2.1 min in session 21 with 1000 and the shape held).
set -euo pipefail
np=${1:-build/cli/nanopress}
py=/usr/bin/python3
# The paper's seven iso-lines, the top one lowered from 0.627 to 0.626: our "1;1" reaches
# rho_plast = 0.6267 at 5 GPa (docs/calibration.md), and p_a must cover every level.
levels="0.50 0.53 0.55 0.58 0.60 0.61 0.617 0.622 0.626"
[ -f data/dem/README.md ] || { echo "data/dem has no averaged data set yet (nanopress dem campaign)"; exit 1; }

"$np" calibrate --data data/dem --out data/models/calibrated.json --report docs/calibration.md \
    --figures docs/calibration_figures --bootstrap 200 --levels $levels \
    --paper-model data/models/paper.json --paper-model-out data/models/paper.json.new
mv data/models/paper.json.new data/models/paper.json
# the same calibration fitted for the secant flow rule, the one the pressing scenes integrate
# (docs/fem.md, "What is left"; no bootstrap: its intervals are the implicit model's business)
"$np" calibrate --data data/dem --out data/models/calibrated_secant.json --bootstrap 0 --levels $levels \
    --flow-direction secant --quiet
"$py" scripts/calibration_figures.py docs/calibration_figures

alternatives=()
[ -f data/dem_bond_to_zero/README.md ] && alternatives=(--alternative "data/dem_bond_to_zero=to-zero bond unloading (examples/campaign_bond_to_zero.prm)")
"$py" scripts/dem_validation.py --data data/dem --figures docs/dem_validation_figures --doc docs/dem_validation.md \
    --model data/models/calibrated.json --label "this campaign (hertz-slope bond unloading)" "${alternatives[@]}"
echo "regenerated: data/models/calibrated.json, data/models/calibrated_secant.json, data/models/paper.json, docs/calibration.md, docs/dem_validation.md (+ figures)"
