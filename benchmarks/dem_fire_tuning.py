#!/usr/bin/env python3
"""FIRE settings against iteration count, on the floppy low-density part of a compaction.

Reproduces the FIRE measurements of docs/dem.md section 7: N = 1000, process "1;1",
150 steps of 0.001 from rho0 = 0.24, one run per setting. Usage:

    benchmarks/dem_fire_tuning.py --nanopress build/cli/nanopress

Plain Python 3. A benchmark, not a test: minutes (the unstable settings are slow).
"""
import argparse
import csv
import os
import subprocess

SETTINGS = [
    ("defaults (dt_max 0.5, alpha 0.1, N_delay 5)", []),
    ("dt_max 0.3", ["--fire-dt-max", "0.3"]),
    ("dt_max 1.0", ["--fire-dt-max", "1.0"]),
    ("initial dt_max 0.5 (as the steps)", ["--initial-fire-dt-max", "0.5"]),
    ("alpha_start 0.25, N_delay 20 (FIRE 2.0)", ["--fire-alpha-start", "0.25", "--fire-n-delay", "20"]),
    ("alpha_start 0.25, N_delay 5", ["--fire-alpha-start", "0.25"]),
]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--nanopress", default="build/cli/nanopress")
    ap.add_argument("--workdir", default="build/fire_tuning")
    args = ap.parse_args()
    os.makedirs(args.workdir, exist_ok=True)
    print("| setting | initial relaxation iterations | iterations per step | time [s] | p_z at step 150 [GPa] |")
    print("|---|---|---|---|---|")
    for k, (label, extra) in enumerate(SETTINGS):
        path = os.path.join(args.workdir, "fire_%d.csv" % k)
        subprocess.run([args.nanopress, "dem", "run", "--process", "1:1", "--particles", "1000", "--seed", "1",
                        "--max-steps", "150", "--strain-step", "0.001", "--quiet", "--csv", path,
                        "--output", os.path.join(args.workdir, "fire_%d.h5" % k)] + extra, check=True)
        with open(path) as f:
            rows = list(csv.DictReader(f))
        its = [int(r["iterations"]) for r in rows[1:]]
        print("| %s | %s | %.0f | %.1f | %.5f |" % (label, rows[0]["iterations"], sum(its) / len(its),
                                                   sum(float(r["seconds"]) for r in rows), float(rows[-1]["p_z"])),
              flush=True)


if __name__ == "__main__":
    main()
