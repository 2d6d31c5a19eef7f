#!/usr/bin/env python3
"""Validation of a nanopress DEM campaign against the numbers the paper reports (docs/dem_validation.md).

    /usr/bin/python3 scripts/dem_validation.py --data data/dem --figures docs/dem_validation_figures \\
        --doc docs/dem_validation.md [--model MODEL.json] [--title TEXT]

Reads a `nanopress dem campaign` output directory (DIR/<tag>.csv averages, DIR/runs/<tag>_seed<k>.csv.gz
curves, DIR/README.md) and writes

  FIGDIR/fig1_loading.png       p_z(rho) on loading, log p_z (paper Fig. 1), and rho at equal p_z
                                relative to the three processes the paper finds coincident
  FIGDIR/fig1_unloading.png     p_z(rho) on unloading (paper Fig. 1)
  FIGDIR/fig2_tau_pairs.png     tau(rho) and p(rho) of the three pairs of Eq. (8) (paper Fig. 2) and their
                                differences in units of the combined standard error
  FIGDIR/validation_table.csv   quantity, paper value, ours, our error, verdict, ... (for other scripts)
  PATH.md (--doc)               the document: provenance, figures, the table, candidate causes

Processes that are not in the data set give "n/a (not in data set)". A process with curves under runs/ but no
averaged CSV (a campaign still running: the campaign averages only when every run is done) is averaged here
the way dem/src/curve_average.cpp does it, and the document says so.

The paper (G.Sh. Boltachev et al., "Elastic properties, yield surface and flow rule of nanopowder compacts")
is never read: its numbers are written into PAPER below, each with the section, equation or figure it comes
from. Units: GPa, density = solid fraction, "points" = 100 x a density difference. Stresses compression
positive. Python standard library + numpy + matplotlib only (Debian: python3-numpy, python3-matplotlib).
"""
import argparse
import csv
import gzip
import json
import math
import os
import re
import shlex
import sys

try:
    import numpy as np
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: E402
except ImportError as e:  # the pyenv python3 of some machines lacks them; Debian's /usr/bin/python3 has them
    sys.exit(f"dem_validation.py needs numpy and matplotlib ({e}); try /usr/bin/python3")

# --------------------------------------------------------------------------------------------------------
# The paper's numbers. Each entry: (value, half a unit of the last printed digit, where it comes from).
# The half unit is the paper's own rounding: a difference inside 2 SEM + that rounding is agreement.
# Percentages of density are read as density points (14.5 % = 0.145 in solid fraction), as the model
# notes and docs/calibration.md do; the document also gives the relative reading where it matters.
# --------------------------------------------------------------------------------------------------------
PAPER = {
    "spread": (0.3, 0.05, "Sec. 3, Fig. 1: loading curves of '1;1', '0.5;1', '0;1' coincide within the "
                          "calculation error (about 0.3 %)"),
    "offset_00": (-1.0, 0.25, "Sec. 3, Fig. 1: '0;0' deviates from them by about 1 % in density (lower)"),
    "p_00": (3.9, 0.05, "Sec. 3: '0;0' at p_z = 5 GPa, hydrostatic p = 3.9 GPa"),
    "tau_00": (1.3, 0.05, "Sec. 3: '0;0', tau at maximum pressure reaches 1.3 GPa"),
    "rho_005": (0.745, 0.0005, "Sec. 3 (Fig. 2 text): '0;0.5' and 'κ2,κ2' at p_z = 5 GPa, rho ≅ 74.5 %"),
    "px_005": (3.6, 0.05, "Sec. 3 (Fig. 2 text): '0;0.5' at p_z = 5 GPa, p_x ≅ 3.6 GPa"),
    "py_005": (4.3, 0.05, "Sec. 3 (Fig. 2 text): '0;0.5' at p_z = 5 GPa, p_y ≅ 4.3 GPa"),
    "rho_k2": (0.745, 0.0005, "Sec. 3 (Fig. 2 text): same sentence, rho ≅ 74.5 % for the pair"),
    "px_k2": (3.8, 0.05, "Sec. 3 (Fig. 2 text): 'κ2,κ2' at p_z = 5 GPa, p_x ≡ p_y ≅ 3.8 GPa"),
    "py_k2": (3.8, 0.05, "Sec. 3 (Fig. 2 text): 'κ2,κ2' at p_z = 5 GPa, p_x ≡ p_y ≅ 3.8 GPa"),
    "pxy_k2": (0.0, 0.0, "Sec. 3: p_x ≡ p_y for 'κ2,κ2' (exact by symmetry of the strain path)"),
    "pairs": (None, None, "Sec. 3, Fig. 2: each pair's p(rho) and tau(rho) coincide within the calculation "
                          "error, loading and unloading"),
    "drho_u_11": (14.5, 0.05, "Sec. 3, Fig. 1: unloading density change Δρ_u = 14.5 % for '1;1'"),
    "drho_u_00": (11.3, 0.05, "Sec. 3, Fig. 1: Δρ_u = 11.3 % for '0;0'"),
    "drho_u_ratio": (14.5 / 11.3, 0.006, "Sec. 3: ratio of the two Δρ_u above (14.5 / 11.3)"),
    "unloaded_diff": (2.0, 0.5, "Sec. 3, Fig. 1: after unloading the difference is about 2 % between uniaxial "
                                "and uniform, '0;0' denser"),
    "rho_low_11": (None, None, "Sec. 4, Fig. 6: at p_max ≤ 100 MPa '1;1' reaches the highest rho (and rho_plast)"),
    "k1": (10.987, 0.0005, "Eq. (12), Fig. 3: k1 = 10.987 GPa"),
    "k2": (0.638, 0.0005, "Eq. (12), Fig. 3: k2 = 0.638 GPa"),
    "k3": (5.744, 0.0005, "Eq. (12), Fig. 3: k3 = 5.744"),
    "k_oy": (None, None, "Sec. 4, Fig. 3: processes with extension along Oy deviate from Eq. (12)"),
    "nu_proc": (None, None, "Sec. 4, Eq. (11), Fig. 4: ν_p differs between processes ('0.5;1', '0;1', '0;0')"),
    "nu_xy": (None, None, "Sec. 4, Eq. (11), Fig. 4: ν_p,x ≠ ν_p,y for '0;0.5'"),
    "drho_ela_11": (12.68, 0.005, "Sec. 4, Eq. (13), Fig. 5: Δρ_ela(p_max = 5 GPa) = 12.68 % for '1;1'"),
    "rho_plast_high_11": (None, None, "Sec. 4, Fig. 6: above 1 GPa '1;1' has the lowest rho_plast"),
    "rho_plast_diff": (1.5, 0.05, "Sec. 4, Fig. 6: rho_plast uniaxial minus uniform reaches 1.5 % at 5 GPa"),
    "rho_inf_11": (0.67, 0.005, "Sec. 4, Fig. 6 inset: rho_∞ = 67 % for '1;1'"),
    "rho_inf_03": (0.72, 0.005, "Sec. 4, Fig. 6 inset: rho_∞ = 72 % for '0;-0.3'"),
    "tau1_c0": (2.40, 0.005, "Eq. (14), Fig. 7: τ1 = 2.40 − 3.62 ρ_plast"),
    "tau1_c1": (-3.62, 0.005, "Eq. (14), Fig. 7: τ1 = 2.40 − 3.62 ρ_plast"),
    "tau2_c0": (0.51, 0.005, "Eq. (14), Fig. 7: τ2 = 0.51 − 0.42 ρ_plast"),
    "tau2_c1": (-0.42, 0.005, "Eq. (14), Fig. 7: τ2 = 0.51 − 0.42 ρ_plast"),
    "p_a": (None, None, "Eq. (14): p_a(rho_plast) is the '1;1' curve"),
    "coax": (None, None, "Eq. (16), Fig. 8: coaxiality holds within error"),
    "normality": (None, None, "Eq. (17), Fig. 9: the associated rule holds only for '1;1'"),
    "omega1": (0.9, 0.05, "Eq. (22), Fig. 10: ω = ω1 − ω2 τ_p, ω1 = 0.9"),
    "omega2": (1.0, 0.05, "Eq. (22), Fig. 10: ω2 = 1.0"),
    "omega_common": (None, None, "Sec. 6, Fig. 10: ω(τ_p) is the same on every iso-line"),
}

# Eq. (8): the "κn,κn" analogues (equal γ/ε, different third invariant) of "0;1", "0;0.5", "0;-0.2".
KAPPA = {1: 0.25,
         2: (math.sqrt(3.0) - 1.0) / (math.sqrt(3.0) + 2.0),
         3: -0.5 * (math.sqrt(31.0) - 4.0) / (math.sqrt(31.0) + 2.0)}
PAIRS = [((0.0, 1.0), (KAPPA[1], KAPPA[1])),
         ((0.0, 0.5), (KAPPA[2], KAPPA[2])),
         ((0.0, -0.2), (KAPPA[3], KAPPA[3]))]
COINCIDENT = [(1.0, 1.0), (0.5, 1.0), (0.0, 1.0)]       # Sec. 3: these three coincide on loading
FIG1 = [(1.0, 1.0), (0.5, 1.0), (0.0, 1.0), (0.0, 0.0), (0.0, -0.3)]  # the five curves of the paper's Fig. 1
FIG6_OTHERS = [(0.0, 1.0), (0.0, 0.0), (0.0, -0.3)]     # compared with "1;1" in the paper's Fig. 6
COAXIAL = [(0.0, 0.5), (0.0, -0.1), (0.0, -0.2), (0.0, -0.3)]  # three distinct strain rates (Eq. 16)
PZ_RANGE = (0.05, 5.0)      # GPa: where loading curves are compared at equal p_z (brief of the issue)
PZ_HIGH = 0.5               # GPa: the upper decade, where the paper's Fig. 1 (linear p_z axis, with an inset
                            # for the initial stage) shows the "0;0" offset; at low p_z strain paths diverge
PAIR_MIN_PZ = 0.05          # GPa: pair comparison on loading only where both p_z reach this
PAPER_PROTOCOL = {"particles": 4000, "strain-step": 0.0005, "force-tolerance": 1e-4, "pmax": 5.0,
                  "density0": 0.24}

# Measured biases of the cheaper campaign protocol against the paper's (project measurements, not the
# paper's): docs/dem.md section 8 (N = 4000, "1;1", seeds 1 and 2, step 0.002 / tolerance 1e-3 against
# 0.0005 / 1e-4) and docs/performance.md (N = 1000 "0;0" against tolerance 1e-5: ≈ +0.5 points at 5 GPa).
PROTOCOL_BIAS = {
    (0.002, 0.001): {"rho_0.1": 0.5, "rho_1": 0.15, "rho_5": 0.2, "drho_u": 0.5,
                     "source": "docs/dem.md §8: N = 4000, '1;1', two seeds; docs/performance.md: ≈ +0.5 "
                               "points at 5 GPa against tolerance 1e-5 at N = 1000"},
}

# docs/dem.md section 8 (N = 500, seed 1): Δρ_u '1;1' with the three strong-bond unloading readings.
BOND_READING_DRHO_U_11 = {"to-zero": 2.23, "hertz-slope": 11.08, "reversible": 11.93}

AGREE = "agrees (within 2 SEM)"
CLOSE_PCT = 5.0             # "close" up to this relative difference ...
CLOSE_PCT_BY_KEY = {"rho_005": 1.0, "rho_k2": 1.0}  # ... but densities: ~3x the paper's 0.3 % error in rho


def sem_size(z):
    """A difference in SEM, to a sensible number of digits."""
    return f"{z:.1f}" if abs(z) < 10 else f"{z:.0f}"


