#!/usr/bin/env python3
"""Run time against error of the default single-action die scene; writes the table of docs/fem.md.

usage: benchmarks/fem_runtime_error.py [--nanopress build/cli/nanopress] [--scene examples/die_single_action.prm]
                                       [--write docs/fem.md] [--quick]

Every run is the scene to 5 GPa with unloading and ejection, one setting changed at a time.
Errors are relative to the finest run of the same study (the reference rows):
  rho_max : mean density at maximum load (5 GPa)
  field   : largest error of the density averaged over 4 x 4 bins of (r/R, z/h) at maximum load
  F_bot   : bottom punch force at maximum load (what the wall friction lets through)
  rho_end : mean density after ejection (springback)
  F_ej    : largest bottom punch force of the ejection (the push-out's ejection force)
Run time: wall time of the command (start-up included) and the CPU time of its processes (all
ranks together), on this machine; the machine is shared, so the CPU time is the steadier number.
"""
import argparse
import csv
import os
import re
import resource
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def read(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def binned(rows):
    x = [float(r["x"]) for r in rows]
    y = [float(r["y"]) for r in rows]
    d = [float(r["density"]) for r in rows]
    w = [float(r["weight"]) for r in rows]
    zmin, zmax, rmax = min(y), max(y), max(x)
    m, s = [0.0] * 16, [0.0] * 16
    for xi, yi, di, wi in zip(x, y, d, w):
        i = min(3, int(4 * xi / rmax))
        j = min(3, int(4 * (yi - zmin) / (zmax - zmin)))
        m[4 * j + i] += di * wi
        s[4 * j + i] += wi
    return [a / b for a, b in zip(m, s)]


def run(exe, scene, sets, ranks, work):
    out = tempfile.mkdtemp(dir=work)
    cmd = ([] if ranks == 1 else ["mpirun", "--allow-run-as-root", "--oversubscribe", "-np", str(ranks)])
    cmd += [exe, "press", scene, "--set", "Scene/Output directory=" + out, "--set", "Solver/Verbosity=0",
            "--set", "Scene/Write vtu=false"]
    for s in sets:
        cmd += ["--set", s]
    t = time.time()
    c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    wall = time.time() - t
    c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (c1.ru_utime + c1.ru_stime) - (c0.ru_utime + c0.ru_stime)
    name = re.search(r"set Output name\s*=\s*(\S+)", open(scene).read()).group(1)
    if p.returncode != 0:
        msg = (p.stderr.strip().splitlines() or ["?"])[-1]
        return {"ok": False, "time": wall, "cpu": cpu, "msg": msg}
    c = read(os.path.join(out, name + ".csv"))
    load = [r for r in c if r["phase"] == "load"]
    field = binned(read(os.path.join(out, name + "_maxload_field.csv")))
    its = sum(int(r["newton_iterations"]) for r in c)
    # density at exactly the target pressure (the last increment lands within the target tolerance)
    P1, P0 = float(load[-1]["punch_pressure"]), float(load[-2]["punch_pressure"])
    d1, d0 = float(load[-1]["density"]), float(load[-2]["density"])
    target = float(re.search(r"set Target pressure\s*=\s*(\S+)", open(scene).read()).group(1))
    rho_at = d0 + (d1 - d0) * (target - P0) / (P1 - P0) if P1 != P0 else d1
    eject = [float(r["bottom_force"]) for r in c if r["phase"] == "eject"]
    return {"ok": True, "time": wall, "cpu": cpu, "rho_max": rho_at, "F_bot": float(load[-1]["bottom_force"]),
            "F_ej": max(eject) if eject else float("nan"),
            "rho_end": float(c[-1]["density"]), "field": field, "incs": len(c), "its": its / len(c),
            "cuts": sum(int(r["cuts"]) for r in c), "P": float(load[-1]["punch_pressure"])}


def err(a, b, key):
    if key == "field":
        return max(abs(x - y) / y for x, y in zip(a["field"], b["field"]))
    return abs(a[key] - b[key]) / abs(b[key])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--nanopress", default=os.path.join(ROOT, "build", "cli", "nanopress"))
    ap.add_argument("--scene", default=os.path.join(ROOT, "examples", "die_single_action.prm"))
    ap.add_argument("--write", default=None, help="docs/fem.md: replace the table between its markers")
    ap.add_argument("--quick", action="store_true", help="skip the most expensive reference runs")
    a = ap.parse_args()
    work = tempfile.mkdtemp(prefix="fem_bench_")
    studies = [
        ("mesh (Q2)", "Mesh/Refinement", ["0", "1", "2"] + ([] if a.quick else ["3"]), []),
        ("mesh (Q1)", "Mesh/Refinement", ["1", "2", "3"], ["Mesh/Degree=1"]),
        ("strain increment", "Loading/Strain increment", ["0.04", "0.02", "0.01", "0.005", "0.0025", "0.00125"], []),
        # the paper's literal flow direction (docs/material.md, "Flow direction"): several roots
        # at soft states, so the increments do not converge and cost cuts
        ("strain increment, implicit flow direction", "Loading/Strain increment", ["0.02", "0.01", "0.005", "0.0025"],
         ["Material/Flow direction=implicit"]),
        # the push-out's travel per increment over the die's edge (inside it the part only slides)
        ("push increment", "Loading/Push increment", ["0.05", "0.02", "0.01", "0.005"], []),
        ("Newton tolerance", "Solver/Newton tolerance", ["1e-3", "1e-4", "1e-5", "1e-7"], []),
        # each point's local return (the material's default 1e-11 on its scaled residuals)
        ("local tolerance", "Material/Local tolerance", ["1e-5", "1e-7", "1e-9", "1e-11", "1e-12"], []),
        # the model the pipeline calibrates from data/dem (softening, reverse loading, apex steepness)
        ("strain increment, calibrated model", "Loading/Strain increment", ["0.02", "0.01", "0.005", "0.0025", "0.00125"],
         ["Material/Model file=data/models/calibrated.json"]),
    ]
    lines = ["| study | setting | wall [s] | CPU [s] | increments | Newton it./incr. | cuts | rho at 5 GPa | err rho_max | err field | err F_bot | err rho_end | err F_ej |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for title, key, values, extra in studies:
        res = []
        for v in values:
            r = run(a.nanopress, a.scene, extra + [key + "=" + v], 1, work)
            res.append((v, r))
            print(title, v, "%.1f s" % r["time"], "ok" if r["ok"] else r["msg"], flush=True)
        ok = [(v, r) for v, r in res if r["ok"]]
        ref = ok[-1][1] if ok else None
        for v, r in res:
            if not r["ok"]:
                lines.append("| %s | %s = %s | %.1f | %.1f | failed: %s | | | | | | | | |" % (title, key.split("/")[1], v, r["time"], r["cpu"], r["msg"][:70]))
                continue
            e = ["(reference)"] * 5 if r is ref else ["%.2e" % err(r, ref, k) for k in ("rho_max", "field", "F_bot", "rho_end", "F_ej")]
            lines.append("| %s | %s = %s | %.1f | %.1f | %d | %.2f | %d | %.4f | %s | %s | %s | %s | %s |" % (
                title, key.split("/")[1], v, r["time"], r["cpu"], r["incs"], r["its"], r["cuts"], r["rho_max"], *e))
    # parallel: the default scene on 1 and 2 ranks, direct and GMRES + AMG
    par = ["", "| ranks | linear solver | run time [s] | speed-up | rho at 5 GPa |", "|---|---|---|---|---|"]
    for solver in ("direct", "gmres-amg"):
        base = None
        for n in (1, 2):
            r = run(a.nanopress, a.scene, ["Solver/Linear solver=" + solver], n, work)
            print("ranks", n, solver, "%.1f s" % r["time"], flush=True)
            if not r["ok"]:
                par.append("| %d | %s | %.1f | failed: %s | |" % (n, solver, r["time"], r["msg"][:60]))
                continue
            base = base or r["time"]
            par.append("| %d | %s | %.1f | %.2f | %.4f |" % (n, solver, r["time"], base / r["time"], r["rho_max"]))
    table = "\n".join(lines + par)
    print(table)
    if a.write:
        doc = open(a.write).read()
        start, end = "<!-- fem_runtime_error:start -->", "<!-- fem_runtime_error:end -->"
        i, j = doc.index(start) + len(start), doc.index(end)
        stamp = "\n_Generated by `benchmarks/fem_runtime_error.py` on %s (%d cores)._\n\n" % (
            time.strftime("%Y-%m-%d"), os.cpu_count())
        open(a.write, "w").write(doc[:i] + stamp + table + "\n" + doc[j:])


if __name__ == "__main__":
    sys.exit(main())
