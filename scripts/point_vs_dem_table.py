#!/usr/bin/env python3
"""The material point driver against the averaged DEM curves, one row per process.

usage: scripts/point_vs_dem_table.py [--nanopress build/cli/nanopress] [--model data/models/calibrated.json]
                                     [--data data/dem] [--strain-step 0.0005]
                                     [--flow-direction implicit|secant] [--floor GPa]

Runs `nanopress point --compare data/dem/<process>.csv` for every averaged curve and prints the
markdown table of docs/material.md, "Against the DEM": the unloaded density against the DEM's
(last row, +- 2 SEM), how many error bars apart, the unloading p_z RMS at equal density, and the
loading density error at p_z = 0.1, 1 and 5 GPa, its RMS over the whole loading curve, and the
share of the DEM's loading rows whose p_z the model meets within 2 SEM at equal density. Then the
summary lines: the unloaded densities (RMS, largest miss, how many within 2 SEM), the sheared
unloading branches (RMS of their p_z RMS), the loading (RMS at 0.1 GPa, largest at 1 and 5 GPa)
and the range of the within-2-SEM shares. Last, the loading by density band as `point --compare`
prints it: per process and band of 0.05 in density, the DEM's loading rows met within 2 SEM and the
mean relative p_z error (model - DEM) / DEM at equal density where p_z >= 1 MPa, which shows where
along the curve the misses lie. With --floor F, also the shares within 2 SEM + F (the criterion of
the FE test on the DEM paths, tests/fem/test_fem.cpp, F = 1e-3 GPa) and what the DEM's exact mean
would meet with it, P(|t| <= 2 + F / SEM) averaged over the rows. Only the standard library;
nothing is written but stdout.
"""
import argparse
import bisect
import csv
import glob
import math
import os
import re
import subprocess
import sys
import tempfile


def t_within(x, dof):
    """P(|T| <= x), Student's t with dof >= 1 (constitutive/src/curve_compare.cpp's student_t_within)."""
    theta = math.atan(abs(x) / math.sqrt(dof))
    s, c2 = math.sin(theta), math.cos(theta) ** 2
    total, term = 1.0, 1.0
    if dof % 2 == 0:
        for k in range(2, dof - 1, 2):
            term *= c2 * (k - 1) / k
            total += term
        return s * total
    for k in range(2, dof - 2, 2):
        term *= c2 * k / (k + 1)
        total += term
    return 2.0 / math.pi * (theta + (s * math.cos(theta) * total if dof > 1 else 0.0))


def floor_shares(curve, point_csv, floor):
    """(rows, met within 2 SEM + floor, expected of the DEM's exact mean) over the DEM's loading rows
    that the model's loading covers, p_z at equal density interpolated linearly as `point --compare` does."""
    with open(point_csv, newline="") as f:
        model = [(float(r["density"]), float(r["p_z"])) for r in csv.DictReader(f) if r["phase"] == "load"]
    model.sort()
    densities = [x for x, _ in model]
    with open(curve, newline="") as f:
        dem = [r for r in csv.DictReader(f) if r["phase"] == "load"]
    rows, met, expected = 0, 0, 0.0
    for r in dem:
        rho, pz, sem = float(r["density"]), float(r["p_z"]), float(r["p_z_sem"])
        if len(model) < 2 or rho < densities[0] or rho > densities[-1]:
            continue
        k = min(max(bisect.bisect_left(densities, rho), 1), len(model) - 1)  # densities[k - 1] < rho <= densities[k]
        (x0, y0), (x1, y1) = model[k - 1], model[k]
        mv = y1 if x1 == x0 else y0 + (y1 - y0) * (rho - x0) / (x1 - x0)
        rows += 1
        met += abs(mv - pz) <= 2 * sem + floor
        n_real = int(float(r.get("realizations") or 0))
        if n_real < 2:
            expected = math.nan
        else:  # realizations that agree (SEM 0) lie within the floor of their exact mean
            expected += t_within(2.0 + floor / sem, n_real - 1) if sem > 0 else 1.0
    return rows, met, expected


