#!/usr/bin/env python3
"""Run time against error of the DEM numerical settings (issue: DEM speed), for docs/performance.md.

For each group (equilibrium tolerance, strain step, attraction cutoff, particle number) the study
runs `nanopress dem run` for several seeds at every value and compares each run with the group's
tight reference of the SAME seed (same initial structure): the paired difference removes most of
the realization-to-realization scatter, and its standard error over seeds says how well the
difference is known. Errors: density at p_z = 0.1, 1 and 5 GPa on loading and the unloading
density change drho_u. Cost: FIRE iterations (deterministic) and seconds (this machine, shared).

Runs are cached as JSON summaries under --results (committed, so the document can be regenerated
without rerunning); a cached run is never repeated. Two single-threaded runs go in parallel
(--jobs), the fastest way to use two cores for many small runs.

    benchmarks/dem_performance_study.py --nanopress build/cli/nanopress --jobs 2
    benchmarks/dem_performance_study.py --report-only      # rewrite docs/performance.md from the cache

Plain Python 3 (standard library only). A benchmark, not a test: it takes an hour or more.
"""
import argparse
import concurrent.futures
import csv
import hashlib
import json
import math
import os
import subprocess
import sys
import tempfile
import time

from dem_settings_study import density_at  # density on the loading branch at a given p_z

# (group, label, options); the first entry of each group is its reference.
GROUPS = {
    "tolerance": [
        ("1e-5 (reference)", ["--force-tolerance", "1e-5", "--torque-tolerance", "1e-5"]),
        ("1e-4", ["--force-tolerance", "1e-4", "--torque-tolerance", "1e-4"]),
        ("3e-4", ["--force-tolerance", "3e-4", "--torque-tolerance", "3e-4"]),
        ("1e-3", ["--force-tolerance", "1e-3", "--torque-tolerance", "1e-3"]),
        ("3e-3", ["--force-tolerance", "3e-3", "--torque-tolerance", "3e-3"]),
    ],
    "strain step": [
        ("0.00025 (reference)", ["--strain-step", "0.00025"]),
        ("0.0005", ["--strain-step", "0.0005"]),
        ("0.001", ["--strain-step", "0.001"]),
        ("0.002", ["--strain-step", "0.002"]),
        ("0.004", ["--strain-step", "0.004"]),
    ],
    "attraction cutoff": [
        ("15 nm (reference)", ["--adhesion-cutoff", "15"]),
        ("12 nm, switch 1 nm", ["--adhesion-cutoff", "12"]),
        ("11 nm, switch 0.5 nm", ["--adhesion-cutoff", "11", "--adhesion-switch", "0.5"]),
        ("10.5 nm, switch 0.5 nm", ["--adhesion-cutoff", "10.5", "--adhesion-switch", "0.5"]),
    ],
}
# The protocol study at the campaign's size: whole protocols (step and tolerance together) against a
# tight reference, at N = 4000 where one run's realization scatter is small enough (<= 0.1-0.3
# density points) that a few seeds resolve a bias of the size of the paper's 0.3 %.
PROTOCOLS = [
    ("step 0.0005, tolerance 1e-5 (reference)", ["--strain-step", "0.0005", "--force-tolerance", "1e-5",
                                                 "--torque-tolerance", "1e-5", "--overshoot-ends"]),
    ("step 0.0005, tolerance 1e-4 (paper)", ["--strain-step", "0.0005", "--force-tolerance", "1e-4",
                                             "--torque-tolerance", "1e-4", "--overshoot-ends"]),
    ("step 0.002, tolerance 1e-4", ["--strain-step", "0.002", "--force-tolerance", "1e-4", "--torque-tolerance",
                                    "1e-4", "--overshoot-ends"]),
    ("step 0.002, tolerance 3e-4", ["--strain-step", "0.002", "--force-tolerance", "3e-4", "--torque-tolerance",
                                    "3e-4", "--overshoot-ends"]),
    ("step 0.002, tolerance 1e-3 (campaign)", ["--strain-step", "0.002", "--force-tolerance", "1e-3",
                                               "--torque-tolerance", "1e-3", "--overshoot-ends"]),
    # the branches landing on p_max and 0 (the driver's default since 2026-12-17)
    ("step 0.002, tolerance 3e-4, landing", ["--strain-step", "0.002", "--force-tolerance", "3e-4",
                                             "--torque-tolerance", "3e-4", "--dense-step-factor", "1"]),
    ("step 0.001, tolerance 3e-4, landing", ["--strain-step", "0.001", "--force-tolerance", "3e-4",
                                             "--torque-tolerance", "3e-4", "--dense-step-factor", "1"]),
    # the dem run defaults: step 0.001, 0.002 from rho = 0.5 on
    ("step 0.001 (0.002 from ρ = 0.5), tolerance 3e-4, landing (default)",
     ["--strain-step", "0.001", "--force-tolerance", "3e-4", "--torque-tolerance", "3e-4"]),
    # the same with the tenuous network below rho = 0.35 in steps of 0.002 as well
    ("step 0.001 (0.002 below ρ = 0.35 and from ρ = 0.5 on), tolerance 3e-4, landing",
     ["--strain-step", "0.001", "--force-tolerance", "3e-4", "--torque-tolerance", "3e-4",
      "--dilute-step-factor", "2", "--dilute-density", "0.35"]),
]
# Settings fixed for every group unless the group varies them (the paper's protocol).
COMMON = ["--strain-step", "0.0005", "--force-tolerance", "1e-4", "--torque-tolerance", "1e-4"]


