#!/usr/bin/env python3
"""Does the DEM's yield stress depend on the Lode angle? Pairs of processes with the same
strain-path ratio |dev d eps| / tr d eps and different Lode parameters, compared at equal density.

usage: scripts/lode_pairs.py [--data data/dem] [--markdown]

The paper's surface (Eq. 14) is a function of (p, tau) only, and with the deviator direction kept
from the strain path (coaxiality, section 6) two processes with the same path ratio follow the
same (p, tau) path in the model: they differ only in how tau projects on z. In the DEM they can
differ in tau itself. For each pair this prints, at densities 0.30 ... 0.70, the mean stress p of
both (equal p says the hardening is the same), their tau / p and its ratio with its error (from
the four SEMs, first order), and the p_z ratio. The Lode parameter
mu = (2 e2 - e1 - e3) / (e1 - e3) of the compression-positive rate (kappa_x, kappa_y, 1), e1 >= e2
>= e3: -1 on the compression meridian (kappa_x = kappa_y < 1: z pressed hardest), +1 on the
extension meridian (kappa:1, two axes pressed alike), 0 in pure shear.
Standard library only.
"""
import argparse
import csv
import glob
import math
import os
import sys

DENSITIES = [0.30, 0.35, 0.40, 0.45, 0.50, 0.55, 0.60, 0.65, 0.70]


def process_of(path):
    kx, ky = os.path.basename(path)[:-4].split("_")
    return float(kx[2:]), float(ky[2:])


def ratio_and_lode(kx, ky):
    e = sorted([kx, ky, 1.0], reverse=True)
    tr = kx + ky + 1.0
    m = tr / 3.0
    dev = math.sqrt(sum((v - m) ** 2 for v in (kx, ky, 1.0)))
    lode = (2 * e[1] - e[0] - e[2]) / (e[0] - e[2]) if e[0] > e[2] else math.nan  # isotropic: none
    return dev / abs(tr), lode


def loading(path):
    with open(path, newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["phase"] == "load"]
    cols = ["density", "p", "p_sem", "tau", "tau_sem", "p_z", "p_z_sem"]
    return {c: [float(r[c]) for r in rows] for c in cols}


def at(curve, key, rho):
    x, y = curve["density"], curve[key]
    for i in range(1, len(x)):
        if x[i - 1] <= rho <= x[i]:
            t = (rho - x[i - 1]) / (x[i] - x[i - 1])
            return y[i - 1] + t * (y[i] - y[i - 1])
    return math.nan


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", default="data/dem")
    ap.add_argument("--markdown", action="store_true", help="one markdown table for docs/material.md")
    a = ap.parse_args()
    curves = {process_of(c): c for c in glob.glob(os.path.join(a.data, "kx*_ky*.csv"))}
    if not curves:
        sys.exit(f"{a.data}: no averaged curves kx*_ky*.csv")
    info = {k: ratio_and_lode(*k) for k in curves}
    # pairs: same path ratio to 1e-3, different Lode parameter
    keys = sorted(curves)
    pairs = [(p, q) for i, p in enumerate(keys) for q in keys[i + 1:]
             if abs(info[p][0] - info[q][0]) < 1e-3 and abs(info[p][1] - info[q][1]) > 0.1]
    # the one nearer the extension meridian first
    pairs = [(p, q) if info[p][1] > info[q][1] else (q, p) for p, q in pairs]
    name = lambda k: f"{k[0]:g}:{k[1]:g}"
    if a.markdown:
        print("| pair (Lode parameter) | path ratio | " + " | ".join(f"ρ = {r:.2f}" for r in DENSITIES) + " |")
        print("|---|---|" + "---|" * len(DENSITIES))
    for p, q in pairs:
        A, B = loading(curves[p]), loading(curves[q])
        cells = []
        if not a.markdown:
            print(f"{name(p)} (mu {info[p][1]:+.2f}) against {name(q)} (mu {info[q][1]:+.2f}), path ratio {info[p][0]:.3f}")
        for rho in DENSITIES:
            pa, pb = at(A, "p", rho), at(B, "p", rho)
            ta, tb = at(A, "tau", rho), at(B, "tau", rho)
            if not all(map(math.isfinite, (pa, pb, ta, tb))):
                cells.append("–")
                continue
            ratio = (ta / pa) / (tb / pb)
            rel = math.sqrt(sum((at(C, k + "_sem", rho) / at(C, k, rho)) ** 2 for C in (A, B) for k in ("p", "tau")))
            pz = at(A, "p_z", rho) / at(B, "p_z", rho)
            cells.append(f"{ratio:.3f} ± {ratio * rel:.3f}")
            if not a.markdown:
                print(f"  rho {rho:.2f}: p {pa:.4g} / {pb:.4g} ({pa / pb - 1:+.1%}), tau/p {ta / pa:.3f} / {tb / pb:.3f}, "
                      f"ratio {ratio:.3f} +- {ratio * rel:.3f}; p_z ratio {pz:.3f}")
        if a.markdown:
            print(f"| {name(p)} ({info[p][1]:+.2f}) / {name(q)} ({info[q][1]:+.2f}) | {info[p][0]:.3f} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