def last_row(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return rows[-1]


def run_point(np_bin, model, curve, step, flow, workdir):
    out = os.path.join(workdir, os.path.basename(curve) + ".point.csv")
    cmd = [np_bin, "point", "--model", model, "--compare", curve, "--strain-step", str(step), "--flow-direction", flow,
           "--csv", out]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{r.stdout}\n{r.stderr}")
    text = r.stdout + r.stderr
    unload = re.search(r"unloaded density: DEM ([0-9.]+), model ([0-9.]+)", text)
    pz_unload = re.search(r"^\s*unload\s+p_z\s+\d+\s+([0-9.eE+-]+)", text, re.M)
    at = {float(m.group(1)): float(m.group(2))
          for m in re.finditer(r"p_z =\s*([0-9.]+) GPa: rho_model - rho_DEM = ([+-][0-9.]+)", text)}
    # loading p_z at the DEM's densities within 2 SEM of the DEM's (share of its rows), and the
    # density RMS at equal p_z over the whole loading curve
    within = re.search(r"^\s*load\s+p_z\s+\d+\s+\S+\s+\S+\s+([0-9.]+) %", text, re.M)
    load_rms = re.search(r"loading density at equal p_z: rms ([0-9.eE+-]+)", text)
    at["within"] = float(within.group(1)) if within else math.nan
    # the share a curve equal to the DEM's exact mean would meet (Student's t of its realizations)
    exact = re.search(r"^\s*load\s+p_z\s+\d+\s+\S+\s+\S+\s+[0-9.]+ % \(exact mean: ([0-9.]+) %\)", text, re.M)
    at["exact_mean"] = float(exact.group(1)) if exact else math.nan
    at["rms"] = float(load_rms.group(1)) if load_rms else math.nan
    if not unload:
        sys.exit(f"no unloaded density in the output of {' '.join(cmd)}")
    # `point --compare`'s loading p_z by density band: (lo, hi) -> (within, rows, mean relative)
    at["bands"] = {(float(m.group(1)), float(m.group(2))): (int(m.group(3)), int(m.group(4)),
                                                            float(m.group(5)) / 100 if m.group(5) else math.nan)
                   for m in re.finditer(r"^\s*rho ([0-9.]+)-([0-9.]+):\s*(\d+) of\s*(\d+) within, (?:([+-][0-9.]+) %|-)",
                                        text, re.M)}
    return float(unload.group(1)), float(unload.group(2)), (float(pz_unload.group(1)) if pz_unload else math.nan), at


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--nanopress", default="build/cli/nanopress")
    ap.add_argument("--model", default="data/models/calibrated.json")
    ap.add_argument("--data", default="data/dem")
    ap.add_argument("--strain-step", type=float, default=0.0005)
    ap.add_argument("--flow-direction", choices=["implicit", "secant"], default="implicit")
    ap.add_argument("--floor", type=float, default=0.0,
                    help="also count loading rows within 2 SEM + this [GPa] (the FE test's 1e-3)")
    a = ap.parse_args()
    curves = sorted(glob.glob(os.path.join(a.data, "kx*_ky*.csv")))
    if not curves:
        sys.exit(f"{a.data}: no averaged curves kx*_ky*.csv")
    rows = []
    expected_inside = []  # P(|t| <= 2) of each unloaded density: what the DEM's exact mean would meet
    with tempfile.TemporaryDirectory() as work:
        for c in curves:
            last = last_row(c)
            sem = float(last["density_sem"])
            n_real = int(float(last.get("realizations") or 0))
            expected_inside.append(t_within(2.0, n_real - 1) if n_real >= 2 else math.nan)
            # the process as the file names it: kx0_ky-0.1.csv -> 0:-0.1
            m = re.match(r"kx(.+)_ky(.+)\.csv$", os.path.basename(c))
            process = f"{m.group(1)}:{m.group(2)}"
            dem, model, pz_rms, at = run_point(a.nanopress, a.model, c, a.strain_step, a.flow_direction, work)
            if a.floor > 0:
                at["floor"] = floor_shares(c, os.path.join(work, os.path.basename(c) + ".point.csv"), a.floor)
            rows.append((process, dem, 2 * sem, model, pz_rms, at))
    print("| process | ρ unloaded, DEM ± 2 SEM | model | model − DEM | error bars apart | unloading p_z at equal ρ, RMS [GPa] "
          "| loading ρ, model − DEM, at p_z = 0.1 / 1 / 5 GPa | loading ρ RMS at equal p_z | loading p_z within 2 SEM |")
    print("|---|---|---|---|---|---|---|---|---|")
    misses, inside = [], 0
    for process, dem, two_sem, model, pz_rms, at in rows:
        d = model - dem
        misses.append(d)
        ratio = abs(d) / two_sem if two_sem > 0 else math.inf
        inside += ratio <= 1.0
        loads = " / ".join(f"{at.get(p, math.nan):+.4f}" for p in (0.1, 1.0, 5.0))
        print(f"| {process} | {dem:.4f} ± {two_sem:.4f} | {model:.4f} | {d:+.4f} | {ratio:.1f} | {pz_rms:.3g} | {loads} "
              f"| {at['rms']:.4f} | {at['within']:.0f} % |")
    rms = math.sqrt(sum(d * d for d in misses) / len(misses))
    worst = max(misses, key=abs)
    expected = sum(expected_inside)
    ceiling = f"; the DEM's exact mean: {expected:.1f} in expectation" if math.isfinite(expected) else ""
    print(f"\nunloaded density: RMS {rms:.4f}, largest miss {worst:+.4f}, {inside} of {len(rows)} within 2 SEM "
          f"({a.model}, strain step {a.strain_step}, {a.flow_direction} flow direction{ceiling})")
    # the numbers docs/material.md compares models and fit settings by
    sheared = [r[4] for r in rows if r[0] != "1:1" and math.isfinite(r[4])]
    branch = math.sqrt(sum(x * x for x in sheared) / len(sheared)) if sheared else math.nan
    at01 = [r[5].get(0.1, math.nan) for r in rows]
    load01 = math.sqrt(sum(x * x for x in at01) / len(at01))
    worst1 = max(abs(r[5].get(1.0, math.nan)) for r in rows)
    worst5 = max(abs(r[5].get(5.0, math.nan)) for r in rows)
    print(f"unloading branches: p_z RMS at equal density over the {len(sheared)} sheared processes {branch:.3f} GPa; "
          f"loading density error: RMS {load01:.4f} at p_z = 0.1 GPa, largest {worst1:.4f} at 1 GPa, {worst5:.4f} at 5 GPa")
    shares = [r[5]["within"] for r in rows if math.isfinite(r[5]["within"])]
    if shares:
        print(f"loading p_z within 2 SEM of the DEM at the DEM's densities: {min(shares):.0f} … {max(shares):.0f} % "
              f"of the rows per process, mean {sum(shares) / len(shares):.0f} %")
        exact = [r[5]["exact_mean"] for r in rows if math.isfinite(r[5]["exact_mean"])]
        if exact:
            print(f"a curve equal to the DEM's exact mean would meet {sum(exact) / len(exact):.0f} % of them in expectation "
                  "(the SEM of a few realizations is itself uncertain: Student's t, `point --compare`)")
    if a.floor > 0:
        print(f"\nloading p_z within 2 SEM + {a.floor:g} GPa: per process met / what the DEM's exact mean would meet")
        print("\n| process | rows | met | exact mean |\n|---|---|---|---|")
        tot = [0, 0, 0.0]
        for r in rows:
            n, met, exp = r[5]["floor"]
            tot = [tot[0] + n, tot[1] + met, tot[2] + exp]
            print(f"| {r[0]} | {n} | {100 * met / n:.1f} % | {100 * exp / n:.1f} % |")
        print(f"| all | {tot[0]} | {100 * tot[1] / tot[0]:.1f} % | {100 * tot[2] / tot[0]:.1f} % |")
    bands = sorted({b for r in rows for b in r[5]["bands"]})
    if bands:
        print("\nloading by density band (`point --compare`): the DEM's rows met within 2 SEM, and the mean relative "
              "p_z error at equal density where p_z >= 1 MPa\n")
        print("| process | " + " | ".join(f"{lo:.2f}–{hi:.2f}" for lo, hi in bands) + " |")
        print("|---|" + "---|" * len(bands))
        totals = {b: [0, 0] for b in bands}
        for process, _, _, _, _, at in rows:
            cells = []
            for b in bands:
                inside, n, rel = at["bands"].get(b, (0, 0, math.nan))
                totals[b][0] += inside
                totals[b][1] += n
                cells.append("–" if not n else f"{inside}/{n}" + (f", {100 * rel:+.1f} %" if math.isfinite(rel) else ""))
            print(f"| {process} | " + " | ".join(cells) + " |")
        print("| all | " + " | ".join(f"{100 * totals[b][0] / totals[b][1]:.0f} %" if totals[b][1] else "–"
                                      for b in bands) + " |")


if __name__ == "__main__":
    main()