def merged(options):
    """COMMON overridden by `options` (CLI11 takes the last value)."""
    return COMMON + options


def effective(options):
    """Option -> value with the last occurrence winning, as the command line reads them."""
    out, k = {}, 0
    while k < len(options):
        if k + 1 < len(options) and not options[k + 1].startswith("--"):
            out[options[k]] = options[k + 1]
            k += 2
        else:
            out[options[k]] = ""
            k += 1
    defaults = {"--adhesion-cutoff": "12", "--adhesion-switch": "1"}
    return {key: v for key, v in sorted(out.items()) if defaults.get(key) != v}


def run_key(process, particles, seed, options):
    """Same key for option lists that mean the same run (a default given or not)."""
    text = json.dumps([process, particles, seed, effective(options)], sort_keys=True)
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def migrate_cache(results):
    """Renames cache entries written under an older key scheme."""
    for name in os.listdir(results):
        if not name.endswith(".json") or name.startswith("bench_"):
            continue
        path = os.path.join(results, name)
        with open(path) as f:
            run = json.load(f)
        key = run_key(run["process"], run["particles"], run["seed"], run["options"])
        if name != key + ".json":
            target = os.path.join(results, key + ".json")
            if os.path.exists(target):
                os.remove(path)
            else:
                os.replace(path, target)


def summarise(rows):
    rho_max = max(float(r["density"]) for r in rows)
    its = [int(r["iterations"]) for r in rows[1:]]
    return {
        "rho_0.1": density_at(rows, 0.1),
        "rho_1": density_at(rows, 1.0),
        "rho_5": rho_max,
        "drho_u": rho_max - float(rows[-1]["density"]),
        "steps": len(rows) - 1,
        "iterations": sum(its),
        "initial_iterations": int(rows[0]["iterations"]),
        "seconds": sum(float(r["seconds"]) for r in rows),
        "profile": iteration_profile(rows),
    }


def iteration_profile(rows):
    """Steps and iterations per density band of 0.05 on loading, and on unloading."""
    bands = {}
    for r in rows[1:]:
        key = "unload" if r["phase"] == "unload" else "%.2f" % (math.floor(float(r["density"]) / 0.05) * 0.05)
        b = bands.setdefault(key, [0, 0])
        b[0] += 1
        b[1] += int(r["iterations"])
    return bands


