#!/usr/bin/env python3
"""Instructions per cold plastic update of the material: a deterministic cost, for comparing two
builds where this machine's timing noise (+-10 % between runs of one binary) blurs `nanopress
bench material`'s rates.

usage: benchmarks/material_instructions.py [--base REV] [--updates 20000] [--implicit-updates 5000]
                                           [--workdir build/instructions] [--jobs 2] [--tangent] [--model-rev REV]

Builds the constitutive library of the working tree (and, with --base, of git revision REV in a
temporary worktree) without -march=native (callgrind does not run AVX-512 code), compiles
benchmarks/material_cold_updates.cpp against each, and runs it under `valgrind --tool=callgrind
--instr-atstart=no`, which counts the instructions of its timed loop only: cold plastic updates
on bench material's 256 states, along their paths and (for the two calibrated models) with the
increments changed by up to 1 % as bench material's off-path updates; with --tangent every
update computes the consistent tangent too (docs/material.md, session 32). Prints, per case, the
instructions per update, the mean Newton iterations and how far apart the results' checksums are
(a relative difference at the return's tolerance, ~1e-9 and below: the same roots). The model
files are the working tree's for both builds, or with --model-rev REV those of REV (an older build
cannot read a newer file's keys: session 33 compared the path memory's code with session 32's on
session 32's models). Needs valgrind (scripts/install-deps.sh installs
it). About 3 min per build on 2 cores, then 2-3 min of counting.
Standard library only.
"""
import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CASES = [  # (model file, flow rule, increments changed by up to 1 %: off the fabric)
    ("data/models/calibrated_secant.json", "secant", False),
    ("data/models/calibrated_secant.json", "secant", True),
    ("data/models/paper.json", "secant", False),
    ("data/models/calibrated.json", "implicit", False),
    ("data/models/calibrated.json", "implicit", True),
    ("data/models/paper.json", "implicit", False),
]


def run(cmd, **kw):
    out = subprocess.run(cmd, capture_output=True, text=True, **kw)
    if out.returncode != 0:
        sys.stdout.write(out.stdout + out.stderr)
        sys.exit(f"failed: {' '.join(cmd)}")
    return out


def build(tree, where, jobs):
    """The constitutive library of `tree` in `where`, and the driver linked to it."""
    build_dir = os.path.join(where, "build")
    cache = os.path.join(build_dir, "CMakeCache.txt")
    if os.path.exists(cache):
        # the --base worktree is a new temporary folder each run: a cache made for another source
        # folder cannot be reused (cmake refuses it), so that build starts afresh
        with open(cache) as f:
            home = re.search(r"^CMAKE_HOME_DIRECTORY:INTERNAL=(.*)$", f.read(), re.M)
        if home and os.path.realpath(home.group(1)) != os.path.realpath(tree):
            shutil.rmtree(build_dir)
    print(f"building {tree} in {build_dir}", flush=True)
    run(["cmake", "-S", tree, "-B", build_dir, "-DCMAKE_BUILD_TYPE=Release", "-DNANOPRESS_NATIVE=OFF"])
    run(["cmake", "--build", build_dir, "--target", "nanopress_constitutive", f"-j{jobs}"])
    exe = os.path.join(where, "material_cold_updates")
    run(["g++", "-O2", "-std=c++17", "-fopenmp",
         "-I", os.path.join(tree, "constitutive", "include"), "-I", os.path.join(tree, "common", "include"),
         "-I", "/usr/include/eigen3",
         os.path.join(ROOT, "benchmarks", "material_cold_updates.cpp"),
         os.path.join(build_dir, "constitutive", "libnanopress_constitutive.a"), "-lz", "-o", exe])
    return exe


