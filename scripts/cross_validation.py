#!/usr/bin/env python3
"""Leave-one-process-out cross-validation of the calibration: how far the model is on a process
it was not fitted to.

usage: scripts/cross_validation.py [--nanopress build/cli/nanopress] [--data data/dem]
                                   [--model data/models/calibrated.json] [--processes P ...]
                                   [--flow-direction implicit|secant]
                                   [--workdir build/cross_validation] [--doc docs/cross_validation.md]

For each process P (default: every process of the data set but "1:1", which the p_a table comes
from), `nanopress calibrate --hold-out P` fits the model to the other processes with the settings
of scripts/regenerate_from_dem_data.sh (same levels and defaults, no bootstrap: the intervals do not
move the fitted values), and `nanopress point --compare` runs that model along every process, P
included (scripts/point_vs_dem_table.py's run_point). The shipped model, fitted to all of them, is
run alike. The document written compares, per process, the held-out model's prediction of P with
the shipped model's fit of P (loading p_z within 2 SEM of the DEM at the DEM's densities, loading
density RMS at equal p_z, unloaded density against the DEM's error bar), the held-out model on the
processes it was fitted to, and how far each coefficient moves between the folds.

Each fold's model stays in --workdir with the command that made it; a rerun with the same command
(and the same calibrate defaults, by the hash of `calibrate --help`) reuses it, so a killed run loses at most the fold it was in (about 1.5 min). The document is written
to a temporary name and renamed. Takes about 29 min on 2 cores for the 13 folds and 2 groups of data/dem
with --flow-direction secant (each fold's calibrate about 100 s, the point runs of a model about
17 s; session 24's defaults, which refine the shear hardening's shape), and about twice that for
the implicit rule (20 min with session 23's defaults).
"""
import argparse
import functools
import glob
import hashlib
import json
import math
import os
import re
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from point_vs_dem_table import last_row, run_point  # noqa: E402

# scripts/regenerate_from_dem_data.sh's iso-lines
LEVELS = ["0.50", "0.53", "0.55", "0.58", "0.60", "0.61", "0.617", "0.622", "0.626"]
STEP = 0.0005  # the point runs' strain step (docs/material.md's tables)


def process_of(curve):
    m = re.match(r"kx(.+)_ky(.+)\.csv$", os.path.basename(curve))
    return f"{m.group(1)}:{m.group(2)}"


def path_ratio(process):
    """|dev d eps| / |tr d eps| of the process's strain increment (kx, ky, 1)."""
    kx, ky = (float(v) for v in process.split(":"))
    e = [kx, ky, 1.0]
    tr = sum(e)
    dev = [x - tr / 3 for x in e]
    return math.sqrt(sum(d * d for d in dev)) / abs(tr)


def coefficients(model_path):
    """The fitted numbers, the surface's laws at the two ends of the levels' range (where the joint
    refinement moves them: c0 and c1 of a law are strongly anticorrelated)."""
    m = json.load(open(model_path))
    y, f = m["yield"], m["flow"]
    lo, hi = y["rho_plast_range"]
    law = lambda c, r: c["c0"] + c["c1"] * r  # noqa: E731
    out = {}
    for name, key in (("τ1", "tau1"), ("τ2", "tau2")):
        out[f"{name}({lo:g})"] = law(y[key], lo)
        out[f"{name}({hi:g})"] = law(y[key], hi)
    if "apex_steepness" in y:
        out[f"ln k({lo:g})"] = law(y["apex_steepness"]["ln_k"], lo)
        out[f"ln k({hi:g})"] = law(y["apex_steepness"]["ln_k"], hi)
    if "shear_hardening" in y:
        out["η"] = y["shear_hardening"]["eta"]
    out["ω1"] = f["omega1"]
    out["ω2"] = f["omega2"]
    if "reverse" in y:
        out["reverse ratio"] = y["reverse"]["ratio"]
    return out


def run_all(np_bin, model, curves, work, flow):
    """process -> (unloaded DEM, 2 SEM, unloaded model, metrics of run_point)"""
    rows = {}
    for c in curves:
        dem, mod, _, at = run_point(np_bin, model, c, STEP, flow, work)
        rows[process_of(c)] = (dem, 2 * float(last_row(c)["density_sem"]), mod, at)
    return rows


@functools.lru_cache(maxsize=None)
def calibrate_defaults_hash(np_bin):
    """sha256 of `calibrate --help` (it prints the defaults), once per binary"""
    defaults = subprocess.run([np_bin, "calibrate", "--help"], capture_output=True, text=True).stdout
    return hashlib.sha256(defaults.encode()).hexdigest()