def pct(x):
    return f"{x:.2g}" if abs(x) < 10 else f"{x:.0f}"


# ======================================== reading the data set ==========================================

def read_table(path):
    """A CSV (optionally .gz) as {column: float array}; 'phase' becomes 1.0 on unloading rows."""
    opener = gzip.open if path.endswith(".gz") else open
    with opener(path, "rt") as f:
        rows = [r for r in csv.reader(f) if r]
    names = rows[0]
    cols = {n: [] for n in names}
    for r in rows[1:]:
        for n, v in zip(names, r):
            if n == "phase":
                cols[n].append(1.0 if v.strip() in ("unload", "1") else 0.0)
            else:
                cols[n].append(float(v))  # float() reads "nan" too
    return {n: np.asarray(v, dtype=float) for n, v in cols.items()}


def load_end(t):
    """One past the last loading row (the loading rows come first)."""
    unl = t["phase"] > 0.5
    return int(np.argmax(unl)) if unl.any() else len(unl)


TAG_RE = re.compile(r"^kx(?P<kx>[-+0-9.eE]+)_ky(?P<ky>[-+0-9.eE]+)$")
RUN_RE = re.compile(r"^(?P<tag>kx[-+0-9.eE]+_ky[-+0-9.eE]+)_seed(?P<seed>\d+)\.csv(\.gz)?$")


class Process:
    """One strain path "kx;ky": its averaged curve (campaign's or ours) and its realizations."""

    def __init__(self, tag):
        m = TAG_RE.match(tag)
        self.tag, self.kx, self.ky = tag, float(m["kx"]), float(m["ky"])
        self.avg, self.avg_source, self.runs = None, None, []

    @property
    def label(self):
        """The paper's name: "0;0.5", or "κ2,κ2" for the processes of Eq. (8)."""
        for n, k in KAPPA.items():
            if abs(self.kx - k) < 2e-6 and abs(self.ky - k) < 2e-6:
                return f"κ{n},κ{n}"
        return f"{self.kx:g};{self.ky:g}"

    @property
    def realizations(self):
        if self.runs:
            return len(self.runs)
        return int(self.avg["realizations"][0]) if self.avg is not None and "realizations" in self.avg else 0


def discover(data_dir, settings):
    """Every process with an averaged CSV or curves under runs/, keyed by (kx, ky)."""
    procs = {}

    def get(tag):
        p = Process(tag)
        return procs.setdefault((p.kx, p.ky), p)

    for name in sorted(os.listdir(data_dir)):
        base = name[:-4] if name.endswith(".csv") else None
        if base and TAG_RE.match(base):
            p = get(base)
            p.avg, p.avg_source = read_table(os.path.join(data_dir, name)), "campaign"
    run_dir = os.path.join(data_dir, "runs")
    if os.path.isdir(run_dir):
        for name in sorted(os.listdir(run_dir), key=lambda n: (n.split("_seed")[0], len(n), n)):
            m = RUN_RE.match(name)
            if m:
                get(m["tag"]).runs.append(read_table(os.path.join(run_dir, name)))
    for p in procs.values():
        if p.avg is None and p.runs:
            p.avg, p.avg_source = average_runs(p.runs, settings), "this script"
    return procs


def find(procs, key):
    """The process (kx, ky) of the data set, matched to 2e-6 (tags print κ with "%.6g", dem/src/process.cpp)."""
    for (kx, ky), p in procs.items():
        if abs(kx - key[0]) < 2e-6 and abs(ky - key[1]) < 2e-6:
            return p
    return None


def label_of(key):
    p = Process(f"kx{key[0]:.10g}_ky{key[1]:.10g}")
    return p.label


def read_readme(data_dir):
    """Provenance and settings from DIR/README.md as written by `nanopress dem campaign`."""
    info = {"written": None, "command": None, "campaign_file": ""}
    path = os.path.join(data_dir, "README.md")
    if not os.path.exists(path):
        return info
    text = open(path).read()
    m = re.search(r"^Written by .*?(?:\.\s|$)", text, re.M | re.S)
    if m:
        info["written"] = " ".join(m.group(0).split())
    m = re.search(r"## Command\s*```\s*(.*?)```", text, re.S)
    if m:
        info["command"] = m.group(1).strip()
    m = re.search(r"## Campaign file\s*```\s*(.*?)```", text, re.S)
    if m:
        info["campaign_file"] = m.group(1)
    return info


def campaign_settings(campaign_file):
    """`set key = value` of the campaign file, keys normalised ("strain step" = "strain-step"), plus the
    comment lines of its `subsection dem run` (where the campaign states its protocol and biases)."""
    top, run, comments, in_run = {}, {}, [], False
    for raw in campaign_file.splitlines():
        line = raw.strip()
        if line.lower().startswith("subsection dem run"):
            in_run = True
            continue
        if in_run and line == "end":
            in_run = False
            continue
        if line.startswith("#"):
            if in_run:
                comments.append(line.lstrip("# ").rstrip())
            continue
        m = re.match(r"set\s+(.+?)\s*=\s*(.*?)\s*(#.*)?$", line)
        if m:
            key = re.sub(r"[\s_]+", "-", m.group(1).strip().lower())
            (run if in_run else top)[key] = m.group(2)
    return top, run, comments


def protocol(run_opts, top):
    """The numerical settings that matter for the comparison, with the dem run defaults where unset."""
    def num(key, default):
        try:
            return float(run_opts.get(key, default))
        except ValueError:
            return default
    return {
        "known": bool(top or run_opts),  # False: no README.md / campaign file, dem run defaults assumed
        "particles": int(num("particles", 4000)),
        "strain-step": num("strain-step", 0.0005),
        "force-tolerance": num("force-tolerance", 1e-4),
        "pmax": num("pmax", 5.0),
        "density0": num("density0", 0.24),
        "bond-unloading": run_opts.get("bond-unloading"),
        "density-spacing": float(top.get("density-spacing", "0.0025").split()[0]),
        "pressure-spacing": float(top.get("pressure-spacing", "0.05").split()[0]),
    }


# ================================ interpolation along curves, averaging =================================

def crossings(x, targets, rising):
    """For each target, the first segment [i, i+1] of x that brackets it (rising: x_i <= t <= x_i+1)
    and the weight along it; index -1 where x never reaches the target. The same rule as interpolate_at
    in dem/src/curve_average.cpp, so that our per-seed numbers match the campaign's averages."""
    t = np.atleast_1d(np.asarray(targets, dtype=float))[:, None]
    if len(x) < 2:
        return np.full(t.shape[0], -1), np.zeros(t.shape[0])
    a, b = x[None, :-1], x[None, 1:]
    hit = ((a <= t) & (t <= b)) if rising else ((a >= t) & (t >= b))
    idx = np.where(hit.any(axis=1), hit.argmax(axis=1), -1)
    i = np.maximum(idx, 0)
    xa, xb = x[i], x[i + 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        w = np.where(xb == xa, 0.0, (t[:, 0] - xa) / (xb - xa))
    return idx, w


def values_at(t, xname, targets, rising, first, last):
    """Every column of table t at the targets of column xname, rows [first, last); NaN where missing."""
    x = t[xname][first:last]
    idx, w = crossings(x, targets, rising)
    out = {}
    for n, v in t.items():
        seg = v[first:last]
        if len(seg) < 2:
            out[n] = np.full(len(idx), np.nan)
            continue
        i = np.maximum(idx, 0)
        val = seg[i] + w * (seg[i + 1] - seg[i])
        out[n] = np.where(idx >= 0, val, np.nan)
    return out


def at_pmax(run, pmax):
    """The state of one realization where its loading reaches p_z = p_max (None if it never does)."""
    v = values_at(run, "p_z", [pmax], True, 0, load_end(run))
    return None if np.isnan(v["density"][0]) else {n: a[0] for n, a in v.items()}


def unloaded(run):
    """The state of one realization where its unloading returns to p_z = 0 (None if it never does)."""
    le = load_end(run)
    if le >= len(run["phase"]):
        return None
    v = values_at(run, "p_z", [0.0], False, le - 1, len(run["phase"]))
    return None if np.isnan(v["density"][0]) else {n: a[0] for n, a in v.items()}


def mean_sem(values):
    """Mean and standard error of the mean (sample sd / sqrt(n)); SEM NaN for n < 2."""
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=float)
    if len(v) == 0:
        return math.nan, math.nan, 0
    sem = float(np.std(v, ddof=1) / math.sqrt(len(v))) if len(v) > 1 else math.nan
    return float(np.mean(v)), sem, len(v)


def average_runs(runs, s):
    """Average realizations as curve_average.cpp does (for a campaign not yet averaged): loading on a density
    grid over the range every run covers, one row at p_z = p_max, unloading on a p_z grid down to 0."""
    skip = {"step", "phase", "residual", "torque_residual", "seconds"}
    cols = [n for n in runs[0] if n not in skip and all(n in r for r in runs)]
    pm = [at_pmax(r, s["pmax"]) for r in runs]
    rho_lo = max(r["density"][0] for r in runs)
    rho_hi = min(p["density"] if p else r["density"][load_end(r) - 1] for p, r in zip(pm, runs))
    out = {n: [] for n in ["phase"] + [c + suf for c in cols for suf in ("", "_sem")] + ["realizations"]}

    def add(phase, samples):
        out["phase"].append(phase)
        for c in cols:
            m, e, _ = mean_sem([smp[c] for smp in samples])
            out[c].append(m)
            out[c + "_sem"].append(e)
        out["realizations"].append(len(samples))

    def rows_at(xname, targets, rising, ranges):
        per_run = [values_at(r, xname, targets, rising, a, b) for r, (a, b) in zip(runs, ranges)]
        for k in range(len(targets)):
            samples = [{c: v[c][k] for c in cols} for v in per_run]
            if all(np.isfinite(smp["density"]) for smp in samples):
                yield samples

    n_grid = int(math.floor((rho_hi - rho_lo) / s["density-spacing"] + 1e-9)) if rho_hi > rho_lo else -1
    grid = [rho_lo + g * s["density-spacing"] for g in range(n_grid + 1)]
    for samples in rows_at("density", grid, True, [(0, load_end(r)) for r in runs]):
        add(0.0, samples)
    if all(p is not None for p in pm):
        add(0.0, pm)
        n_p = int(math.floor(s["pmax"] / s["pressure-spacing"] + 1e-9))
        pz = [max(0.0, s["pmax"] - g * s["pressure-spacing"]) for g in range(1, n_p + 1)]
        ranges = [(load_end(r) - 1, len(r["phase"])) for r in runs]
        for samples in rows_at("p_z", pz, False, ranges):
            add(1.0, samples)
    return {n: np.asarray(v, dtype=float) for n, v in out.items()}


# ===================================== quantities from the DEM data =====================================

def pmax_row(avg, pmax):
    """Index of the averaged row at p_z = p_max (the last loading row), or None when the runs stopped short."""
    le = load_end(avg)
    if le == 0 or abs(avg["p_z"][le - 1] - pmax) > 1e-6 * max(1.0, pmax):
        return None
    return le - 1


def state(proc, where, pmax):
    """Per-seed states at p_max or after unloading ('pmax' / 'unloaded') as {column: array}, or None
    when the data set has no curves for this process."""
    if not proc.runs:
        return None
    states = [at_pmax(r, pmax) if where == "pmax" else unloaded(r) for r in proc.runs]
    if any(s is None for s in states):
        return None
    return {n: np.asarray([s[n] for s in states]) for n in states[0]}