def run_one(nanopress, results, process, particles, seed, options):
    key = run_key(process, particles, seed, options)
    path = os.path.join(results, key + ".json")
    if os.path.exists(path):
        with open(path) as f:
            return json.load(f)
    with tempfile.TemporaryDirectory() as tmp:
        csv_path = os.path.join(tmp, "curve.csv")
        cmd = [nanopress, "dem", "run", "-q", "--threads", "1", "--process", process, "--particles",
               str(particles), "--seed", str(seed), "--output", os.path.join(tmp, "run.h5"), "--csv", csv_path]
        cmd += options
        t0 = time.time()
        proc = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.time() - t0
        if proc.returncode != 0:
            raise RuntimeError("failed: %s\n%s" % (" ".join(cmd), proc.stderr))
        with open(csv_path) as f:
            rows = list(csv.DictReader(f))
    out = {"process": process, "particles": particles, "seed": seed, "options": options,
           "wall_seconds": wall, "date": time.strftime("%Y-%m-%d %H:%M"), "summary": summarise(rows)}
    tmp_path = path + ".tmp"
    with open(tmp_path, "w") as f:
        json.dump(out, f, indent=1)
    os.replace(tmp_path, path)  # never a half-written cache entry
    print("  done %-40s seed %d: %d steps, %d iterations, %.0f s" %
          (" ".join(options), seed, out["summary"]["steps"], out["summary"]["iterations"], wall), flush=True)
    return out


def mean_sem(values):
    values = [v for v in values if not math.isnan(v)]
    n = len(values)
    if n == 0:
        return float("nan"), float("nan")
    m = sum(values) / n
    if n == 1:
        return m, float("nan")
    var = sum((v - m) ** 2 for v in values) / (n - 1)
    return m, math.sqrt(var / n)


def fmt(m, s, scale=100.0, digits=2):
    if math.isnan(m):
        return "-"
    if math.isnan(s):
        return "%+.*f" % (digits, scale * m)
    return "%+.*f ± %.*f" % (digits, scale * m, digits, scale * s)


def protocol_jobs(args):
    """Seed by seed, so that an interrupted study leaves whole seeds; longest runs first."""
    return [(args.protocol_process, args.protocol_particles, seed, merged(options))
            for seed in range(1, args.protocol_seeds + 1) for _, options in PROTOCOLS]


def jobs_for(args):
    if args.protocol_only:
        return protocol_jobs(args)
    jobs = []
    for seed in range(1, args.seeds + 1):
        for group, entries in GROUPS.items():
            for label, options in entries:
                jobs.append((args.process, args.particles, seed, merged(options)))
    for particles in args.sizes:
        for seed in range(1, args.size_seeds + 1):
            jobs.append((args.process, particles, seed, merged(args.candidate)))
    for seed in range(1, args.seeds + 1):  # the candidate default against the tolerance reference
        jobs.append((args.process, args.particles, seed, merged(args.candidate)))
    jobs += protocol_jobs(args)
    seen, unique = set(), []
    for j in jobs:
        k = run_key(*j)
        if k not in seen:
            seen.add(k)
            unique.append(j)
    return unique


def cached(args, process, particles, seed, options):
    path = os.path.join(args.results, run_key(process, particles, seed, options) + ".json")
    if not os.path.exists(path):
        return None
    with open(path) as f:
        return json.load(f)


QUANTITIES = [("rho_0.1", "ρ(0.1 GPa)"), ("rho_1", "ρ(1 GPa)"), ("rho_5", "ρ(5 GPa)"), ("drho_u", "Δρ_u")]


def group_table(args, entries, particles, process=None, seeds=None):
    """Rows: each setting's paired differences to the reference (first entry), per seed."""
    process = process or args.process
    seeds = seeds or args.seeds
    lines = ["| setting | " + " | ".join("Δ" + q[1] for q in QUANTITIES) +
             " | iterations/step | run time [s] | cost vs reference | seeds |",
             "|---|" + "---|" * (len(QUANTITIES) + 4)]
    ref_label, ref_opts = entries[0]
    for label, options in entries:
        diffs = {q: [] for q, _ in QUANTITIES}
        its, secs, ref_its, n = [], [], [], 0
        for seed in range(1, seeds + 1):
            a = cached(args, process, particles, seed, merged(options))
            b = cached(args, process, particles, seed, merged(ref_opts))
            if a is None or b is None:
                continue
            n += 1
            for q, _ in QUANTITIES:
                diffs[q].append(a["summary"][q] - b["summary"][q])
            its.append(a["summary"]["iterations"] / a["summary"]["steps"])
            secs.append(a["wall_seconds"])
            ref_its.append(b["summary"]["iterations"])
            its_total = a["summary"]["iterations"]
        if n == 0:
            continue
        cost = sum(cached(args, process, particles, s, merged(options))["summary"]["iterations"]
                   for s in range(1, seeds + 1)
                   if cached(args, process, particles, s, merged(options)) and
                   cached(args, process, particles, s, merged(ref_opts))) / sum(ref_its)
        cells = [fmt(*mean_sem(diffs[q])) for q, _ in QUANTITIES]
        lines.append("| %s | %s | %.0f | %.0f | %.2f | %d |" % (
            label, " | ".join(cells), sum(its) / n, sum(secs) / n, cost, n))
    return lines


