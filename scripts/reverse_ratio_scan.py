#!/usr/bin/env python3
"""Each process's unloaded density against the reverse-loading ratio of a model.

usage: scripts/reverse_ratio_scan.py [--nanopress build/cli/nanopress] [--model data/models/calibrated.json]
                                     [--data data/dem] [--strain-step 0.0005]
                                     [--ratios 0.1,0.15,0.2,0.25,0.3,0.4,0.6]

For every ratio, a copy of the model with `yield.reverse.ratio` set to it (in a temporary
directory) runs `nanopress point --compare data/dem/<process>.csv` on every averaged curve. Prints
one row per process: the DEM's unloaded density, its 2 SEM, model - DEM at each ratio, and the
ratio whose unloaded density is nearest the DEM's (linear between the scanned ratios where the
difference changes sign; "≤ r" / "≥ r" at the scan's ends, "–" where the ratio does not act). Then, per ratio, how many processes end within 2 SEM. Shows which
processes a single ratio cannot serve together (docs/material.md, "Session 20"). Only the
standard library; nothing is written but stdout.
"""
import argparse
import csv
import glob
import json
import os
import re
import subprocess
import sys
import tempfile


def unloaded(np_bin, model, curve, step, workdir):
    out = os.path.join(workdir, "point.csv")
    cmd = [np_bin, "point", "--model", model, "--compare", curve, "--strain-step", str(step), "--csv", out]
    r = subprocess.run(cmd, capture_output=True, text=True)
    m = re.search(r"unloaded density: DEM ([0-9.]+), model ([0-9.]+)", r.stdout + r.stderr)
    if r.returncode != 0 or not m:
        sys.exit(f"{' '.join(cmd)} failed:\n{r.stdout}\n{r.stderr}")
    return float(m.group(1)), float(m.group(2))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nanopress", default="build/cli/nanopress")
    ap.add_argument("--model", default="data/models/calibrated.json")
    ap.add_argument("--data", default="data/dem")
    ap.add_argument("--strain-step", type=float, default=0.0005)
    ap.add_argument("--ratios", default="0.1,0.15,0.2,0.25,0.3,0.4,0.6")
    a = ap.parse_args()
    ratios = [float(x) for x in a.ratios.split(",")]
    with open(a.model) as f:
        model = json.load(f)
    if "reverse" not in model.get("yield", {}):
        sys.exit(f"{a.model}: no yield.reverse to scan")
    curves = sorted(glob.glob(os.path.join(a.data, "kx*_ky*.csv")))
    if not curves:
        sys.exit(f"{a.data}: no averaged curves (kx*_ky*.csv)")
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        for ratio in ratios:
            model["yield"]["reverse"]["ratio"] = ratio
            path = os.path.join(tmp, f"model_{ratio:g}.json")
            with open(path, "w") as f:
                json.dump(model, f)
            for c in curves:
                dem, mod = unloaded(a.nanopress, path, c, a.strain_step, tmp)
                rows.setdefault(c, []).append((ratio, dem, mod))
    two_sem = {}
    for c in curves:
        with open(c, newline="") as f:
            last = list(csv.DictReader(f))[-1]
        two_sem[c] = 2 * float(last.get("density_sem", "nan"))
    print("| process | ρ unloaded DEM | 2 SEM | " + " | ".join(f"ratio {r:g}" for r in ratios) + " | nearest ratio |")
    print("|---" * (len(ratios) + 4) + "|")
    within = [0] * len(ratios)
    for c in curves:
        v = rows[c]
        d = [mod - dem for _, dem, mod in v]
        best = min(range(len(d)), key=lambda k: abs(d[k]))
        if max(d) - min(d) < 1e-5:
            nearest = "–"  # the ratio does not act ("1:1": no deviator to reverse)
        elif best == 0:
            nearest = f"≤ {ratios[0]:g}"
        elif best == len(d) - 1:
            nearest = f"≥ {ratios[-1]:g}"
        else:
            nearest = f"{ratios[best]:g}"
        for k in range(len(d) - 1):
            if d[k] * d[k + 1] < 0:
                nearest = f"{ratios[k] + (ratios[k + 1] - ratios[k]) * d[k] / (d[k] - d[k + 1]):.3f}"
                break
        for k, x in enumerate(d):
            within[k] += abs(x) <= two_sem[c]
        tag = os.path.splitext(os.path.basename(c))[0]
        print(f"| {tag} | {v[0][1]:.4f} | {two_sem[c]:.4f} | " + " | ".join(f"{x:+.4f}" for x in d) + f" | {nearest} |")
    print()
    print("within 2 SEM: " + ", ".join(f"{n} of {len(curves)} at {r:g}" for r, n in zip(ratios, within)))


if __name__ == "__main__":
    main()