def scalar(proc, where, column, pmax):
    """(mean, SEM, n) of one column at p_max or after unloading: from the realizations where present,
    else from the averaged CSV (which holds the same mean and SEM)."""
    st = state(proc, where, pmax)
    if st is not None:
        return mean_sem(st[column])
    avg = proc.avg
    if avg is None:
        return math.nan, math.nan, 0
    i = pmax_row(avg, pmax) if where == "pmax" else (len(avg["p_z"]) - 1 if len(avg["p_z"]) and
                                                     avg["phase"][-1] > 0.5 and abs(avg["p_z"][-1]) < 1e-9
                                                     else None)
    if i is None:
        return math.nan, math.nan, 0
    return float(avg[column][i]), float(avg[column + "_sem"][i]), int(avg["realizations"][i])


def difference(proc, where, a, b, pmax):
    """(mean, SEM) of column a minus column b across seeds (paired within each realization, so correlated
    errors cancel); without per-seed curves, the averaged values with their SEMs in quadrature."""
    st = state(proc, where, pmax)
    if st is not None:
        return mean_sem(st[a] - st[b])[:2]
    ma, ea, _ = scalar(proc, where, a, pmax)
    mb, eb, _ = scalar(proc, where, b, pmax)
    return ma - mb, math.hypot(ea, eb)


def drho_u(proc, pmax):
    """Δρ_u in density points: rho at p_max minus rho unloaded (p_z back to 0), mean and SEM over seeds."""
    st_p, st_u = state(proc, "pmax", pmax), state(proc, "unloaded", pmax)
    if st_p is not None and st_u is not None:
        m, e, _ = mean_sem(100.0 * (st_p["density"] - st_u["density"]))
        return m, e, f"per realization, mean ± SEM over {proc.realizations}"
    mp, ep, _ = scalar(proc, "pmax", "density", pmax)
    mu, eu, _ = scalar(proc, "unloaded", "density", pmax)
    return (100.0 * (mp - mu), 100.0 * math.hypot(ep, eu),
            "from the averaged CSV (no per-seed curves): SEMs in quadrature, an overestimate since the two "
            "densities of one realization are correlated")


def rho_at_pz(proc, grid):
    """rho where the loading first reaches each p_z of the grid ('density - maximum pressure' curve),
    mean and SEM over realizations. Without curves, the averaged curve is inverted (SEM = p_z SEM / slope)."""
    if proc.runs:
        per_run = np.array([values_at(r, "p_z", grid, True, 0, load_end(r))["density"] for r in proc.runs])
        n = len(proc.runs)  # a point counts only where every realization reaches it (NaN propagates)
        mean = per_run.mean(axis=0)
        sem = per_run.std(axis=0, ddof=1) / math.sqrt(n) if n > 1 else np.full(len(grid), np.nan)
        return mean, sem
    avg = proc.avg
    le = load_end(avg)
    pz, rho, pz_sem = avg["p_z"][:le], avg["density"][:le], avg["p_z_sem"][:le]
    v = values_at({"p_z": np.maximum.accumulate(pz), "density": rho, "p_z_sem": pz_sem,
                   "slope": np.gradient(pz, rho) if le > 1 else pz}, "p_z", grid, True, 0, le)
    return v["density"], v["p_z_sem"] / np.maximum(v["slope"], 1e-12)


def loading_grid(pmax):
    top = min(PZ_RANGE[1], pmax)
    return np.geomspace(PZ_RANGE[0], top, 25)


def loading_comparison(procs, pmax):
    """rho at equal p_z for the coincident processes and "0;0": mean and SEM per process on the grid."""
    grid = loading_grid(pmax)
    out = {}
    for key in COINCIDENT + [(0.0, 0.0)] + FIG1 + list(procs):
        p = find(procs, key)
        if p is not None and p.label not in out:
            out[p.label] = rho_at_pz(p, grid)
    return grid, out


def quiet_nanmean(v):
    """Mean of the finite values; NaN (without numpy's warning) when there are none."""
    v = np.asarray(v, dtype=float)
    return float(np.mean(v[np.isfinite(v)])) if np.isfinite(v).any() else math.nan


def reference_rho(grid, by_label):
    """Mean rho of the coincident processes present at each p_z (reference of Fig. 1b), with its SEM."""
    present = [by_label[label_of(k)] for k in COINCIDENT if label_of(k) in by_label]
    if not present:
        return None, None
    m = np.mean([r[0] for r in present], axis=0)
    e = np.sqrt(np.sum([r[1] ** 2 for r in present], axis=0)) / len(present)
    return m, e


def branch(avg, pmax, stage):
    """The loading rows (stage 'load', p_max row included) or the unloading branch (from the p_max row)."""
    le = load_end(avg)
    if stage == "load":
        return slice(0, le)
    i = pmax_row(avg, pmax)
    return slice(i if i is not None else le, len(avg["phase"]))


def pair_points(a, b, q, pmax, stage):
    """Distance of process a's curve q(rho) ('p' or 'tau') from process b's, in units of the combined SEM.

    Loading: at equal rho on a's density grid (rows at fixed rho, so only q has an error), where both p_z
    reach PAIR_MIN_PZ (near rho0 every stress is noise around 0). Unloading: the rows are at fixed p_z and
    the branches are steep in rho (a 0.002 error in rho is ~0.6 GPa in p), so equal-rho differences are
    ill-conditioned; each of a's rows is compared with the nearest point of b's branch in the plane
    (Δrho / σ_rho, Δq / σ_q), the errors of both curves combined."""
    A, B = branch_rows(a, q, pmax, stage), branch_rows(b, q, pmax, stage)
    if len(A["rho"]) < 2 or len(B["rho"]) < 2:
        return None
    if stage == "load":
        lo, hi = max(A["rho"][0], B["rho"][0]), min(A["rho"][-1], B["rho"][-1])
        pzb = np.interp(A["rho"], B["rho"], B["p_z"])
        keep = (A["rho"] >= lo) & (A["rho"] <= hi) & (A["p_z"] >= PAIR_MIN_PZ) & (pzb >= PAIR_MIN_PZ)
        if not keep.any():
            return None
        rho, qa = A["rho"][keep], A["q"][keep]
        qb = np.interp(rho, B["rho"], B["q"])
        sem = np.hypot(A["q_sem"][keep], np.interp(rho, B["rho"], B["q_sem"]))
        with np.errstate(invalid="ignore", divide="ignore"):
            z = np.abs(qa - qb) / sem
        return {"rho": rho, "a": qa, "b": qb, "diff": qa - qb, "drho": np.zeros_like(rho), "sem": sem, "z": z}
    # unloading: b's branch densely resampled along its rows, then the nearest point for each row of a
    t = np.linspace(0.0, len(B["rho"]) - 1.0, 20 * len(B["rho"]))
    idx = np.arange(len(B["rho"]))
    Bd = {k: np.interp(t, idx, v) for k, v in B.items()}
    s_rho = np.hypot(A["rho_sem"][:, None], Bd["rho_sem"][None, :])
    s_q = np.hypot(A["q_sem"][:, None], Bd["q_sem"][None, :])
    with np.errstate(invalid="ignore", divide="ignore"):
        d2 = ((A["rho"][:, None] - Bd["rho"][None, :]) / s_rho) ** 2 + ((A["q"][:, None] - Bd["q"][None, :]) / s_q) ** 2
    j = np.nanargmin(np.where(np.isfinite(d2), d2, np.inf), axis=1)
    k = np.arange(len(A["rho"]))
    return {"rho": A["rho"], "a": A["q"], "b": Bd["q"][j], "diff": A["q"] - Bd["q"][j],
            "drho": A["rho"] - Bd["rho"][j], "sem": s_q[k, j], "z": np.sqrt(d2[k, j])}


def branch_rows(proc, q, pmax, stage):
    """rho, q and their SEMs (and p_z) on one branch of the averaged curve; loading sorted by rho."""
    s = branch(proc.avg, pmax, stage)
    out = {"rho": proc.avg["density"][s], "rho_sem": proc.avg["density_sem"][s], "q": proc.avg[q][s],
           "q_sem": proc.avg[q + "_sem"][s], "p_z": proc.avg["p_z"][s]}
    if stage == "load":
        order = np.argsort(out["rho"])
        out = {k: v[order] for k, v in out.items()}
    return out


# ========================================= verdicts and formatting ======================================

def fmt(x, err=math.nan):
    """x to the precision its error allows (two significant digits of the error), or 4 digits."""
    if x is None or not np.isfinite(x):
        return "n/a"
    if err is not None and np.isfinite(err) and err > 0:
        dec = max(0, 1 - int(math.floor(math.log10(err))))
        if x != 0:  # a value far inside its error bar still shows two significant digits
            dec = min(6, max(dec, 1 - int(math.floor(math.log10(abs(x))))))
        return f"{x:.{dec}f}"
    return f"{x:.4g}"


def fmt_err(err):
    return "–" if err is None or not np.isfinite(err) else f"{err:.2g}"


def compare(ours, err, key):
    """Verdict of a number against the paper's: agreement within 2 SEM (plus the paper's rounding), else
    'close' within 5 %, else 'differs'; with the difference in units of our SEM."""
    paper, half = PAPER[key][0], PAPER[key][1]
    if ours is None or not np.isfinite(ours):
        return "n/a", ""
    diff = ours - paper
    nsem = abs(diff) / err if err is not None and np.isfinite(err) and err > 0 else math.inf
    nsem_txt = ("+" if diff >= 0 else "") + sem_size(diff / err) if np.isfinite(nsem) else "–"
    if abs(diff) <= 2 * (err if np.isfinite(nsem) else 0.0):
        if paper and err > abs(paper):  # consistent with anything, the paper's value included
            return "inconclusive (within 2 SEM, but our error exceeds the paper's value)", nsem_txt
        return AGREE, nsem_txt
    if half and abs(diff) <= 2 * (err if np.isfinite(nsem) else 0.0) + half:
        if not np.isfinite(nsem):
            return f"agrees (within the paper's rounding ±{half:g}; no error bar)", nsem_txt
        return f"agrees (within 2 SEM + the paper's rounding ±{half:g})", nsem_txt
    rel = abs(diff) / abs(paper) * 100.0 if paper else math.inf
    size = f"{sem_size(nsem)} SEM" if np.isfinite(nsem) else "no error bar"
    if rel <= CLOSE_PCT_BY_KEY.get(key, CLOSE_PCT):
        return f"close (within {pct(rel)} %; {size})", nsem_txt
    return f"differs ({size}; {pct(rel)} %)" if np.isfinite(rel) else f"differs ({size})", nsem_txt


class Table:
    """The validation table: one row per number of model_notes.md 'Numbers the paper reports'."""

    def __init__(self):
        self.rows = []

    def add(self, quantity, key, paper, ours, err, verdict, unit="", nsem="", note=""):
        self.rows.append({"quantity": quantity, "paper value": paper, "ours": ours, "our error": err,
                          "verdict": verdict, "unit": unit, "difference [SEM]": nsem,
                          "paper source": PAPER[key][2], "how computed; candidate cause": note})

    def scalar(self, quantity, key, ours, err, unit, note="", cause=""):
        """A number with an error bar against the paper's; the cause is shown only when it does not agree."""
        verdict, nsem = compare(ours, err, key)
        paper = f"{PAPER[key][0]:.5g}"
        full = note if verdict.startswith(("agrees", "n/a")) else (note + " " + cause).strip()
        self.add(quantity, key, paper, fmt(ours, err), fmt_err(err), verdict, unit, nsem, full)

    def missing(self, quantity, key, paper, what, unit=""):
        self.add(quantity, key, paper, "n/a (not in data set)", "–", "n/a", unit, "", f"needs {what}")

    def calibration(self, quantity, key, paper, unit=""):
        self.add(quantity, key, paper, "see calibration", "–", "see calibration", unit, "",
                 "a calibration number: pass --model MODEL.json (nanopress calibrate, docs/calibration.md)")

    def write_csv(self, path):
        with open(path, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(self.rows[0]))
            w.writeheader()
            w.writerows(self.rows)

    def markdown(self):
        head = ["quantity", "paper value", "ours", "our error", "unit", "difference [SEM]", "verdict"]
        out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for r in self.rows:
            out.append("| " + " | ".join(str(r[h]).replace("|", "/") for h in head) + " |")
        return "\n".join(out)


