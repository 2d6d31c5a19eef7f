#!/usr/bin/env python3
"""Regenerates the numbers of docs/material.md ("Stress tests", "Speed", "Against the DEM").

usage: benchmarks/material_report.py [--exe build/cli/nanopress] [--model data/models/paper.json]
                                     [--dem CURVE.csv ...] [--quick]
Runs `nanopress bench material --stress-tests` (10^6 fuzz increments unless --quick), the
point driver along the paper's processes (omega and stress-path slope tau_p along each, the
evidence for the tau_p treatment) and `nanopress point --compare` for each DEM curve given
(default: data/dem/*.csv when that campaign data set exists). Standard library only.
"""
import argparse
import csv
import glob
import os
import subprocess
import sys
import tempfile


def run(cmd):
    print("$ " + " ".join(cmd), flush=True)
    out = subprocess.run(cmd, capture_output=True, text=True)
    sys.stdout.write(out.stdout)
    if out.returncode != 0:
        sys.stdout.write(out.stderr)
        sys.exit(f"failed: {' '.join(cmd)}")
    return out.stdout


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--exe", default="build/cli/nanopress")
    ap.add_argument("--model", default="data/models/paper.json")
    ap.add_argument("--dem", nargs="*", default=None)
    ap.add_argument("--quick", action="store_true", help="10^4 fuzz increments instead of 10^6")
    a = ap.parse_args()

    bench = [a.exe, "bench", "material", "--model", a.model, "--stress-tests"]
    if a.quick:
        bench += ["--fuzz", "10000", "--tangent-samples", "200", "--updates", "100000"]
    run(bench)

    tmp = tempfile.mkdtemp()
    print("\n# omega and tau_p = dtau/dp along the paper's processes (model, loading)")
    print("process  steps  omega_min  omega_max  max|d omega| per step  tau_p range")
    for proc in ["1:1", "0.5:1", "0:1", "0:0.5", "0:0", "0:-0.1", "0:-0.2", "0:-0.3"]:
        path = os.path.join(tmp, "pt.csv")
        subprocess.run([a.exe, "point", "--model", a.model, "--process", proc, "--csv", path, "-q"], check=True)
        rows = [r for r in csv.DictReader(open(path)) if r["phase"] == "load" and r["plastic"] == "1"]
        om = [float(r["omega"]) for r in rows]
        jumps = max(abs(x - y) for x, y in zip(om[1:], om[:-1])) if len(om) > 1 else 0.0
        slopes = []
        for r0, r1 in zip(rows[:-1], rows[1:]):
            dp = float(r1["p"]) - float(r0["p"])
            if dp > 0:
                slopes.append((float(r1["tau"]) - float(r0["tau"])) / dp)
        print(f"{proc:8s} {len(rows):5d}  {min(om):9.3f}  {max(om):9.3f}  {jumps:21.3f}  "
              f"[{min(slopes):.3f}, {max(slopes):.3f}]" if slopes else "")

    dems = a.dem if a.dem is not None else sorted(glob.glob("data/dem/*.csv"))
    for d in dems:
        print(f"\n# against {d}")
        run([a.exe, "point", "--model", a.model, "--compare", d, "--compare-out", os.path.join(tmp, "cmp")])


if __name__ == "__main__":
    main()
