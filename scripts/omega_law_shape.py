#!/usr/bin/env python3
"""How well Eq. (22)'s line describes the DEM's omega: fits of the omega column of a calibration
report (section 4 of docs/calibration.md, or a report of `calibrate --flow-direction secant`).

usage: scripts/omega_law_shape.py [docs/calibration.md] [--min-weight 80]

Reads the table "| process | ρ_plast | τ_p | ω | interval | weight |" and fits, by least squares
weighted as the calibration weighs (its weight column), over the well-conditioned points (weight
above --min-weight; the rest have n and t nearly parallel, where Eq. 21 is ill-conditioned):
the line of Eq. (22), omega = c0 + c1 tau_p; the line with a rho_plast term; and the line plus
exp(-tau_p / 0.04), a steep rise towards the isotropic axis. Prints each fit's coefficients and
RMS, and the measured omega of the nearly isotropic points against the line. numpy only.
"""
import argparse
import sys

import numpy as np


def read_omega_table(path):
    rows, on = [], False
    for line in open(path, encoding="utf-8"):
        if line.startswith("| process | ρ_plast | τ_p | ω |"):
            on = True
            continue
        if not on:
            continue
        if not line.startswith("|"):
            if rows:
                break
            continue
        c = [x.strip() for x in line.strip().strip("|").split("|")]
        if c[0].startswith("---"):
            continue
        try:
            rows.append((c[0], float(c[1]), float(c[2]), float(c[3]), float(c[5])))
        except ValueError:
            pass
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("report", nargs="?", default="docs/calibration.md")
    ap.add_argument("--min-weight", type=float, default=80.0)
    a = ap.parse_args()
    rows = read_omega_table(a.report)
    if not rows:
        sys.exit(f"{a.report}: no omega table (section 4)")
    rho, tp, om, w = np.array([r[1:] for r in rows]).T
    m = w > a.min_weight
    print(f"{a.report}: {len(rows)} points, {m.sum()} with weight > {a.min_weight:g}")
    fits = {
        "line: c0 + c1 tau_p": np.c_[np.ones_like(tp), tp],
        "with rho_plast: c0 + c2 (rho_plast - 0.6) + c1 tau_p": np.c_[np.ones_like(tp), tp, rho - 0.6],
        "with a rise: c0 + c1 tau_p + c3 exp(-tau_p / 0.04)": np.c_[np.ones_like(tp), tp, np.exp(-tp / 0.04)],
    }
    line = None
    for name, X in fits.items():
        W = np.sqrt(w[m])
        c, *_ = np.linalg.lstsq(X[m] * W[:, None], om[m] * W, rcond=None)
        rms = np.sqrt(np.mean((om[m] - X[m] @ c) ** 2))
        if line is None:
            line = c
        print(f"  {name}: coefficients {', '.join(f'{v:.4g}' for v in c)}; RMS {rms:.4f}")
    near = [(r[0], r[1], r[2], r[3]) for r, keep in zip(rows, m) if keep and r[2] < 0.06]
    if near:
        print("  nearly isotropic points (tau_p < 0.06): process, rho_plast, tau_p, omega measured / line")
        for p, rp, t, o in near:
            print(f"    {p} {rp:g} {t:.4f} {o:.3f} / {line[0] + line[1] * t:.3f}")


if __name__ == "__main__":
    main()