# ============================================ the table rows ============================================

class Context:
    """What the cause texts need to be specific: the protocol, the bond reading, the data set size."""

    def __init__(self, proto, procs, readme_comments, title, model):
        self.proto, self.procs, self.comments, self.title = proto, procs, readme_comments, title
        # the data set the --model calibration was fitted to (its rows describe that data)
        self.model_data = model.get("provenance", {}).get("data_directory", "?") if model else None
        self.bias = PROTOCOL_BIAS.get((round(proto["strain-step"], 6), round(proto["force-tolerance"], 6)))

    def size_text(self):
        n = sorted({p.realizations for p in self.procs.values()})
        r = "/".join(str(x) for x in n)
        txt = f"N = {self.proto['particles']} particles and {r} realizations per process"
        if not self.proto["known"]:
            txt = txt.replace(" particles", " particles (assumed)")
        if self.proto["particles"] < PAPER_PROTOCOL["particles"]:
            txt += " (paper: N = 4000, 6–10 realizations; a small cell is biased, not only noisier)"
        return txt

    def protocol_bias(self, what):
        """The measured bias [points] of this campaign's step/tolerance on `what`; 0 for the paper's
        protocol, None where not measured."""
        st, tol = self.proto["strain-step"], self.proto["force-tolerance"]
        if st == PAPER_PROTOCOL["strain-step"] and tol == PAPER_PROTOCOL["force-tolerance"]:
            return 0.0
        return self.bias.get(what) if self.bias else None

    def protocol_text(self, what):
        """The campaign's departure from the paper's step/tolerance and its measured bias on `what`."""
        st, tol = self.proto["strain-step"], self.proto["force-tolerance"]
        if st == PAPER_PROTOCOL["strain-step"] and tol == PAPER_PROTOCOL["force-tolerance"]:
            return ""
        txt = f"the campaign's strain step {st:g} and tolerance {tol:g} (paper 0.0005, 1e-4)"
        b = self.protocol_bias(what)
        names = {"rho_0.1": "rho at 0.1 GPa", "rho_1": "rho at 1 GPa", "rho_5": "rho at 5 GPa",
                 "drho_u": "Δρ_u"}
        if b is not None:
            return txt + f" shift {names.get(what, what)} by {b:+g} points ({self.bias['source']})"
        return txt + f" (their bias on {names.get(what, 'this quantity')} is not measured)"

    def bond_text(self):
        b = self.proto["bond-unloading"]
        if b:
            return f"strong-bond unloading '{b}' (campaign file)"
        return ("strong-bond unloading not set in the campaign file, so the `dem run` default of the version "
                "that ran it: hertz-slope since docs/dem.md §8, to-zero before")


def add_loading_rows(t, procs, ctx):
    """Fig. 1 loading: the coincidence of "1;1", "0.5;1", "0;1" and the offset of "0;0"."""
    pmax = ctx.proto["pmax"]
    grid, by = loading_comparison(procs, pmax)
    present = [label_of(k) for k in COINCIDENT if label_of(k) in by]
    if len(present) < 2:
        t.missing("loading: max relative rho spread of '1;1', '0.5;1', '0;1' at equal p_z "
                  f"({PZ_RANGE[0]:g}–{min(PZ_RANGE[1], pmax):g} GPa)", "spread", "≤ 0.3", "two of them", "%")
    else:
        rhos = np.array([by[l][0] for l in present])
        sems = np.array([by[l][1] for l in present])
        hi, lo = np.nanargmax(rhos, axis=0), np.nanargmin(rhos, axis=0)
        cols = np.arange(len(grid))
        ref = np.nanmean(rhos, axis=0)
        spread = 100.0 * (rhos[hi, cols] - rhos[lo, cols]) / ref
        err = 100.0 * np.hypot(sems[hi, cols], sems[lo, cols]) / ref
        k = int(np.nanargmax(spread))
        within = np.nanmean(spread <= 2 * err) * 100.0
        high = grid >= PZ_HIGH
        kh = int(np.nanargmax(np.where(high, spread, -np.inf)))
        note = (f"100 (max − min)/mean of rho at equal p_z over {len(grid)} log-spaced p_z "
                f"({PZ_RANGE[0]:g}–{grid[-1]:g} GPa); largest at p_z = {grid[k]:.3g} GPa; median "
                f"{np.nanmedian(spread):.2g} %; spread ≤ 2 SEM at {within:.0f} % of the points; above "
                f"{PZ_HIGH:g} GPa the largest is {spread[kh]:.2g} ± {err[kh]:.2g} % (at {grid[kh]:.3g} GPa); "
                f"processes present: {', '.join(present)}. The maximum of a noisy spread is biased up.")
        verdict = ("agrees (below the paper's 0.3 %)" if spread[k] <= 0.3 else
                   "differs (no error bar: one realization)" if not np.isfinite(err[k]) else
                   AGREE if spread[k] - 2 * err[k] <= 0.3 else
                   f"differs ({(spread[k] - 0.3) / err[k]:.1f} SEM above 0.3 %)")
        if not verdict.startswith("agrees"):
            note += (f" Candidate causes: {ctx.size_text()}; the paper's 0.3 % is its own error estimate, not a "
                     "bound on the true spread.")
        t.add(f"loading: max relative rho spread of {', '.join(repr(p) for p in present)} at equal p_z",
              "spread", "≤ 0.3", fmt(spread[k], err[k]), fmt_err(err[k]), verdict, "%",
              f"{(spread[k] - 0.3) / err[k]:+.1f}" if err[k] > 0 else "", note)

    if "0;0" not in by or not present:
        t.missing("loading: rho('0;0') relative to the coincident processes at equal p_z", "offset_00", "≈ −1",
                  "'0;0' and one of '1;1', '0.5;1', '0;1'", "%")
        return
    ref, ref_e = reference_rho(grid, by)
    r00, e00 = by["0;0"]
    off = 100.0 * (r00 / ref - 1.0)
    off_e = 100.0 * np.hypot(e00 / ref, r00 * ref_e / ref ** 2)
    high = grid >= PZ_HIGH
    # errors of neighbouring points are correlated: the mean pointwise SEM, not SEM / sqrt(points)
    m, e = quiet_nanmean(off[high]), quiet_nanmean(off_e[high])
    note = (f"100 (rho_00/rho_ref − 1) at equal p_z, averaged over the {int(high.sum())} p_z points from "
            f"{PZ_HIGH:g} to {grid[-1]:g} GPa (error = mean pointwise SEM); over {PZ_RANGE[0]:g}–{grid[-1]:g} GPa "
            f"the mean is {np.nanmean(off):+.2f} % and it ranges {np.nanmin(off):+.2f} to {np.nanmax(off):+.2f} %; "
            f"{off[-1]:+.2f} ± {off_e[-1]:.2f} % at {grid[-1]:g} GPa; rho_ref = mean of {', '.join(present)}.")
    cause = f"Candidate causes: {ctx.size_text()}"
    if ctx.protocol_text("rho_5"):
        cause += "; " + ctx.protocol_text("rho_5") + " (the offset is a difference, so a common bias cancels)"
    cause += "; the paper gives only 'about 1 %', read from its Fig. 1."
    t.scalar(f"loading: rho('0;0') relative to the coincident processes at equal p_z, {PZ_HIGH:g}–"
             f"{grid[-1]:g} GPa", "offset_00", m, e, "%", note, cause)


def add_state_rows(t, procs, ctx):
    """Stresses and density at p_z = p_max of "0;0", "0;0.5" and "κ2,κ2" (Sec. 3)."""
    pmax = ctx.proto["pmax"]
    at = f"at p_z = {pmax:g} GPa" + ("" if pmax == 5.0 else " (paper: 5 GPa)")
    stress_cause = ("Candidate causes: the lateral stresses follow the tangential, twisting and rolling laws "
                    "(Eqs. 5–7) and the removal of their μ-limits in bonded contacts (model notes), which set "
                    "how much shear a compact carries; " + ctx.size_text() +
                    ("; " + ctx.protocol_text("stress") if ctx.protocol_text("stress") else "") + ".")
    bias = ctx.protocol_bias("rho_5")
    rho_cause = ("Candidate causes: " + (
        "the campaign runs the paper's step and tolerance" if bias == 0.0 else
        ctx.protocol_text("rho_5") + (", which makes a compact denser and so cannot explain a lower rho"
                                      if bias is not None and bias > 0 else "")) +
        "; the bond reading hardly moves the loading curve (−0.3 points at N = 500, docs/dem.md §8); what "
        "remains is the contact model's stiffness and adhesion (Eqs. 3–4 as printed, 3(1−ν)² prefactor), the "
        "aggregated initial structure (ref. [16] not available) and " + ctx.size_text() + ".")
    specs = [
        ((0.0, 0.0), "p", "p_00", "GPa", "hydrostatic p = (p_x + p_y + p_z)/3", stress_cause +
         " The paper's own p = 3.9 and p_z = 5 imply τ = √(2/3)(p_z − p_x) = 1.35 GPa for uniaxial compression."),
        ((0.0, 0.0), "tau", "tau_00", "GPa", "τ = plain norm of the stress deviator (Eq. 2)", stress_cause),
        ((0.0, 0.5), "density", "rho_005", "1", "rho (solid fraction)", rho_cause),
        ((0.0, 0.5), "p_x", "px_005", "GPa", "p_x", stress_cause),
        ((0.0, 0.5), "p_y", "py_005", "GPa", "p_y", stress_cause),
        ((KAPPA[2], KAPPA[2]), "density", "rho_k2", "1", "rho (solid fraction)", rho_cause),
        ((KAPPA[2], KAPPA[2]), "p_x", "px_k2", "GPa", "p_x", stress_cause),
        ((KAPPA[2], KAPPA[2]), "p_y", "py_k2", "GPa", "p_y", stress_cause),
    ]
    for key, col, pkey, unit, what, cause in specs:
        name = f"'{label_of(key)}' {what} {at}"
        p = find(procs, key)
        if p is None:
            t.missing(name, pkey, f"{PAPER[pkey][0]:g}", f"process '{label_of(key)}'", unit)
            continue
        m, e, n = scalar(p, "pmax", col, pmax)
        t.scalar(name, pkey, m, e, unit, f"mean ± SEM of {n} realizations, interpolated at p_z = p_max.", cause)
    p = find(procs, (KAPPA[2], KAPPA[2]))
    name = f"'κ2,κ2' p_x − p_y {at}"
    if p is None:
        t.missing(name, "pxy_k2", "0 (≡)", "process 'κ2,κ2'", "GPa")
    else:
        m, e = difference(p, "pmax", "p_x", "p_y", pmax)
        t.scalar(name, "pxy_k2", m, e, "GPa", "paired within each realization (a symmetry check of the cell).",
                 "A nonzero mean beyond 2 SEM would mean an anisotropic initial structure or a bug in the "
                 "strain path; with few realizations each cell's own anisotropy dominates.")


