#!/usr/bin/env python3
"""Provisional p_a(rho_plast) table from a DEM "1;1" curve (paper section 5: p_a is the
"1;1" curve in (rho_plast, p)).

Along the loading branch, rho_plast = rho - drho_ela(p) with Eq. (13),
drho_ela = integral_0^p rho / K(rho) dp, K(rho) = k1 rho + k2 rho exp(k3 rho) (Eq. 12, paper
coefficients). The integral is the trapezoid rule on the DEM rows. The table keeps rows where
both rho_plast and p increase strictly (DEM noise at the start makes p non-monotone) and
thins them to about --points values spaced evenly in log p above --p-min GPa.

usage: derive_pa_table.py DEM_CSV [--points 30] [--p-min 1e-3] [--json]
Standard library only.
"""
import argparse
import csv
import json
import math
import sys

K1, K2, K3 = 10.987, 0.638, 5.744  # GPa, GPa, 1 (paper, Eq. 12)


def bulk_modulus(rho):
    return K1 * rho + K2 * rho * math.exp(K3 * rho)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("csv")
    ap.add_argument("--points", type=int, default=30)
    ap.add_argument("--p-min", type=float, default=1e-3, help="smallest p kept [GPa]")
    ap.add_argument("--json", action="store_true", help="print the yield.p_a_table object only")
    a = ap.parse_args()

    rows = []
    with open(a.csv, newline="") as f:
        for r in csv.DictReader(f):
            if r["phase"] != "load":
                continue
            rows.append((float(r["density"]), float(r["p"])))
    if len(rows) < 3:
        sys.exit(f"{a.csv}: fewer than 3 loading rows")

    # Eq. (13) along the loading curve; p below 0 (adhesion pulls the loose packing) counts as 0
    integral = 0.0
    curve = []  # (rho, p, rho_plast)
    prev_rho, prev_p = rows[0][0], max(rows[0][1], 0.0)
    for rho, p in rows:
        p = max(p, 0.0)
        integral += 0.5 * (prev_rho / bulk_modulus(prev_rho) + rho / bulk_modulus(rho)) * (p - prev_p)
        curve.append((rho, p, rho - integral))
        prev_rho, prev_p = rho, p

    mono = []
    for rho, p, rp in curve:
        if p < a.p_min:
            continue
        if mono and (rp <= mono[-1][2] or p <= mono[-1][1]):
            continue
        mono.append((rho, p, rp))
    if len(mono) < 2:
        sys.exit(f"{a.csv}: no monotone part above p = {a.p_min} GPa")

    lo, hi = math.log(mono[0][1]), math.log(mono[-1][1])
    kept, next_log = [], lo
    step = (hi - lo) / max(a.points - 1, 1)
    for i, (rho, p, rp) in enumerate(mono):
        if math.log(p) >= next_log - 1e-12 or i == len(mono) - 1:
            kept.append((rho, p, rp))
            next_log = math.log(p) + step
    table = {"rho_plast": [round(k[2], 6) for k in kept], "p_a_GPa": [float(f"{k[1]:.6g}") for k in kept]}
    # rounding must not break strict monotonicity
    out_r, out_p = [], []
    for r, p in zip(table["rho_plast"], table["p_a_GPa"]):
        if out_r and (r <= out_r[-1] or p <= out_p[-1]):
            continue
        out_r.append(r)
        out_p.append(p)
    table = {"rho_plast": out_r, "p_a_GPa": out_p}
    if a.json:
        print(json.dumps(table))
        return
    print(f"# {len(out_r)} points from {a.csv}; drho_ela at the top of loading: {integral:.4f}")
    print("rho,p_GPa,rho_plast")
    for rho, p, rp in kept:
        print(f"{rho:.6f},{p:.6g},{rp:.6f}")
    print(json.dumps(table))


if __name__ == "__main__":
    main()
