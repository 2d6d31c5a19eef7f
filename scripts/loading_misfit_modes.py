#!/usr/bin/env python3
"""How far the DEM's loading curves can be met at all, and how the model misses them.

usage: scripts/loading_misfit_modes.py [--data data/dem] [--model data/models/calibrated.json]
                                       [--nanopress build/cli/nanopress] [--strain-step 0.0005]

1. A bound from the data alone: per process, a weighted least-squares cubic spline of ln p_z(rho)
   with n uniform interior knots (weights 1 / (2 SEM) in ln p_z) through the averaged loading rows
   with p_z >= 1 MPa, and the share of those rows it meets within 2 SEM. A share near 100 % at a
   few knots says the DEM curves are smooth within their error bars: what a model misses there
   is the model's, not the data's scatter.
2. The model's misfit: `nanopress point` along each process from the data's fill, ln p_z(model) -
   ln p_z(DEM) at equal density on a grid, and its singular value decomposition over processes x
   densities, each mode's amplitude per process printed next to the process's strain-path ratio
   |dev d eps| / tr d eps (a mode that is a smooth function of it is a missing dependence of
   the model on the path).
Needs numpy (python3-numpy, in scripts/install-deps.sh).
"""
import argparse
import csv
import glob
import math
import os
import subprocess
import sys
import tempfile

import numpy as np

PZ_MIN = 1e-3  # GPa: below, the powder sits at its fill (adhesion, p ~ 0)


def loading_rows(path):
    rows = list(csv.DictReader(open(path)))
    load = [r for r in rows if r["phase"] == "load" and float(r["p_z"]) >= PZ_MIN]
    rho = np.array([float(r["density"]) for r in load])
    pz = np.array([float(r["p_z"]) for r in load])
    sem = np.maximum(np.array([float(r["p_z_sem"]) for r in load]), 1e-6)
    return rows, rho, pz, sem


def spline_share(rho, pz, sem, knots):
    """Share of rows within 2 SEM of a weighted cubic regression spline of ln p_z (truncated power basis)."""
    x = (rho - rho[0]) / (rho[-1] - rho[0])
    t = np.linspace(0.0, 1.0, knots + 2)[1:-1]
    basis = [np.ones_like(x), x, x ** 2, x ** 3] + [np.clip(x - k, 0.0, None) ** 3 for k in t]
    A = np.stack(basis, axis=1)
    w = pz / (2.0 * sem)  # 1 / (2 SEM) in ln p_z
    coef, *_ = np.linalg.lstsq(A * w[:, None], np.log(pz) * w, rcond=None)
    fit = np.exp(A @ coef)
    return float(np.mean(np.abs(fit - pz) <= 2.0 * sem))


def process_of(path):
    tag = os.path.basename(path)[:-4]  # kx<a>_ky<b>
    kx, ky = tag[2:].split("_ky")
    return float(kx), float(ky), f"{kx}:{ky}"


def path_ratio(kx, ky):
    e = np.array([kx, ky, 1.0])
    tr = e.sum()
    return float(np.linalg.norm(e - tr / 3.0) / abs(tr))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", default="data/dem")
    ap.add_argument("--model", default="data/models/calibrated.json")
    ap.add_argument("--nanopress", default="build/cli/nanopress")
    ap.add_argument("--strain-step", default="0.0005")
    a = ap.parse_args()
    files = sorted(glob.glob(os.path.join(a.data, "kx*.csv")))
    if not files:
        sys.exit(f"{a.data}: no averaged DEM curves (kx*_ky*.csv)")

    knots = [2, 4, 6, 8]
    print("## 1. A smooth curve per process: DEM loading rows (p_z >= 1 MPa) within 2 SEM\n")
    print("| process | rows | " + " | ".join(f"{k} knots" for k in knots) + " |")
    print("|---|---|" + "---|" * len(knots))
    shares = {k: [] for k in knots}
    for f in files:
        _, rho, pz, sem = loading_rows(f)
        s = [spline_share(rho, pz, sem, k) for k in knots]
        for k, v in zip(knots, s):
            shares[k].append(v)
        print(f"| {process_of(f)[2]} | {len(rho)} | " + " | ".join(f"{100 * v:.1f} %" for v in s) + " |")
    print("| mean | | " + " | ".join(f"{100 * np.mean(shares[k]):.1f} %" for k in knots) + " |\n")

    grid = np.round(np.arange(0.32, 0.701, 0.02), 4)
    names, ratios, R = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for f in files:
            rows, rho, pz, _ = loading_rows(f)
            kx, ky, name = process_of(f)
            out = os.path.join(tmp, "curve.csv")
            cmd = [a.nanopress, "point", "--model", a.model, "--process", f"{kx}:{ky}", "--density0", rows[0]["density"],
                   "--strain-step", a.strain_step, "--csv", out]
            r = subprocess.run(cmd, capture_output=True, text=True)
            if r.returncode != 0:
                sys.exit(f"failed: {' '.join(cmd)}\n{r.stderr}")
            m = [x for x in csv.DictReader(open(out)) if x["phase"] in ("load", "0")]
            mr = np.array([float(x["density"]) for x in m])
            mp = np.array([float(x["p_z"]) for x in m])
            keep = mp > 1e-4
            order = np.argsort(mr[keep])
            res = np.interp(grid, mr[keep][order], np.log(mp[keep][order])) - np.interp(grid, rho, np.log(pz))
            names.append(name)
            ratios.append(path_ratio(kx, ky))
            R.append(res)
    R = np.array(R)
    print(f"## 2. ln p_z(model) - ln p_z(DEM) at equal density [%] ({a.model}, step {a.strain_step})\n")
    print("| process | path ratio | " + " | ".join(f"{g:.2f}" for g in grid) + " |")
    print("|---|---|" + "---|" * len(grid))
    for n, q, r in zip(names, ratios, R):
        print(f"| {n} | {q:.3f} | " + " | ".join(f"{100 * v:+.1f}" for v in r) + " |")
    U, S, Vt = np.linalg.svd(R, full_matrices=False)
    share = S ** 2 / np.sum(S ** 2)
    print("\nSingular values " + ", ".join(f"{v:.3f}" for v in S[:4]) + "; share of the squared misfit "
          + ", ".join(f"{100 * v:.0f} %" for v in share[:4]) + "\n")
    for k in range(2):
        # sign: the mode's largest density entry positive
        sgn = 1.0 if Vt[k][np.argmax(np.abs(Vt[k]))] > 0 else -1.0
        print(f"Mode {k + 1} ({100 * share[k]:.0f} %), shape over density: " + " ".join(f"{sgn * v:+.2f}" for v in Vt[k]))
        amp = sorted(zip(ratios, names, sgn * U[:, k] * S[k]))
        print("  amplitude per process, by path ratio: " + ", ".join(f"{n} ({q:.2f}) {v:+.3f}" for q, n, v in amp) + "\n")


if __name__ == "__main__":
    main()