def add_pair_rows(t, procs, ctx):
    """Fig. 2: p(rho) and tau(rho) of each Eq. (8) pair coincide within error, loading and unloading."""
    pmax = ctx.proto["pmax"]
    for a_key, b_key in PAIRS:
        a, b = find(procs, a_key), find(procs, b_key)
        la, lb = label_of(a_key), label_of(b_key)
        for q, qname in (("p", "p(rho)"), ("tau", "τ(rho)")):
            name = f"pair '{la}' / '{lb}': {qname} coincide"
            if a is None or b is None:
                missing = " and ".join(f"'{l}'" for l, p in ((la, a), (lb, b)) if p is None)
                t.missing(name, "pairs", "within error", f"process {missing}", "GPa")
                continue
            t.add(name, "pairs", "within error", *pair_verdict(a, b, q, pmax, ctx))


def pair_verdict(a, b, q, pmax, ctx):
    """(ours, error, verdict, unit, nsem, note) for one pair and one invariant, loading and unloading together.
    Agreement: at least 90 % of the compared points within 2 combined SEM (neighbouring points are
    correlated, so a systematic offset fails many at once)."""
    parts, within, total, worst, rel_fail = [], 0, 0, None, []
    for stage in ("load", "unload"):
        d = pair_points(a, b, q, pmax, stage)
        if d is None:
            parts.append(f"{stage}: no common range")
            continue
        if not np.isfinite(d["z"]).any():
            parts.append(f"{stage}: no error bars (one realization)")
            continue
        ok = d["z"] <= 2.0
        within, total = within + int(np.sum(ok)), total + len(ok)
        k = int(np.nanargmax(np.where(np.isfinite(d["z"]), d["z"], -1.0)))
        where = (f"Δ{q} = {d['diff'][k]:+.3g} GPa" + (f", Δrho = {d['drho'][k]:+.4f}" if stage == "unload" else "")
                 + f" at rho = {d['rho'][k]:.3f}")
        parts.append(f"{stage}: {100 * np.mean(ok):.0f} % of {len(ok)} points within 2 SEM, largest distance "
                     f"{d['z'][k]:.1f} SEM ({where})")
        scale = np.maximum(np.maximum(np.abs(d["a"]), np.abs(d["b"])), 1e-12)
        rel_fail += list((np.abs(d["diff"]) / scale * 100.0)[~ok])
        if worst is None or d["z"][k] > worst[0]:
            worst = (d["z"][k], d["sem"][k], abs(d["diff"][k]))
    if total == 0:
        return "n/a", "–", "n/a", "GPa", "", "; ".join(parts)
    frac = 100.0 * within / total
    ours = f"{frac:.0f} % of {total} points within 2 SEM; worst {worst[0]:.1f} SEM"
    if frac >= 90.0:
        verdict = f"agrees (within 2 SEM at {frac:.0f} % of points)"
    elif max(rel_fail) <= CLOSE_PCT:
        verdict = f"close (within {pct(max(rel_fail))} % where outside 2 SEM; worst {worst[0]:.1f} SEM)"
    else:
        verdict = f"differs ({frac:.0f} % of points within 2 SEM; worst {worst[0]:.1f} SEM)"
    note = (f"Loading at equal rho where both p_z ≥ {PAIR_MIN_PZ:g} GPa; unloading as the nearest approach of "
            "the two branches in units of the combined SEM of rho and of the invariant. " + "; ".join(parts) + ".")
    if not verdict.startswith("agrees"):
        note += (" Candidate causes: a real third-invariant effect (the pair differs in I_3 and in its lateral "
                 "stresses), or " + ctx.size_text() + ".")
    return ours, fmt_err(worst[1]), verdict, "GPa", f"{worst[0]:.1f}", note


def add_unloading_rows(t, procs, ctx):
    """Δρ_u of "1;1" and "0;0", their ratio, and the unloaded density difference (Sec. 3)."""
    pmax = ctx.proto["pmax"]
    p11, p00 = find(procs, (1.0, 1.0)), find(procs, (0.0, 0.0))
    res = {}
    for p, key, lab in ((p11, "drho_u_11", "1;1"), (p00, "drho_u_00", "0;0")):
        name = f"Δρ_u '{lab}' = rho(p_max) − rho(unloaded), ×100"
        if p is None:
            t.missing(name, key, f"{PAPER[key][0]:g}", f"process '{lab}'", "points")
            continue
        m, e, how = drho_u(p, pmax)
        rho_max = scalar(p, "pmax", "density", pmax)[0]
        res[lab] = (m, e)
        t.scalar(name, key, m, e, "points",
                 f"rho at p_z = p_max minus rho where unloading returns to p_z = 0 (interpolated between steps), "
                 f"{how}.", unloading_cause(m, rho_max, key, ctx))
    name = "ratio Δρ_u('1;1') / Δρ_u('0;0')"
    if len(res) < 2:
        t.missing(name, "drho_u_ratio", f"{PAPER['drho_u_ratio'][0]:.3g}", "processes '1;1' and '0;0'")
    else:
        (a, ea), (b, eb) = res["1;1"], res["0;0"]
        r = a / b
        er = abs(r) * math.hypot(ea / a, eb / b)
        t.scalar(name, "drho_u_ratio", r, er, "1", "independent processes: relative errors in quadrature.",
                 "Candidate causes: the ratio is less sensitive to the bond reading than each Δρ_u "
                 "(docs/dem.md §8: reversible 1.22, paper 1.28); " + ctx.size_text() + ".")
    name = "unloaded rho('0;0') − rho('1;1'), ×100"
    if p11 is None or p00 is None:
        t.missing(name, "unloaded_diff", "≈ +2", "processes '1;1' and '0;0'", "points")
        return
    m0, e0, _ = scalar(p00, "unloaded", "density", pmax)
    m1, e1, _ = scalar(p11, "unloaded", "density", pmax)
    d, e = 100.0 * (m0 - m1), 100.0 * math.hypot(e0, e1)
    rel = 100.0 * (m0 / m1 - 1.0) if np.isfinite(m1) and m1 else math.nan
    t.scalar(name, "unloaded_diff", d, e, "points",
             f"rho where p_z returns to 0, independent processes in quadrature; relative: {rel:+.2f} %.",
             "Candidate causes: it is the difference of the two Δρ_u above plus the loading offset of '0;0', "
             "so it inherits the strong-bond unloading reading — " + ctx.bond_text() + "; the paper's "
             "'about 2 %' may be relative (ours relative is given above); " + ctx.size_text() + ".")


def unloading_cause(m, rho_max, key, ctx):
    """Why a Δρ_u can differ: the bond reading first (docs/dem.md §8), then protocol, reading, size."""
    rel = m / rho_max if np.isfinite(rho_max) and rho_max else math.nan  # points / solid fraction = %
    bits = ["Candidate causes: the strong-bond unloading reading — " + ctx.bond_text() +
            "; at N = 500 docs/dem.md §8 measured Δρ_u('1;1') = " +
            ", ".join(f"{v:g} ({k})" for k, v in BOND_READING_DRHO_U_11.items()) + " points"]
    if np.isfinite(m) and m < 5.0:
        bits.append(f"ours ({m:.2g} points) is the signature of 'to-zero'")
    pt, b = ctx.protocol_text("drho_u"), ctx.protocol_bias("drho_u")
    if pt:
        bits.append(pt + (f", so at the paper's protocol ours would be ≈ {m - b:.3g} points" if b else ""))
    bits.append(f"if the paper's % is relative to rho(p_max), ours reads {rel:.3g} % (paper "
                f"{PAPER[key][0]:g} %)")
    if np.isfinite(rho_max) and rho_max < PAPER["rho_005"][0]:
        bits.append(f"our rho(p_max) = {rho_max:.3f} (paper ≈ 0.745 for '0;0.5') leaves less elastic overlap "
                    "to recover")
    bits.append(ctx.size_text())
    return "; ".join(bits) + "."


def add_low_pressure_row(t, procs, ctx):
    """Fig. 6: at p_max ≤ 100 MPa "1;1" reaches the highest rho (the rho part is DEM data; rho_plast needs K)."""
    name = "rho at p_z = 0.1 GPa: '1;1' minus the highest of '0;1', '0;0', '0;-0.3', ×100"
    p11 = find(procs, (1.0, 1.0))
    others = [find(procs, k) for k in FIG6_OTHERS if find(procs, k) is not None]
    if p11 is None or not others:
        t.missing(name, "rho_low_11", "> 0", "'1;1' and one of '0;1', '0;0', '0;-0.3'", "points")
        return
    grid = [0.1]
    m11, e11 = (v[0] for v in rho_at_pz(p11, grid))
    best = max(((rho_at_pz(p, grid), p.label) for p in others), key=lambda x: x[0][0][0])
    (mo, eo), lab = (v[0] for v in best[0]), best[1]
    d, e = 100.0 * (m11 - mo), 100.0 * math.hypot(e11, eo)
    if not np.isfinite(e):
        verdict = "agrees in sign (no error bar)" if d > 0 else "differs (no error bar)"
    elif d > 2 * e:
        verdict = AGREE.replace("within", "above 0 by more than")
    elif d > 0:
        verdict = "agrees in sign (less than 2 SEM above 0)"
    else:
        verdict = f"differs ('{lab}' is denser by {-d / e:.1f} SEM)" if e > 0 else "differs"
    note = (f"densest other process: '{lab}'; the rho_plast half of the statement needs the calibration "
            "(Δρ_ela is small at 0.1 GPa). " + ("" if verdict.startswith("agrees") else
                                                 "Candidate causes: " + ctx.size_text() + "; " +
                                                 ctx.protocol_text("rho_0.1") + "."))
    t.add(name, "rho_low_11", "> 0", fmt(d, e), fmt_err(e), verdict, "points",
          f"{d / e:+.1f}" if e > 0 else "", note)


# ------------------------------------------ calibration rows (--model) -----------------------------------

def model_values(model):
    """{name: (value, sd, interval)} from provenance.confidence_intervals, plus the coefficients of the
    file itself (no error) where a bootstrap did not run."""
    out = {}
    if model is None:
        return out
    el, yl, fl = model.get("elastic", {}), model.get("yield", {}), model.get("flow", {})
    plain = {"k1_GPa": el.get("k1_GPa"), "k2_GPa": el.get("k2_GPa"), "k3": el.get("k3"),
             "tau1.c0": yl.get("tau1", {}).get("c0"), "tau1.c1": yl.get("tau1", {}).get("c1"),
             "tau2.c0": yl.get("tau2", {}).get("c0"), "tau2.c1": yl.get("tau2", {}).get("c1"),
             "omega1": fl.get("omega1"), "omega2": fl.get("omega2")}
    for k, v in plain.items():
        if v is not None:
            out[k] = (float(v), math.nan, None)
    ci = model.get("provenance", {}).get("confidence_intervals", {}).get("values", {})
    for k, v in ci.items():
        out[k] = (float(v["value"]) if v.get("value") is not None else math.nan,
                  float(v["sd"]) if v.get("sd") is not None else math.nan, v.get("interval"))
    return out


def interval_text(iv, scale=1.0):
    return f"95 % bootstrap interval [{iv[0] * scale:.4g}, {iv[1] * scale:.4g}]" if iv else "no interval"


