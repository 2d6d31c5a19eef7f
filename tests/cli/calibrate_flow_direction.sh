#!/usr/bin/env bash
# usage: calibrate_flow_direction.sh <nanopress> <workdir> <source dir>
# `nanopress calibrate --flow-direction secant`: the model file says which rule it is fitted for
# (flow.tau_p_definition), Eq. (21)'s omega column is taken with the secant rule's t and tau_p
# (tau/p of the state, not the path's dtau/dp), so the omega law differs from the implicit fit's,
# and the report says which definition its omega table uses.
set -eu
exe=$1; dir=$2; src=$3
rm -rf "$dir" && mkdir -p "$dir" && cd "$dir"
data="$src/tests/data/calibration_small"
"$exe" calibrate --data "$data" --bootstrap 0 --refine 0 --out implicit.json --report implicit.md --quiet
"$exe" calibrate --data "$data" --bootstrap 0 --refine 0 --flow-direction secant --out secant.json --report secant.md --quiet
python3 - <<'PY'
import json
i, s = json.load(open("implicit.json")), json.load(open("secant.json"))
assert i["flow"]["tau_p_definition"] == "implicit_step_angle", i["flow"]
assert s["flow"]["tau_p_definition"] == "secant_state", s["flow"]
# the secant tau_p = tau/p of a level point against the implicit dtau/dp of the path there
pi = {(q["process"], q["rho_plast"]): q for q in i["provenance"]["fit_residuals"]["points"]}
ps = {(q["process"], q["rho_plast"]): q for q in s["provenance"]["fit_residuals"]["points"]}
both = [k for k in pi if k in ps and pi[k]["tau_p"] is not None and ps[k]["tau_p"] is not None]
assert both, "no common level points"
for k in both:
    assert abs(ps[k]["tau_p"] - ps[k]["tau_GPa"] / ps[k]["p_GPa"]) < 1e-9 * max(1.0, ps[k]["tau_p"]), (k, ps[k])
assert any(abs(pi[k]["tau_p"] - ps[k]["tau_p"]) > 1e-3 for k in both)
assert abs(i["flow"]["omega2"] - s["flow"]["omega2"]) > 1e-3, (i["flow"], s["flow"])
assert "the material's secant rule" in open("secant.md").read()
assert "the material's secant rule" not in open("implicit.md").read()
print("flow direction of the calibration ok")
PY