def size_table(args):
    lines = ["| N | ρ(0.1 GPa) | ρ(1 GPa) | ρ(5 GPa) | Δρ_u | steps | iterations/step | run time [s] | "
             "particle-iterations/s | seeds |", "|---|" + "---|" * 9]
    for particles in args.sizes:
        runs = [cached(args, args.process, particles, s, merged(args.candidate)) for s in range(1, args.size_seeds + 1)]
        runs = [r for r in runs if r]
        if not runs:
            continue
        cells = []
        for q, _ in QUANTITIES:
            m, s = mean_sem([r["summary"][q] for r in runs])
            cells.append(("%.2f ± %.2f" % (100 * m, 100 * s)) if not math.isnan(s) else "%.2f" % (100 * m))
        steps = sum(r["summary"]["steps"] for r in runs) / len(runs)
        its = sum(r["summary"]["iterations"] for r in runs) / len(runs)
        secs = sum(r["wall_seconds"] for r in runs) / len(runs)
        rate = particles * its / sum(r["summary"]["seconds"] for r in runs) * len(runs)
        lines.append("| %d | %s | %.0f | %.0f | %.0f | %.2e | %d |" % (
            particles, " | ".join(cells), steps, its / steps, secs, rate, len(runs)))
    return lines


BENCH = [("paper", 1), ("paper", 2), ("hertz-mindlin", 1), ("hertz-mindlin", 2)]


def run_bench(args, law, threads, repeat):
    path = os.path.join(args.results, "bench_%s_t%d_r%d.json" % (law, threads, repeat))
    if os.path.exists(path):
        with open(path) as f:
            return json.load(f)
    packing = os.path.join(args.results, "..", "packing_n4000_phi0.62.h5")
    cmd = [args.nanopress, "bench", "dem", "--particles", "4000", "--solid-fraction", "0.62", "--threads",
           str(threads), "--law", law, "--steps", "5", "--iterations", "2000", "--packing", packing]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError("failed: %s\n%s" % (" ".join(cmd), proc.stderr))
    out = {}
    for line in proc.stdout.splitlines():
        if ": " in line:
            k, v = line.split(": ", 1)
            out[k] = v
    out["date"] = time.strftime("%Y-%m-%d %H:%M")
    with open(path + ".tmp", "w") as f:
        json.dump(out, f, indent=1)
    os.replace(path + ".tmp", path)
    return out