def add_calibration_rows(t, model, ctx):
    """The calibration numbers of the table: from --model, else 'see calibration'."""
    mv = model_values(model)
    simple = [("K(rho), Eq. (12): k1", "k1", "k1_GPa", 1.0, "GPa"),
              ("K(rho), Eq. (12): k2", "k2", "k2_GPa", 1.0, "GPa"),
              ("K(rho), Eq. (12): k3", "k3", "k3", 1.0, "1"),
              ("Δρ_ela(p_max), '1;1', ×100", "drho_ela_11", "1:1 drho_ela(pmax)", 100.0, "points"),
              ("rho_∞, '1;1'", "rho_inf_11", "1:1 rho_inf", 1.0, "1"),
              ("rho_∞, '0;-0.3'", "rho_inf_03", "0:-0.3 rho_inf", 1.0, "1"),
              ("τ1 = c0 + c1 rho_plast: c0", "tau1_c0", "tau1.c0", 1.0, "1"),
              ("τ1: c1", "tau1_c1", "tau1.c1", 1.0, "1"),
              ("τ2 = c0 + c1 rho_plast: c0", "tau2_c0", "tau2.c0", 1.0, "1"),
              ("τ2: c1", "tau2_c1", "tau2.c1", 1.0, "1"),
              ("ω = ω1 − ω2 τ_p, Eq. (22): ω1", "omega1", "omega1", 1.0, "1"),
              ("ω2", "omega2", "omega2", 1.0, "1")]
    prov = model.get("provenance", {}) if model else {}
    source = prov.get("data_directory", "?")
    common = (f"the calibration inherits its DEM data set ({source}; {model_size(prov)}); see docs/calibration.md "
              "for its fit residuals")
    k_cause = stiffness_cause(model)
    specific = {
        "k1": k_cause, "k2": k_cause, "k3": k_cause, "k_oy": "",
        "drho_ela_11": "Δρ_ela = ∫ rho/K dp (Eq. 13) scales as 1/K: " + k_cause,
        "rho_plast_diff": ("rho_plast = rho − Δρ_ela: with a stiff K the '1;1' compact keeps more of its density "
                           "as plastic, which shrinks this difference (" + k_cause.rstrip("; ") + "); "),
        "rho_plast_high_11": "rho_plast = rho − Δρ_ela: it moves with K (see k1–k3); ",
        "rho_inf_11": ("rho_∞ extrapolates rho_plast(1/√p_z) from 1–5 GPa, so it moves with Δρ_ela and K; "),
        "rho_inf_03": "rho_∞ extrapolates rho_plast(1/√p_z) from 1–5 GPa, so it moves with Δρ_ela and K; ",
        "tau1_c0": "the levels sit near the apex, where τ1 and τ2 anticorrelate (docs/calibration.md §3); ",
        "omega1": "ω by Eq. (21) is a ratio of small differences of unit vectors; ",
    }
    for k in ("tau1_c1", "tau2_c0", "tau2_c1"):
        specific[k] = specific["tau1_c0"]
    specific["omega2"] = specific["omega_common"] = specific["normality"] = specific["omega1"]

    def cal_cause_for(key):
        return "Candidate causes: " + specific.get(key, "") + common + "."
    qualitative = [("K(rho): processes with Oy extension deviate from Eq. (12)", "k_oy", "deviate", k_oy_row),
                   ("ν_p(rho = 0.6), Eq. (11): spread between '0.5;1', '0;1', '0;0'", "nu_proc", "≠ 0", nu_proc_row),
                   ("ν_p,x − ν_p,y at rho = 0.6, '0;0.5'", "nu_xy", "≠ 0", nu_xy_row),
                   ("rho_plast(5 GPa): others minus '1;1' (lowest), ×100", "rho_plast_high_11", "> 0",
                    rho_plast_low_row),
                   ("rho_plast(5 GPa): '0;0' − '1;1', ×100", "rho_plast_diff", "1.5", rho_plast_diff_row),
                   ("p_a(rho_plast) of Eq. (14)", "p_a", "the '1;1' curve", p_a_row),
                   ("coaxiality, Eq. (16)", "coax", "holds", None),
                   ("normality (associated rule), Eq. (17): violated except '1;1'", "normality", "violated",
                    normality_row),
                   ("ω(τ_p) common to all iso-lines: RMS of ω about Eq. (22)", "omega_common", "common",
                    omega_common_row)]
    if model is None:
        for name, key, _, _, unit in simple[:3]:
            t.calibration(name, key, f"{PAPER[key][0]:g}", unit)
        t.calibration(qualitative[0][0], "k_oy", "deviate")
        t.calibration(qualitative[1][0], "nu_proc", "≠ 0")
        t.calibration(qualitative[2][0], "nu_xy", "≠ 0")
        t.calibration(simple[3][0], "drho_ela_11", "12.68", "points")
        for name, key, paper, _ in qualitative[3:5]:
            t.calibration(name, key, paper, "points")
        for name, key, _, _, unit in simple[4:10]:
            t.calibration(name, key, f"{PAPER[key][0]:g}", unit)
        t.calibration(qualitative[5][0], "p_a", "the '1;1' curve")
        for k in COAXIAL:
            t.calibration(f"coaxiality, Eq. (16), '{label_of(k)}'", "coax", "holds within error")
        t.calibration(qualitative[7][0], "normality", "violated")
        for name, key, _, _, unit in simple[10:]:
            t.calibration(name, key, f"{PAPER[key][0]:g}", unit)
        t.calibration(qualitative[8][0], "omega_common", "common")
        return

    def one(name, key, mkey, scale, unit):
        if mkey not in mv:
            t.add(name, key, f"{PAPER[key][0]:g}", "n/a (not in model file)", "–", "n/a", unit, "", "")
            return
        v, sd, iv = mv[mkey]
        note = f"model file value, error = bootstrap sd; {interval_text(iv, scale)}."
        if iv and iv[0] == iv[1]:
            note += " The fit sits at a bound (the interval has zero width), so the sd understates its error."
        if key == "drho_ela_11" and np.isfinite(v) and v:
            note += (f" Ours is {PAPER[key][0] / (100 * v):.3g}× smaller than the paper's: Eq. (13) integrates "
                     "rho/K, so a K stiffer than Eq. (12) at high density (rows k1–k3) gives a smaller Δρ_ela.")
        t.scalar(name, key, v * scale, sd * scale, unit, note, cal_cause_for(key))

    def judged(name, key, paper, result):
        ours, err, verdict, unit, nsem, note = result
        if verdict.startswith(("differs", "inconclusive")):
            note = (note + " " + cal_cause_for(key)).strip()
        t.add(name, key, paper, ours, err, verdict, unit, nsem, note)

    for spec in simple[:3]:
        one(*spec)
    for name, key, paper, fn in qualitative[:3]:
        judged(name, key, paper, fn(model, mv))
    one(*simple[3])
    for name, key, paper, fn in qualitative[3:5]:
        judged(name, key, paper, fn(model, mv))
    for spec in simple[4:10]:
        one(*spec)
    t.add(qualitative[5][0], "p_a", "the '1;1' curve", "by construction", "–", "agrees (by construction)",
          "", "", "nanopress calibrate takes p_a from the '1;1' loading curve (docs/calibration.md §3).")
    for k in COAXIAL:
        t.add(f"coaxiality, Eq. (16), '{label_of(k)}'", "coax", "holds within error", *coax_row(mv, k))
    judged(qualitative[7][0], "normality", "violated", normality_row(model, mv))
    for spec in simple[10:]:
        one(*spec)
    judged(qualitative[8][0], "omega_common", "common", omega_common_row(model, mv))


def bulk_modulus(k1, k2, k3, rho):
    """Eq. (12): K(rho) = k1 rho + k2 rho exp(k3 rho) [GPa]."""
    return k1 * rho + k2 * rho * math.exp(k3 * rho)


def stiffness_cause(model):
    """Our K(rho = 0.7) against Eq. (12)'s, and what a stiffness excess points at."""
    el = (model or {}).get("elastic", {})
    if not all(k in el for k in ("k1_GPa", "k2_GPa", "k3")):
        return ""
    ours = bulk_modulus(el["k1_GPa"], el["k2_GPa"], el["k3"], 0.7)
    paper = bulk_modulus(PAPER["k1"][0], PAPER["k2"][0], PAPER["k3"][0], 0.7)
    txt = f"our K(rho = 0.7) = {ours:.3g} GPa is {ours / paper:.2g}× that of Eq. (12) ({paper:.3g} GPa)"
    if ours > 1.2 * paper:
        txt += (" — a stiffness excess at high density is what 'to-zero' bonds give (the probe meets the steep "
                "f_e(r_min)/Δr_ch line, docs/dem.md §8): check that data set's bond reading")
    return txt + "; "


def model_size(prov):
    """The realizations of the model's data set, as its provenance lists them ("1:1 (3)", ...)."""
    procs = prov.get("processes", [])
    counts = sorted({m.group(1) for p in procs for m in [re.search(r"\((\d+)\)", p)] if m})
    return f"{len(procs)} processes, {'/'.join(counts) or '?'} realizations each" if procs else "size unknown"


def significance_row(d, e, note, expect_nonzero=True):
    """(ours, err, verdict, unit, nsem, note) for a claim that a difference is nonzero (or positive)."""
    if not np.isfinite(d):
        return "n/a (not in model file)", "–", "n/a", "", "", note
    z = d / e if np.isfinite(e) and e > 0 else math.inf
    if expect_nonzero:
        verdict = (f"agrees (nonzero by {abs(z):.1f} SEM)" if abs(z) > 2 else
                   f"inconclusive (only {abs(z):.1f} SEM from 0)")
    else:
        verdict = (f"agrees (positive by {z:.1f} SEM)" if z > 2 else
                   "agrees in sign (less than 2 SEM)" if d > 0 else
                   f"inconclusive ({z:.1f} SEM from 0)" if z >= -2 else f"differs ({z:.1f} SEM)")
    return fmt(d, e), fmt_err(e), verdict, "", f"{z:+.1f}" if np.isfinite(z) else "", note


def k_oy_row(model, mv):
    fr = model.get("provenance", {}).get("fit_residuals", {}).get("elastic_K_rms_GPa_by_process", {})
    excl = model.get("provenance", {}).get("elastic_fit_excluded", [])
    incl = model.get("provenance", {}).get("elastic_fit_processes", [])
    ex = [fr[p] for p in excl if p in fr and ":-" in p]  # Oy extension: ky < 0
    inn = [fr[p] for p in incl if p in fr]
    if not ex or not inn:
        return "n/a (not in model file)", "–", "n/a", "GPa", "", ""
    a, b = float(np.mean(ex)), float(np.mean(inn))
    verdict = "agrees (qualitative: no error bar)" if a > b else "differs (qualitative)"
    return (f"RMS of K − K(rho): {a:.3g} (Oy extension) vs {b:.3g} (fitted)", "–", verdict, "GPa", "",
            "mean RMS residual of the probe K about Eq. (12) by process (model file fit_residuals).")


def nu_proc_row(model, mv):
    keys = [f"{k}:1 nu_x(rho=0.6)" for k in ("0.5", "0")] + ["0:0 nu_x(rho=0.6)"]
    vals = [mv[k] for k in keys if k in mv]
    if len(vals) < 2:
        return "n/a (not in model file)", "–", "n/a", "", "", ""
    hi = max(vals, key=lambda v: v[0])
    lo = min(vals, key=lambda v: v[0])
    return significance_row(hi[0] - lo[0], math.hypot(hi[1], lo[1]),
                            "max − min of ν_x at rho = 0.6; bootstrap sds in quadrature.")


def nu_xy_row(model, mv):
    a, b = mv.get("0:0.5 nu_x(rho=0.6)"), mv.get("0:0.5 nu_y(rho=0.6)")
    if a is None or b is None:
        return "n/a (not in model file)", "–", "n/a", "", "", ""
    return significance_row(a[0] - b[0], math.hypot(a[1], b[1]),
                            "bootstrap sds in quadrature (they are correlated within the process: rough).")