def count(exe, model, rule, off_path, updates, scratch, tangent=False):
    """(instructions per update, mean iterations, checksum) of one run under callgrind."""
    out = run(["valgrind", "--tool=callgrind", "--instr-atstart=no",
               f"--callgrind-out-file={os.path.join(scratch, 'callgrind.out')}",
               exe, model, rule, str(updates)] + (["off-path"] if off_path else [])
              + (["tangent"] if tangent else []))
    refs = re.search(r"I\s+refs:\s+([\d,]+)", out.stderr)
    its = re.search(r"mean_newton_iterations (\S+)", out.stdout)
    checksum = re.search(r"checksum (\S+)", out.stdout)
    if not (refs and its and checksum):
        sys.exit(f"could not read callgrind's count for {model} {rule}:\n{out.stdout}{out.stderr}")
    return int(refs.group(1).replace(",", "")) / updates, float(its.group(1)), checksum.group(1)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--base", help="git revision to compare with (built in a temporary worktree)")
    ap.add_argument("--updates", type=int, default=20000, help="cold updates counted per secant case")
    ap.add_argument("--implicit-updates", type=int, default=5000, help="... per implicit case (3x dearer)")
    ap.add_argument("--workdir", default=os.path.join(ROOT, "build", "instructions"))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--tangent", action="store_true", help="every update computes the consistent tangent as well")
    ap.add_argument("--model-rev", help="take the model files from this git revision instead of the working tree "
                    "(an older build cannot read a newer file's keys; the code's cost on the same numbers)")
    a = ap.parse_args()
    if shutil.which("valgrind") is None:
        sys.exit("valgrind not found: apt-get install valgrind (scripts/install-deps.sh installs it)")
    if a.updates < 256 or a.implicit_updates < 256:
        sys.exit("--updates and --implicit-updates: at least 256 (one pass over the states)")
    os.makedirs(a.workdir, exist_ok=True)
    builds = [("working tree", build(ROOT, os.path.join(a.workdir, "tree"), a.jobs))]
    worktree = None
    try:
        if a.base:
            worktree = tempfile.mkdtemp(prefix="nanopress_base_")
            run(["git", "-C", ROOT, "worktree", "add", "--detach", "-f", worktree, a.base])
            builds.insert(0, (a.base, build(worktree, os.path.join(a.workdir, "base"), a.jobs)))
        rows = []
        for model, rule, off_path in CASES:
            n = a.updates if rule == "secant" else a.implicit_updates
            label = (f"{os.path.basename(model)}, {rule}" + (", off the path" if off_path else "")
                     + (", with the tangent" if a.tangent else ""))
            path = os.path.join(ROOT, model)
            if a.model_rev:
                path = os.path.join(a.workdir, f"{a.model_rev}_{os.path.basename(model)}")
                with open(path, "w") as f:
                    f.write(run(["git", "-C", ROOT, "show", f"{a.model_rev}:{model}"]).stdout)
            rows.append((label, n, [count(exe, path, rule, off_path, n, a.workdir, a.tangent) for _, exe in builds]))
    finally:
        if worktree:
            subprocess.run(["git", "-C", ROOT, "worktree", "remove", "--force", worktree], capture_output=True)
    names = [name for name, _ in builds]
    print()
    if len(builds) == 1:
        print("| model, rule | updates | instructions per cold update | Newton iterations | checksum |")
        print("|---|---|---|---|---|")
        for label, n, ((ins, its, cs),) in rows:
            print(f"| {label} | {n} | {ins:.0f} | {its:.3f} | {cs} |")
    else:
        print(f"| model, rule | updates | instructions per cold update, {names[0]} → {names[1]} | Newton iterations "
              "| checksums, relative difference |")
        print("|---|---|---|---|---|")
        for label, n, ((i0, t0, c0), (i1, t1, c1)) in rows:
            diff = abs(float(c1) - float(c0)) / max(abs(float(c0)), 1e-300)
            print(f"| {label} | {n} | {i0:.0f} → {i1:.0f} ({100 * (i1 / i0 - 1):+.1f} %) "
                  f"| {t0:.3f} → {t1:.3f} | {diff:.1e} |")


if __name__ == "__main__":
    main()