def bench_table(args):
    lines = ["| law | threads | particle-iterations/s (wall) | per CPU second | coordination | iterations/step "
             "(median) | s/step | repeats |", "|---|---|---|---|---|---|---|---|"]
    for law, threads in BENCH:
        runs = [run_bench(args, law, threads, k) for k in range(args.bench_repeats)]
        wall = sorted(float(r["particle_iterations_per_second"]) for r in runs)
        cpu = sorted(float(r.get("particle_iterations_per_cpu_second", "nan")) for r in runs)
        lines.append("| %s | %d | %.2e (%.2e–%.2e) | %.2e | %s | %s | %s | %d |" % (
            law, threads, wall[len(wall) // 2], wall[0], wall[-1], cpu[len(cpu) // 2] / threads,
            runs[0]["coordination"], runs[0]["iterations_per_step"], runs[0]["seconds_per_step"], len(runs)))
    return lines


def profile_table(run):
    prof = run["summary"].get("profile")
    if not prof:
        return []
    lines = ["| density band | steps | iterations | iterations/step |", "|---|---|---|---|"]
    for key in sorted(k for k in prof if k != "unload") + (["unload"] if "unload" in prof else []):
        steps, its = prof[key]
        label = key if key == "unload" else "%s–%.2f" % (key, float(key) + 0.05)
        lines.append("| %s | %d | %d | %.0f |" % (label, steps, its, its / max(steps, 1)))
    return lines


def report(args):
    out = []
    out.append("## Run time against error (`benchmarks/dem_performance_study.py`)\n")
    out.append("Process \"%s\", N = %d, p_max = 5 GPa with unloading, seeds 1..%d, one thread per run "
               "(two runs at a time on the 2-core machine, which also served other builds: the run "
               "times scatter by ±20 %%, the iteration counts are exact). Each cell is the mean paired "
               "difference to the group's reference run of the same seed, in density points (×100), "
               "± its standard error over seeds. Settings not varied by a group: `%s`.\n" % (
                   args.process, args.particles, args.seeds, " ".join(COMMON)))
    for group, entries in GROUPS.items():
        out.append("### %s\n" % group)
        out += group_table(args, entries, args.particles)
        out.append("")
    out.append("### candidate default `%s` against the tolerance reference\n" % " ".join(args.candidate))
    out += group_table(args, [GROUPS["tolerance"][0], ("candidate", args.candidate)], args.particles)
    out.append("")
    out.append("### whole protocols at N = %d, process \"%s\", against a tight reference (seeds 1..%d)\n" % (
        args.protocol_particles, args.protocol_process, args.protocol_seeds))
    out.append("Same layout as above; 'cost vs reference' is the ratio of FIRE iterations, the run time is "
               "that of one run with one thread while another run shared the machine.\n")
    out += group_table(args, PROTOCOLS, args.protocol_particles, args.protocol_process, args.protocol_seeds)
    out.append("")
    out.append("### particle number (candidate settings), absolute values in density points\n")
    out += size_table(args)
    out.append("")
    big = cached(args, args.process, max(args.sizes), 1, merged(args.candidate))
    if big:
        out.append("### iterations per step across a whole \"%s\" run (N = %d, candidate settings, seed 1)\n" % (
            args.process, max(args.sizes)))
        out += profile_table(big)
        out.append("")
    if not args.skip_bench:
        out.append("## Kernel speed (`nanopress bench dem`, N = 4000, solid fraction 0.62)\n")
        out.append("Median (range) of %d repeats; \"per CPU second\" divides by the process CPU time per thread, "
                   "the fair measure while other jobs share the machine.\n" % args.bench_repeats)
        out += bench_table(args)
        out.append("")
    text = "\n".join(out) + "\n"
    template = os.path.join(os.path.dirname(os.path.abspath(__file__)), "performance_template.md")
    if os.path.exists(template):
        with open(template) as f:
            text = f.read().replace("{{TABLES}}", text.rstrip("\n")).replace("{{DATE}}", time.strftime("%Y-%m-%d"))
    tmp = args.out + ".tmp"
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, args.out)
    print("wrote", args.out)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--nanopress", default="build/cli/nanopress")
    ap.add_argument("--results", default="benchmarks/results/dem_performance")
    ap.add_argument("--out", default="docs/performance.md")
    ap.add_argument("--process", default="0:0")
    ap.add_argument("--particles", type=int, default=1000)
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--sizes", type=int, nargs="*", default=[1000, 2000, 4000])
    ap.add_argument("--size-seeds", type=int, default=2)
    ap.add_argument("--candidate", nargs="*", default=["--strain-step", "0.002", "--force-tolerance", "1e-3",
                                                      "--torque-tolerance", "1e-3"])
    ap.add_argument("--protocol-process", default="1:1")
    ap.add_argument("--protocol-particles", type=int, default=4000)
    ap.add_argument("--protocol-seeds", type=int, default=3)
    ap.add_argument("--protocol-only", action="store_true", help="run only the N = 4000 protocol study")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--report-only", action="store_true")
    ap.add_argument("--skip-bench", action="store_true", help="no kernel benchmark section")
    ap.add_argument("--bench-repeats", type=int, default=3)
    args = ap.parse_args()
    os.makedirs(args.results, exist_ok=True)
    migrate_cache(args.results)
    if not args.report_only:
        todo = [j for j in jobs_for(args) if cached(args, *j) is None]
        print("%d runs to do" % len(todo), flush=True)
        with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as pool:
            futures = [pool.submit(run_one, args.nanopress, args.results, *j) for j in todo]
            for fu in concurrent.futures.as_completed(futures):
                try:
                    fu.result()
                except RuntimeError as e:
                    print(e, file=sys.stderr)
    report(args)


if __name__ == "__main__":
    main()