def rho_plast_low_row(model, mv):
    ref = mv.get("1:1 rho_plast(pmax)")
    others = [mv[f"{k} rho_plast(pmax)"] for k in ("0:1", "0:0", "0:-0.3") if f"{k} rho_plast(pmax)" in mv]
    if ref is None or not others:
        return "n/a (not in model file)", "–", "n/a", "points", "", ""
    low = min(others, key=lambda v: v[0])
    out = significance_row(100 * (low[0] - ref[0]), 100 * math.hypot(low[1], ref[1]),
                           "lowest of '0;1', '0;0', '0;-0.3' minus '1;1' at p_max only (the model file has no "
                           "rho_plast curve for 1–5 GPa).", expect_nonzero=False)
    return out[:3] + ("points",) + out[4:]


def rho_plast_diff_row(model, mv):
    a, b = mv.get("0:0 rho_plast(pmax)"), mv.get("1:1 rho_plast(pmax)")
    if a is None or b is None:
        return "n/a (not in model file)", "–", "n/a", "points", "", ""
    d, e = 100 * (a[0] - b[0]), 100 * math.hypot(a[1], b[1])
    verdict, nsem = compare(d, e, "rho_plast_diff")
    return fmt(d, e), fmt_err(e), verdict, "points", nsem, "bootstrap sds in quadrature."


def p_a_row(model, mv):
    return "by construction", "–", "agrees (by construction)", "", "", ""


def coax_row(mv, key):
    """How many rho_plast levels of one process have p_y − p_y^(ass) with 0 inside its interval."""
    mk = f"{key[0]:g}:{key[1]:g}"
    pts = [v for k, v in mv.items() if k.startswith(mk + " @") and k.endswith("p_y - p_y_ass")]
    if not pts:
        return "n/a (not in model file)", "–", "n/a", "GPa", "", ""
    hold = sum(1 for v, sd, iv in pts if iv and iv[0] <= 0.0 <= iv[1])
    sd = float(np.median([p[1] for p in pts]))
    # a 95 % interval misses the truth at 1 of 20 levels: one miss in a handful is not a violation
    if hold == len(pts):
        verdict = f"agrees (within the 95 % interval at {hold} of {len(pts)} levels)"
    elif len(pts) - hold <= max(1, round(0.1 * len(pts))):
        verdict = f"agrees (holds at {hold} of {len(pts)} levels; one miss is expected of 95 % intervals)"
    else:
        verdict = f"differs (violated at {len(pts) - hold} of {len(pts)} levels)"
    note = "p_y − p_y^(ass) at each rho_plast level; holds where 0 is inside its bootstrap interval."
    if verdict.startswith("differs"):
        note += (" Candidate causes: the Eq. (15) split (ν = 0) decides the plastic strain rates that enter "
                 "Eq. (16); small cells (N) give rough intervals.")
    return f"holds at {hold} of {len(pts)} levels", f"{sd:.2g}", verdict, "GPa", "", note


def normality_row(model, mv):
    """ω = 0 is the associated rule: normality is violated at a point where ω's interval excludes 0."""
    pts = [v for k, v in mv.items() if k.endswith(" omega") and " @" in k and not k.startswith("1:1")]
    if not pts:
        return "n/a (not in model file)", "–", "n/a", "", "", ""
    viol = sum(1 for v, sd, iv in pts if iv and (iv[0] > 0.0 or iv[1] < 0.0))
    frac = viol / len(pts)
    verdict = (f"agrees (ω ≠ 0 at {viol} of {len(pts)} points)" if frac >= 0.9 else
               f"inconclusive (ω ≠ 0 resolved at {viol} of {len(pts)} points only)")
    return (f"ω ≠ 0 at {viol} of {len(pts)} points", f"{float(np.median([p[1] for p in pts])):.2g}", verdict,
            "", "", "per point ω by Eq. (21) with its bootstrap interval; '1;1' has n = t (0/0) and is left out.")


def omega_common_row(model, mv):
    rms = model.get("provenance", {}).get("fit_residuals", {}).get("omega_law_rms")
    sds = [v[1] for k, v in mv.items() if k.endswith(" omega") and " @" in k and np.isfinite(v[1])]
    if rms is None or not sds:
        return "n/a (not in model file)", "–", "n/a", "", "", ""
    sd = float(np.median(sds))
    verdict = ("agrees (scatter about one law within the point errors)" if rms <= 2 * sd else
               f"differs (scatter {rms / sd:.1f}× the median point error)")
    return (f"RMS {rms:.2g}", f"{sd:.2g}", verdict, "", f"{rms / sd:.1f}",
            "RMS of all ω points about the one law against the median bootstrap sd of a point.")


# ================================================ figures ===============================================

def colors(procs):
    """One distinct colour per process, the same in every figure; the paper's Fig. 1 processes get the
    first (strongest) colours and are drawn bold."""
    palette = list(plt.get_cmap("tab10").colors) + list(plt.get_cmap("Dark2").colors)
    keys = sorted(procs, key=lambda k: (not bold(k), -k[0] - k[1], -k[1]))
    return {k: palette[i % len(palette)] for i, k in enumerate(keys)}


def ordered(procs):
    """(key, process) in the paper's order of section 2: "1;1" ... "0;-0.3", then "κ1,κ1" ... "κ3,κ3"."""
    def rank(item):
        key, p = item
        return (p.label.startswith("κ"), -key[0], -key[1])
    return sorted(procs.items(), key=rank)


def bold(key):
    return any(abs(key[0] - a) < 1e-9 and abs(key[1] - b) < 1e-9 for a, b in FIG1)