def fold_model(np_bin, data, process, workdir, flow):
    """calibrate without `process`, or reuse the fold's model made by the same command"""
    name = process.replace(":", "_").replace(",", "+")
    out = os.path.join(workdir, f"held_{name}.json")
    cmd = [np_bin, "calibrate", "--data", data, "--out", out, "--bootstrap", "0", "--levels", *LEVELS,
           "--hold-out", process, "--quiet"]
    if flow != "implicit":  # the implicit folds' commands as before, so their models are reused
        cmd += ["--flow-direction", flow]
    # the command and calibrate's defaults (its --help prints them): a binary whose defaults
    # changed does not reuse the folds of the old ones
    key = " ".join(cmd) + "\n# calibrate --help sha256 " + calibrate_defaults_hash(np_bin)
    stamp = out + ".command"
    if os.path.exists(out) and os.path.exists(stamp) and open(stamp).read() == key:
        return out, 0.0, True
    t0 = time.time()
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{r.stdout}\n{r.stderr}")
    with open(stamp, "w") as f:
        f.write(key)
    return out, time.time() - t0, False


def fmt_unloaded(dem, two_sem, mod):
    d = mod - dem
    return f"{d:+.4f}" + ("" if abs(d) <= two_sem else " ✗")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--nanopress", default="build/cli/nanopress")
    ap.add_argument("--data", default="data/dem")
    ap.add_argument("--model", default="data/models/calibrated.json", help="the model fitted to every process")
    ap.add_argument("--processes", nargs="*", help="the folds (kx:ky); default every process but 1:1")
    ap.add_argument("--groups", nargs="*",
                    help="folds that hold out several processes at once (kx:ky,kx:ky,...): an extrapolation in the "
                         "path; default the most sheared (path ratio > 1) and the nearly isotropic (0 < ratio < 0.1)")
    ap.add_argument("--workdir", default="build/cross_validation")
    ap.add_argument("--doc", default="docs/cross_validation.md")
    ap.add_argument("--flow-direction", choices=["implicit", "secant"], default="implicit",
                    help="the rule the folds are fitted for and run with (calibrate and point --flow-direction); "
                         "secant with --model data/models/calibrated_secant.json")
    a = ap.parse_args()
    curves = sorted(glob.glob(os.path.join(a.data, "kx*_ky*.csv")))
    if not curves:
        sys.exit(f"{a.data}: no averaged curves kx*_ky*.csv")
    known = [process_of(c) for c in curves]
    folds = a.processes if a.processes else [p for p in known if p != "1:1"]
    for p in folds:
        if p not in known:
            sys.exit(f"--processes: {p} is not a process of {a.data} (it has {', '.join(known)})")
    if a.groups is None:
        a.groups = [",".join(q for q in known if path_ratio(q) > 1.0),
                    ",".join(q for q in known if 0.0 < path_ratio(q) < 0.1)]
    groups = [g.split(",") for g in a.groups if g]
    for g in groups:
        for p in g:
            if p not in known or p == "1:1":
                sys.exit(f"--groups: {p} is not a process of {a.data} other than 1:1 (it has {', '.join(known)})")
    os.makedirs(a.workdir, exist_ok=True)
    with tempfile.TemporaryDirectory() as work:
        shipped = run_all(a.nanopress, a.model, curves, work, a.flow_direction)
        results, coeffs, t_start = {}, {}, time.time()
        for k, p in enumerate(folds):
            model, took, reused = fold_model(a.nanopress, a.data, p, a.workdir, a.flow_direction)
            results[p] = run_all(a.nanopress, model, curves, work, a.flow_direction)
            coeffs[p] = coefficients(model)
            held = results[p][p][3]
            done = time.time() - t_start
            eta = done / (k + 1) * (len(folds) - k - 1)
            print(f"fold {k + 1}/{len(folds)}: {p} held out, " + ("model reused" if reused else f"calibrate {took:.0f} s")
                  + f"; its loading rows within 2 SEM {held['within']:.0f} % (fitted: {shipped[p][3]['within']:.0f} %)"
                  + f"; {done / 60:.1f} min so far, about {eta / 60:.1f} min left", flush=True)
        group_results = {}
        for g in groups:
            model, took, reused = fold_model(a.nanopress, a.data, ",".join(g), a.workdir, a.flow_direction)
            group_results[",".join(g)] = run_all(a.nanopress, model, curves, work, a.flow_direction)
            print(f"group {', '.join(g)} held out, " + ("model reused" if reused else f"calibrate {took:.0f} s"), flush=True)
    shipped_coeffs = coefficients(a.model)

    lines = ["# Cross-validation: the calibration on a process it was not fitted to", "",
             "Generated by `python3 scripts/cross_validation.py` (do not edit by hand). Each row is one fold: "
             "`nanopress calibrate --data " + a.data + " --bootstrap 0 --levels " + " ".join(LEVELS) +
             " --hold-out P" + ("" if a.flow_direction == "implicit" else " --flow-direction " + a.flow_direction) +
             "` fits the model to every other process (the settings of "
             "scripts/regenerate_from_dem_data.sh), and `nanopress point --compare` (strain step "
             f"{STEP}, {a.flow_direction} flow direction) runs it along P. *Fitted* is the shipped model, `{a.model}`, "
             "whose calibration saw P. Loading: the DEM's loading rows (p_z ≥ 1 MPa) whose p_z the model meets "
             "within 2 SEM at the DEM's density, and the density RMS at equal p_z over the loading curve. "
             "Unloaded: the model's density after unloading minus the DEM's, ✗ where it lies outside the DEM's "
             "2 SEM. *Others* is the held-out model on the processes it was fitted to (mean share of their loading "
             "rows within 2 SEM; unloaded densities within 2 SEM).", "",
             "| held out | path ratio | loading within 2 SEM: held out / fitted | loading ρ RMS: held out / fitted "
             "| ρ at p_z = 0.1 / 1 / 5 GPa, held out − DEM | unloaded ρ − DEM: held out / fitted (2 SEM) "
             "| others: loading within 2 SEM, unloaded within 2 SEM |",
             "|---|---|---|---|---|---|---|"]
    sums = {"held": [], "fit": [], "rms_held": [], "rms_fit": [], "unl_held": [], "unl_fit": []}
    for p in folds:
        dem, two_sem, mod, at = results[p][p]
        sdem, stwo, smod, sat = shipped[p]
        others = [results[p][q] for q in results[p] if q != p]
        o_within = sum(r[3]["within"] for r in others) / len(others)
        o_unl = sum(abs(r[2] - r[0]) <= r[1] for r in others)
        loads = " / ".join(f"{at.get(x, math.nan):+.4f}" for x in (0.1, 1.0, 5.0))
        lines.append(f"| {p} | {path_ratio(p):.3f} | {at['within']:.0f} / {sat['within']:.0f} % | {at['rms']:.4f} / "
                     f"{sat['rms']:.4f} | {loads} | {fmt_unloaded(dem, two_sem, mod)} / {fmt_unloaded(sdem, stwo, smod)} "
                     f"({two_sem:.4f}) | {o_within:.0f} %, {o_unl} of {len(others)} |")
        sums["held"].append(at["within"])
        sums["fit"].append(sat["within"])
        sums["rms_held"].append(at["rms"])
        sums["rms_fit"].append(sat["rms"])
        sums["unl_held"].append(mod - dem)
        sums["unl_fit"].append(smod - sdem)
    n = len(folds)
    rms = lambda v: math.sqrt(sum(x * x for x in v) / len(v))  # noqa: E731
    inside_held = sum(abs(results[p][p][2] - results[p][p][0]) <= results[p][p][1] for p in folds)
    inside_fit = sum(abs(shipped[p][2] - shipped[p][0]) <= shipped[p][1] for p in folds)
    exact = [shipped[p][3]["exact_mean"] for p in folds if math.isfinite(shipped[p][3].get("exact_mean", math.nan))]
    ceiling = (f" (a curve equal to the DEM's exact mean would meet {sum(exact) / len(exact):.0f} % in expectation: "
               "the SEM is that of the realizations averaged, `point --compare`)") if exact else ""
    lines += ["", f"Over the {n} folds: loading rows within 2 SEM {sum(sums['held']) / n:.0f} % held out against "
              f"{sum(sums['fit']) / n:.0f} % fitted (least {min(sums['held']):.0f} % and {min(sums['fit']):.0f} %){ceiling}; "
              f"loading density RMS {rms(sums['rms_held']):.4f} against {rms(sums['rms_fit']):.4f}; unloaded densities "
              f"RMS {rms(sums['unl_held']):.4f} against {rms(sums['unl_fit']):.4f}, {inside_held} against "
              f"{inside_fit} of {n} within 2 SEM.", ""]
    if groups:
        lines += ["Several processes held out at once (one calibration per group, without any of them): the model "
                  "carried beyond the paths it was fitted to.", "",
                  "| held out together | process | path ratio | loading within 2 SEM: held out / fitted "
                  "| loading ρ RMS: held out / fitted | unloaded ρ − DEM: held out / fitted (2 SEM) |",
                  "|---|---|---|---|---|---|"]
        for g in groups:
            res = group_results[",".join(g)]
            for p in g:
                dem, two_sem, mod, at = res[p]
                sdem, stwo, smod, sat = shipped[p]
                lines.append(f"| {', '.join(g)} | {p} | {path_ratio(p):.3f} | {at['within']:.0f} / {sat['within']:.0f} % "
                             f"| {at['rms']:.4f} / {sat['rms']:.4f} | {fmt_unloaded(dem, two_sem, mod)} / "
                             f"{fmt_unloaded(sdem, stwo, smod)} ({two_sem:.4f}) |")
        lines.append("")
    names = list(shipped_coeffs)
    lines += ["How far the coefficients move between the folds (the value fitted to all processes, then the "
              "folds' least and largest, and the fold that gives each; the surface's laws at the ends of the levels' "
              "range, where the joint refinement moves them):", "",
              "| coefficient | all processes | least (fold) | largest (fold) |", "|---|---|---|---|"]
    for c in names:
        vals = [(coeffs[p][c], p) for p in folds if c in coeffs[p]]
        lo, hi = min(vals), max(vals)
        lines.append(f"| {c} | {shipped_coeffs[c]:.4g} | {lo[0]:.4g} ({lo[1]}) | {hi[0]:.4g} ({hi[1]}) |")
    lines.append("")
    tmp = a.doc + ".tmp"
    with open(tmp, "w") as f:
        f.write("\n".join(lines))
    os.replace(tmp, a.doc)
    print("\n".join(lines))
    print(f"\nwritten: {a.doc}")


if __name__ == "__main__":
    main()