def fig1_loading(procs, ctx, path):
    """(a) p_z(rho) on loading, log p_z, ±1 SEM bands; (b) rho at equal p_z relative to the coincident three."""
    pmax = ctx.proto["pmax"]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 5))
    col = colors(procs)
    for key, p in ordered(procs):
        s = branch(p.avg, pmax, "load")
        rho, pz, e = p.avg["density"][s], p.avg["p_z"][s], p.avg["p_z_sem"][s]
        lw, alpha = (1.8, 1.0) if bold(key) else (0.8, 0.7)
        a1.plot(rho, np.where(pz > 0, pz, np.nan), color=col[key], lw=lw, alpha=alpha, label=p.label)
        a1.fill_between(rho, np.clip(pz - e, 1e-6, None), np.clip(pz + e, 1e-6, None), color=col[key],
                        alpha=0.2, lw=0)
    a1.set_yscale("log")
    a1.set_ylim(1e-3, pmax * 1.3)
    a1.set_xlabel("density ρ (solid fraction)")
    a1.set_ylabel("p_z [GPa]")
    a1.set_title("(a) loading p_z(ρ), bands ±1 SEM (paper Fig. 1)", fontsize=9)
    a1.legend(fontsize=7, ncol=2)
    a1.grid(alpha=0.3, which="both")

    grid, by = loading_comparison(procs, pmax)
    ref, _ = reference_rho(grid, by)
    if ref is None:
        a2.text(0.5, 0.5, "none of '1;1', '0.5;1', '0;1' in the data set", ha="center", transform=a2.transAxes)
    else:
        for key, p in ordered(procs):
            if p.label not in by:
                continue
            m, e = by[p.label]
            lw = 1.8 if bold(key) else 0.8
            a2.plot(grid, 100 * (m / ref - 1), color=col[key], lw=lw, label=p.label)
            a2.fill_between(grid, 100 * ((m - e) / ref - 1), 100 * ((m + e) / ref - 1), color=col[key], alpha=0.2,
                            lw=0)
        for y, txt in ((0.3, "±0.3 % (paper)"), (-0.3, None), (-1.0, "'0;0': ≈ −1 % (paper)")):
            a2.axhline(y, color="k", ls=":", lw=1)
            if txt:
                a2.text(grid[0], y, txt, fontsize=7, va="bottom")
        a2.set_xscale("log")
        a2.legend(fontsize=7, ncol=2)
    a2.set_xlabel("p_z [GPa]")
    a2.set_ylabel("100 (ρ / ρ_ref − 1) at equal p_z [%]")
    a2.set_title("(b) density against the mean ρ_ref of '1;1', '0.5;1', '0;1' (bands ±1 SEM of each)",
                 fontsize=9)
    a2.grid(alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig1_unloading(procs, ctx, path):
    """p_z(rho) on unloading from p_max (bands ±1 SEM in rho: the rows are at fixed p_z), loading top dotted."""
    pmax = ctx.proto["pmax"]
    fig, ax = plt.subplots(figsize=(7.5, 5))
    col = colors(procs)
    for key, p in ordered(procs):
        s = branch(p.avg, pmax, "unload")
        rho, pz, e = p.avg["density"][s], p.avg["p_z"][s], p.avg["density_sem"][s]
        if len(rho) < 2:
            continue
        lw = 1.8 if bold(key) else 0.8
        ax.plot(rho, pz, color=col[key], lw=lw, label=p.label)
        ax.fill_betweenx(pz, rho - e, rho + e, color=col[key], alpha=0.2, lw=0)
        sl = branch(p.avg, pmax, "load")
        rl, pl = p.avg["density"][sl], p.avg["p_z"][sl]
        top = rl >= rho.min() - 0.02
        ax.plot(rl[top], pl[top], color=col[key], lw=0.7, ls=":")
    ax.set_xlabel("density ρ (solid fraction)")
    ax.set_ylabel("p_z [GPa]")
    ax.set_ylim(0, pmax * 1.05)
    ax.set_title("unloading p_z(ρ) from p_max (solid, bands ±1 SEM in ρ); end of loading dotted (paper Fig. 1)",
                 fontsize=8)
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig2_pairs(procs, ctx, path):
    """Top: τ(rho) and p(rho) of the Eq. (8) pairs (solid '0;x', dashed 'κn,κn'), loading and unloading;
    bottom: their difference at equal rho on loading in units of the combined SEM."""
    pmax = ctx.proto["pmax"]
    fig, axs = plt.subplots(2, 2, figsize=(12, 8.5), sharex="col", gridspec_kw={"height_ratios": [2, 1]})
    colours = ["tab:blue", "tab:red", "tab:green"]
    drawn = False
    for (a_key, b_key), c in zip(PAIRS, colours):
        for key, ls in ((a_key, "-"), (b_key, "--")):
            p = find(procs, key)
            if p is None:
                continue
            drawn = True
            for j, q in enumerate(("tau", "p")):
                for stage in ("load", "unload"):
                    s = branch(p.avg, pmax, stage)
                    rho, v, e = p.avg["density"][s], p.avg[q][s], p.avg[q + "_sem"][s]
                    axs[0, j].plot(rho, v, color=c, ls=ls, lw=1.2, label=p.label if stage == "load" else None)
                    axs[0, j].fill_between(rho, v - e, v + e, color=c, alpha=0.15, lw=0)
        a, b = find(procs, a_key), find(procs, b_key)
        if a is not None and b is not None:
            for j, q in enumerate(("tau", "p")):
                d = pair_points(a, b, q, pmax, "load")
                if d is not None:
                    axs[1, j].plot(d["rho"], d["diff"] / d["sem"], color=c, lw=1,
                                   label=f"'{a.label}' − '{b.label}'")
    for j, (q, unit) in enumerate((("τ", "GPa"), ("p", "GPa"))):
        axs[0, j].set_ylabel(f"{q} [{unit}]")
        axs[0, j].set_title(f"{q}(ρ), loading and unloading, bands ±1 SEM (paper Fig. 2)", fontsize=9)
        axs[0, j].grid(alpha=0.3)
        axs[1, j].axhline(2, color="k", ls=":", lw=1)
        axs[1, j].axhline(-2, color="k", ls=":", lw=1)
        axs[1, j].set_ylabel(f"Δ{q} / combined SEM (loading)")
        axs[1, j].set_xlabel("density ρ (solid fraction)")
        axs[1, j].grid(alpha=0.3)
        if drawn:
            axs[0, j].legend(fontsize=8)
            if axs[1, j].lines[2:]:
                axs[1, j].legend(fontsize=7)
    if not drawn:
        axs[0, 0].text(0.5, 0.5, "no process of the Eq. (8) pairs in the data set", ha="center",
                       transform=axs[0, 0].transAxes)
    else:  # below p_z ~ 0.05 GPa both invariants are ~0: show the part where the pairs can differ
        lo = min(p.avg["density"][np.argmax(p.avg["p_z"] >= PAIR_MIN_PZ)] for pair in PAIRS for k in pair
                 for p in [find(procs, k)] if p is not None and (p.avg["p_z"] >= PAIR_MIN_PZ).any())
        hi = max(np.nanmax(p.avg["density"]) for pair in PAIRS for k in pair for p in [find(procs, k)] if p)
        for j in range(2):
            axs[0, j].set_xlim(lo - 0.01, hi + 0.005)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ================================================ document ==============================================

def settings_table(ctx, procs):
    pr = ctx.proto
    rows = [("particles N", pr["particles"], 4000),
            ("initial density ρ0", f"{pr['density0']:g}", "0.24"),
            ("strain step Δε_zz (magnitude)", f"{pr['strain-step']:g}", "0.0005"),
            ("equilibrium tolerance (force)", f"{pr['force-tolerance']:g}", "1e-4 (this project's reading)"),
            ("p_max [GPa]", f"{pr['pmax']:g}", "5"),
            ("strong-bond unloading", pr["bond-unloading"] or "not set (dem run default)", "not specified"),
            ("realizations per process", ", ".join(f"{p.label}: {p.realizations}" for _, p in ordered(procs)),
             "6–10")]
    out = ["| setting | this data set | paper |", "|---|---|---|"]
    assumed = "" if pr["known"] else " (assumed: the data set has no README.md with its campaign file)"
    out += [f"| {a} | {b}{assumed if i < 6 else ''} | {c} |" for i, (a, b, c) in enumerate(rows)]
    return "\n".join(out)


def write_doc(path, figdir, table, ctx, procs, info, args, model_path):
    """The markdown document: provenance first, then settings, figures, the table and the causes."""
    rel = os.path.relpath(figdir, os.path.dirname(os.path.abspath(path)) or ".")
    cmd = "python3 scripts/dem_validation.py " + " ".join(shlex.quote(a) for a in args)
    own_avg = [p.label for p in procs.values() if p.avg_source == "this script"]
    lines = [f"# {ctx.title}", "",
             "Generated by `scripts/dem_validation.py`; **do not edit by hand**. Regenerate with", "",
             "```", cmd, "```", "",
             f"- Data: `{args_value(args, '--data')}` — " + (info["written"] or "no README.md in the data set"),
             f"- Campaign command: `{info['command']}`" if info["command"] else "- Campaign command: unknown",
             f"- Calibration numbers from: `{model_path}`, fitted to `{ctx.model_data}`" +
             ("" if same_dir(ctx.model_data, args_value(args, "--data")) else
              " (**not this data set**: its rows describe that data, not the curves above)") if model_path else
             "- Calibration numbers: not given (`--model`): those rows say 'see calibration'",
             "- Averaged curves: " + ("the campaign's `<process>.csv`" if not own_avg else
                                      "averaged by this script from `runs/` (the campaign has not averaged them "
                                      "yet) for " + ", ".join(own_avg)),
             "- The paper's numbers are written in the script with the section/equation/figure they come from "
             "(column 'paper source' of `validation_table.csv`); most are printed in its text with 2–3 digits, "
             "and their own error is only stated once (about 0.3 % in ρ).", "",
             "## Settings", "", settings_table(ctx, procs), ""]
    if ctx.comments:
        lines += ["The campaign file says about its protocol (`subsection dem run` comments):", ""]
        lines += ["> " + c for c in ctx.comments] + [""]
    lines += ["## Figures", "",
              f"![loading]({rel}/fig1_loading.png)", "",
              "Fig. 1 (loading): (a) p_z(ρ) of every process, the paper's five curves bold; (b) ρ at equal p_z "
              "relative to the mean of '1;1', '0.5;1', '0;1', with the paper's ±0.3 % and −1 % marks.", "",
              f"![unloading]({rel}/fig1_unloading.png)", "",
              "Fig. 1 (unloading): p_z(ρ) from p_max back to 0.", "",
              f"![pairs]({rel}/fig2_tau_pairs.png)", "",
              "Fig. 2: τ(ρ) and p(ρ) of the pairs '0;1'/'κ1,κ1', '0;0.5'/'κ2,κ2', '0;-0.2'/'κ3,κ3' of Eq. (8) "
              "(equal γ/ε, different third invariant); bottom: their difference in units of the combined SEM.", "",
              "## The paper's numbers beside ours", "",
              "Verdicts: **agrees (within 2 SEM)** where |ours − paper| ≤ 2 SEM (plus half a unit of the paper's "
              "last printed digit where stated); **close (within X %)** where it does not but the difference is "
              "≤ 5 % of the paper's value; **differs** otherwise, with the difference in units of our SEM. "
              "Calibration numbers use the bootstrap sd as their SEM. Density differences are in points "
              "(100 × solid fraction).", "",
              table.markdown(), "",
              "## How each number was computed, and candidate causes where it does not agree", ""]
    for r in table.rows:
        if r["how computed; candidate cause"] and r["verdict"] not in ("n/a", "see calibration"):
            lines.append(f"- **{r['quantity']}** ({r['verdict']}; paper: {r['paper source']}): "
                         f"{r['how computed; candidate cause']}")
    lines += ["", "## Not computed here", ""]
    na = [r for r in table.rows if r["verdict"] in ("n/a", "see calibration")]
    lines += ([f"- {r['quantity']}: {r['ours']}; {r['how computed; candidate cause']}" for r in na] if na
              else ["- nothing: every row has a value."])
    n_min = min(p.realizations for p in procs.values())
    sem_unc = f"±{100 / math.sqrt(2 * (n_min - 1)):.0f} %" if n_min > 1 else "undefined"
    lines += ["", "General caveats: " + ctx.size_text() + f"; the SEM of {n_min} realizations is itself uncertain "
              f"by {sem_unc} (relative), so '2 SEM' verdicts near the boundary are soft; " + ctx.bond_text() + ".",
              ""]
    with open(path, "w") as f:
        f.write("\n".join(lines))


def alternative_rows(base, alternatives, pmax):
    """Δρ_u and ρ(p_max) of "1;1" and "0;0" in the main data set and in each alternative one (runs made
    to test a candidate explanation, e.g. the other strong-bond reading), as markdown table rows."""
    rows = []
    for label, procs in [base] + alternatives:
        cells = [label]
        for key in ((1.0, 1.0), (0.0, 0.0)):
            p = find(procs, key)
            if p is None:
                cells += ["n/a", "n/a"]
                continue
            m, e, _ = drho_u(p, pmax)
            r, er, _ = scalar(p, "pmax", "density", pmax)
            cells += [f"{m:.2f} ± {e:.2f} ({p.realizations})", f"{r:.4f} ± {er:.4f}"]
        rows.append("| " + " | ".join(cells) + " |")
    return rows


def write_alternatives(path, base, alternatives, pmax):
    """Appends the section on candidate explanations tested with runs to the document."""
    lines = ["", "## Candidate explanations tested with runs", "",
             "The same campaign protocol with one model reading changed, on '1;1' and '0;0' (realizations in "
             "brackets); Δρ_u in density points, mean ± SEM over realizations:", "",
             "| data set | Δρ_u '1;1' | ρ(p_max) '1;1' | Δρ_u '0;0' | ρ(p_max) '0;0' |", "|---|---|---|---|---|",
             f"| paper | {PAPER['drho_u_11'][0]:g} | – | {PAPER['drho_u_00'][0]:g} | – |"]
    lines += alternative_rows(base, alternatives, pmax) + [""]
    with open(path, "a") as f:
        f.write("\n".join(lines) + "\n")


def same_dir(a, b):
    """Whether two data directory names point at the same folder (the model file stores a relative path)."""
    if not a or not b:
        return False
    return os.path.normpath(os.path.abspath(a)) == os.path.normpath(os.path.abspath(b)) or \
        os.path.normpath(a).rstrip("/").endswith(os.path.normpath(b).rstrip("/"))


def args_value(args, name):
    return args[args.index(name) + 1] if name in args else "?"


# ================================================== main ================================================

def build_table(procs, ctx, model):
    t = Table()
    add_loading_rows(t, procs, ctx)
    add_state_rows(t, procs, ctx)
    add_pair_rows(t, procs, ctx)
    add_unloading_rows(t, procs, ctx)
    add_low_pressure_row(t, procs, ctx)
    add_calibration_rows(t, model, ctx)
    return t


def parse_args(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True, help="campaign output directory (nanopress dem campaign)")
    ap.add_argument("--figures", required=True, help="folder for the PNGs and validation_table.csv")
    ap.add_argument("--doc", help="markdown document to write (figures referenced relative to it)")
    ap.add_argument("--model", help="calibrated model file (nanopress calibrate) for the calibration rows")
    ap.add_argument("--alternative", action="append", default=[], metavar="DIR=LABEL",
                    help="a data set run with one reading changed (e.g. data/dem_bond_to_zero='to-zero bonds'); "
                         "its Δρ_u and ρ(p_max) go beside the main data set's in the document")
    ap.add_argument("--label", default="this campaign", help="name of the main data set in that comparison")
    ap.add_argument("--title", default="DEM validation against the paper",
                    help="title of the document")
    return ap.parse_args(argv)


def main(argv):
    args = parse_args(argv)
    if not os.path.isdir(args.data):
        sys.exit(f"--data {args.data}: not a directory (expected a `nanopress dem campaign` output directory)")
    info = read_readme(args.data)
    top, run_opts, comments = campaign_settings(info["campaign_file"])
    proto = protocol(run_opts, top)
    procs = discover(args.data, proto)
    if not procs:
        sys.exit(f"no process found in {args.data} (neither <tag>.csv nor runs/<tag>_seed<k>.csv.gz)")
    model = json.load(open(args.model)) if args.model else None
    ctx = Context(proto, procs, comments, args.title, model)
    os.makedirs(args.figures, exist_ok=True)
    table = build_table(procs, ctx, model)
    table.write_csv(os.path.join(args.figures, "validation_table.csv"))
    fig1_loading(procs, ctx, os.path.join(args.figures, "fig1_loading.png"))
    fig1_unloading(procs, ctx, os.path.join(args.figures, "fig1_unloading.png"))
    fig2_pairs(procs, ctx, os.path.join(args.figures, "fig2_tau_pairs.png"))
    if args.doc:
        os.makedirs(os.path.dirname(os.path.abspath(args.doc)), exist_ok=True)
        write_doc(args.doc, args.figures, table, ctx, procs, info, argv, args.model)
        if args.alternative:
            alternatives = []
            for item in args.alternative:
                directory, _, label = item.partition("=")
                a_info = read_readme(directory)
                a_top, a_run, _ = campaign_settings(a_info["campaign_file"])
                alternatives.append((label or directory, discover(directory, protocol(a_run, a_top))))
            write_alternatives(args.doc, (args.label, procs), alternatives, proto["pmax"])
    for r in table.rows:
        print(f"{r['quantity'][:70]:70s} | {r['paper value']:>14s} | {r['ours']:>22s} | {r['our error']:>6s} | "
              f"{r['verdict']}")


if __name__ == "__main__":
    main(sys.argv[1:])
