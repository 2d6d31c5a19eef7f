#!/usr/bin/env python3
"""The report stage of `nanopress pipeline`: one self-contained page from a pipeline output directory.

    python3 scripts/pipeline_report.py OUT        # writes OUT/report/index.html, OUT/report/report.md,
                                                  # OUT/report/figures/<figure id>.png

OUT is what `nanopress pipeline` writes: pipeline.json and the stage directories dem/, calibrate/,
point/ and press/<scene>/ (any of them may be missing; the report then says so). index.html opens
offline (PNGs as base64 data URIs, inline CSS, one small inline script that records in
body[data-images-loaded] / body[data-images-total] how many figures decoded, checked by
scripts/check_report_browser.py). report.md says the same in Markdown and links the copies in
figures/. Every file is written to a temporary name and moved into place with os.replace, so a
killed run leaves the previous report or the new one, never a truncated file.

Standard library only: the pipeline may run it with a python3 that has no numpy or matplotlib.
"""
import base64
import csv
import datetime
import glob
import html
import json
import math
import os
import re
import sys

# The paper's coefficients (Boltachev et al., Eqs. 12, 14, 22; data/models/paper.json), keyed as in
# provenance.confidence_intervals.values of a calibrated model file.
PAPER = {
    "k1_GPa": 10.987, "k2_GPa": 0.638, "k3": 5.744,
    "tau1.c0": 2.40, "tau1.c1": -3.62, "tau2.c0": 0.51, "tau2.c1": -0.42,
    "omega1": 0.9, "omega2": 1.0,
}
# (key, label, path in the model file); the path is tried when the interval table lacks the value.
COEFFICIENTS = [
    ("k1_GPa", "k1 [GPa], K(ρ) = k1 ρ + k2 ρ exp(k3 ρ)", ("elastic", "k1_GPa")),
    ("k2_GPa", "k2 [GPa]", ("elastic", "k2_GPa")),
    ("k3", "k3", ("elastic", "k3")),
    ("tau1.c0", "τ1 = c0 + c1 ρ_plast: c0", ("yield", "tau1", "c0")),
    ("tau1.c1", "τ1: c1", ("yield", "tau1", "c1")),
    ("tau2.c0", "τ2 = c0 + c1 ρ_plast: c0", ("yield", "tau2", "c0")),
    ("tau2.c1", "τ2: c1", ("yield", "tau2", "c1")),
    ("omega1", "ω1, ω = ω1 − ω2 τ_p", ("flow", "omega1")),
    ("omega2", "ω2", ("flow", "omega2")),
]
# Captions of the figures scripts/calibration_figures.py writes; unknown files get their name.
CALIBRATION_CAPTIONS = {
    "fig3_bulk_modulus": "Compression modulus K(ρ) from the elastic probe (Eq. 9) with the fitted Eq. (12) and the paper's law (paper Fig. 3).",
    "fig4_poisson": "Poisson's ratio by Eq. (11) against density, per process (paper Fig. 4).",
    "fig5_elastic_density": "Elastic part of the density increment, Eq. (13) (paper Fig. 5).",
    "fig6_rho_plast": "Density and its plastic part; ρ∞ from ρ_plast = ρ∞ − k_ρ/√p_max (paper Fig. 6).",
    "fig7_yield_surface": "Yield iso-lines of Eq. (14) at the ρ_plast levels with the DEM points and their bootstrap intervals (paper Fig. 7).",
    "fig8_coaxiality": "Coaxiality check of the plastic strain increment and the stress (paper Fig. 8).",
    "fig9_flow_directions": "Yield-surface normal ∇Φ and plastic flow direction (e^p, γ^p) at one ρ_plast level (paper Fig. 9).",
    "fig10_omega": "Flow-rule weight ω by Eq. (21) against τ_p, with the fitted ω = ω1 − ω2 τ_p (paper Fig. 10).",
    "fig_pa_table": "The p_a(ρ_plast) table of the model file, from the 1:1 compaction curve.",
}
# Captions of the figures scripts/dem_validation.py writes (its docstring); others get their file name.
DEM_CAPTIONS = {
    "fig1_loading": "DEM loading curves p_z(ρ), log p_z, per process, and ρ at equal p_z relative to the three "
                    "processes the paper finds coincident (paper Fig. 1).",
    "fig1_unloading": "DEM unloading curves p_z(ρ) per process (paper Fig. 1).",
    "fig2_tau_pairs": "τ(ρ) and p(ρ) of the three process pairs of Eq. (8), and their differences in units of the "
                      "combined standard error (paper Fig. 2).",
}
POINT_QUANTITIES = ("p_z", "p_x", "p_y", "p", "tau")
PZ_LEVELS = (0.01, 0.1, 0.5, 1.0, 2.0, 3.0, 4.0, 5.0)  # as cli/point.cpp prints them
STAGES = ("dem", "calibrate", "point", "press")


# ----------------------------------------------------------------------------------------------
# Small readers: every input is optional and may be malformed, so they return None (and the
# report notes the problem) instead of raising.

def read_json(path):
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def read_text(path):
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            return f.read()
    except OSError:
        return None


def read_csv(path):
    """(header, rows as dicts) or None; keys are stripped so ' ours' and 'ours' match."""
    try:
        with open(path, newline="", encoding="utf-8", errors="replace") as f:
            reader = csv.reader(f)
            header = [h.strip() for h in next(reader, [])]
            rows = [dict(zip(header, (c.strip() for c in r))) for r in reader if any(c.strip() for c in r)]
        return (header, rows) if header else None
    except OSError:
        return None


def dig(obj, *keys):
    """obj[k0][k1]...; None where any level is missing."""
    for k in keys:
        if not isinstance(obj, dict) or k not in obj:
            return None
        obj = obj[k]
    return obj


def num(v):
    """A float, or None for missing, empty, non-numeric or non-finite values."""
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def fmt(v, digits=4):
    """Numbers to `digits` significant figures; anything else as text; missing as an en dash."""
    if v is None or v == "":
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, float)):
        if isinstance(v, float) and not math.isfinite(v):
            return "–"
        return f"{v:.{digits}g}" if isinstance(v, float) else str(v)
    return str(v)


def fmt_interval(iv):
    if isinstance(iv, (list, tuple)) and len(iv) == 2 and all(num(x) is not None for x in iv):
        return f"[{fmt(float(iv[0]))}, {fmt(float(iv[1]))}]"
    return "–"


def humanize(stem):
    """'fig_pressure_density' -> 'Fig pressure density': a caption for files nobody described."""
    text = re.sub(r"[_\-]+", " ", stem).strip()
    return text[:1].upper() + text[1:] if text else stem


def slug(text):
    return re.sub(r"[^A-Za-z0-9_-]+", "-", text).strip("-") or "x"


# ----------------------------------------------------------------------------------------------
# The report as a list of blocks, rendered twice (HTML and Markdown) so the two never disagree.

class Link:
    def __init__(self, text, anchor):
        self.text, self.anchor = text, anchor


class Report:
    def __init__(self):
        self.blocks = []
        self.figures = []      # (id, source path, caption, number)
        self.errors = []       # rows of the "Every error figure" table
        self._ids = set()

    def unique_id(self, base):
        base, n, i = slug(base), slug(base), 2
        while n in self._ids:
            n, i = f"{base}-{i}", i + 1
        self._ids.add(n)
        return n

    def heading(self, level, text, anchor):
        self.blocks.append(("h", level, text, self.unique_id(anchor)))

    def para(self, text):
        self.blocks.append(("p", text))

    def note(self, text):
        self.blocks.append(("note", text))

    def table(self, header, rows, caption=None):
        if rows:
            self.blocks.append(("table", header, rows, caption))

    def pre(self, summary, text, md_link=None):
        """Collapsible verbatim text; with md_link, report.md links that file instead of copying it."""
        self.blocks.append(("pre", summary, text, md_link))

    def figure(self, src, fig_id, caption):
        fid = self.unique_id("fig-" + fig_id)
        number = len(self.figures) + 1
        self.figures.append((fid, src, caption, number))
        self.blocks.append(("fig", fid, src, caption, number))

    def error(self, section, anchor, quantity, value, reference="–", verdict="–"):
        self.errors.append([Link(section, anchor), quantity, value, reference, verdict])


# ----------------------------------------------------------------------------------------------
# Sections. Each takes the report and OUT, adds blocks, and says so when its stage left nothing.

def stage_directory(out, name, report, title):
    """The stage directory, or None after a note that the stage produced nothing."""
    d = os.path.join(out, name)
    if os.path.isdir(d):
        return d
    report.note(f"No {title} results: {name}/ is missing from OUT (the stage was switched off or did not run).")
    return None


def flatten(prefix, value, into):
    """Nested settings as dotted keys, so free-form JSON still fits a two-column table."""
    if isinstance(value, dict):
        for k, v in value.items():
            flatten(f"{prefix}.{k}" if prefix else str(k), v, into)
    elif isinstance(value, list):
        into.append((prefix, ", ".join(json.dumps(v) if isinstance(v, (dict, list)) else str(v) for v in value)))
    else:
        into.append((prefix, "–" if value is None else str(value)))


def section_run(report, out):
    report.heading(2, "Run", "run")
    pj = read_json(os.path.join(out, "pipeline.json"))
    if not isinstance(pj, dict):
        report.note("pipeline.json is missing or not valid JSON: version, command and stage times are unknown.")
        pj = {}
    generated = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC")
    rows = [["version", fmt(pj.get("version"))], ["command", fmt(pj.get("command"))]]
    for key in ("written", "date", "started", "finished", "pipeline_file", "code_hash", "host"):
        if key in pj:
            rows.append([key, fmt(pj[key])])
    rows += [["report generated", generated], ["output directory", os.path.abspath(out)]]
    report.table(["", ""], rows)
    settings = []
    flatten("", pj.get("settings") or {}, settings)
    if settings:
        report.table(["setting", "value"], [list(s) for s in settings], "Settings of the run.")
    stages = [s for s in pj.get("stages") or [] if isinstance(s, dict)]
    # scenes are stages of their own ("press/<scene>"): a top-level directory counts as listed
    listed = {str(s.get("name")).split("/")[0] for s in stages}
    rows = []
    for s in stages:
        name = str(s.get("name", "?"))
        present = "this report" if name == "report" else ("yes" if os.path.isdir(os.path.join(out, name)) else "no")
        rows.append([name, fmt(s.get("status")), fmt(num(s.get("seconds"))), fmt(s.get("hash")), present])
    # stage directories pipeline.json does not list (or no pipeline.json at all)
    for name in STAGES:
        if name not in listed:
            rows.append([name, "not in pipeline.json", "–", "–",
                         "yes" if os.path.isdir(os.path.join(out, name)) else "no"])
    report.table(["stage", "status", "seconds", "hash", "directory present"], rows,
                 "Stages: 'skipped' is what pipeline.json records for a stage it did not run this time.")


# Names the columns of dem/validation_table.csv go by (scripts/dem_validation.py writes the longer ones).
VALIDATION_ALIASES = {
    "quantity": ("quantity",), "paper": ("paper", "paper value"), "ours": ("ours", "our value"),
    "error": ("error", "our error"), "verdict": ("verdict",), "unit": ("unit",),
}


def validation_columns(header):
    """Map the wanted columns of validation_table.csv to the header's own names (any case): a known
    alias first, else a column that contains the word (not 'paper source', 'difference [SEM]')."""
    lower = {h.lower(): h for h in header}
    found = {}
    for key, aliases in VALIDATION_ALIASES.items():
        name = next((lower[a] for a in aliases if a in lower), None)
        if name is None:
            name = next((h for h in header if key in h.lower()
                         and not any(w in h.lower() for w in ("source", "sem", "cause"))), None)
        found[key] = name
    return found


def section_dem(report, out):
    report.heading(2, "From particles", "dem")
    d = stage_directory(out, "dem", report, "DEM")
    if d is None:
        return
    summary = read_json(os.path.join(d, "summary.json"))
    if isinstance(summary, dict):
        if summary.get("data_directory"):
            report.para(f"DEM data: {summary['data_directory']}")
        procs = summary.get("processes") or {}
        if isinstance(procs, dict) and procs:
            rows = [[p, fmt(dig(v, "realizations") if isinstance(v, dict) else v)] for p, v in procs.items()]
            report.table(["process", "realizations"], rows, "DEM processes (strain path kx:ky) and their realizations.")
        curves = summary.get("averaged_curves")
        if isinstance(curves, list) and curves:
            report.para(f"Averaged curves ({len(curves)}): " + ", ".join(str(c) for c in curves))
        if summary.get("data_readme"):
            report.para(f"Campaign README: {summary['data_readme']}")
    else:
        report.note("dem/summary.json is missing or not valid JSON.")
    table = read_csv(os.path.join(d, "validation_table.csv"))
    if table:
        header, rows = table
        report.table(header, [[r.get(h, "") for h in header] for r in rows],
                     "DEM validation against the paper (dem/validation_table.csv).")
        cols = validation_columns(header)
        def get(r, key):
            return r.get(cols[key], "") if cols[key] else ""
        for r in rows:
            unit = f" {get(r, 'unit')}" if get(r, "unit") else ""
            ours = f"ours {get(r, 'ours')}{unit}" if get(r, "ours") else ""
            error = f", error {get(r, 'error')}" if get(r, "error") not in ("", "–") else ""
            report.error("DEM validation", "dem", get(r, "quantity") or r.get(header[0], ""), (ours + error) or "–",
                         f"paper {get(r, 'paper')}{unit}" if get(r, "paper") else "–", get(r, "verdict") or "–")
    else:
        report.note("No dem/validation_table.csv.")
    pngs = sorted(glob.glob(os.path.join(d, "**", "*.png"), recursive=True), key=figure_order)
    if not pngs:
        report.note("No DEM figures (*.png) in dem/.")
    for p in pngs:
        rel = os.path.relpath(p, d)
        stem = os.path.splitext(os.path.basename(p))[0]
        report.figure(p, "dem-" + os.path.splitext(rel)[0], DEM_CAPTIONS.get(stem, f"DEM: {humanize(stem)} ({rel})."))


def coefficient_rows(model, report):
    """Coefficient table rows ours / interval / paper / paper inside, plus error-summary rows."""
    values = dig(model, "provenance", "confidence_intervals", "values") or {}
    rows = []
    for key, label, path in COEFFICIENTS:
        entry = values.get(key) if isinstance(values.get(key), dict) else {}
        ours = num(entry.get("value"))
        if ours is None:
            ours = num(dig(model, *path))
        iv = entry.get("interval")
        paper = PAPER[key]
        inside = None
        if isinstance(iv, list) and len(iv) == 2 and num(iv[0]) is not None and num(iv[1]) is not None:
            inside = min(iv) <= paper <= max(iv)
        rows.append([label, fmt(ours), fmt_interval(iv), fmt(paper, 5), fmt(inside)])
        if ours is not None:
            rel = (ours - paper) / abs(paper) if paper else None
            report.error("Calibration: coefficients", "calibration", f"{key}: ours − paper (relative)",
                         fmt(rel, 3), f"paper {fmt(paper, 5)}", "paper inside 95 % interval" if inside else
                         ("paper outside interval" if inside is False else "no interval"))
    return rows


def section_calibration(report, out):
    report.heading(2, "Calibration", "calibration")
    d = stage_directory(out, "calibrate", report, "calibration")
    if d is None:
        return
    model = read_json(os.path.join(d, "model.json"))
    if not isinstance(model, dict):
        report.note("calibrate/model.json is missing or not valid JSON.")
        model = {}
    elif not model.get("elastic") and not model.get("yield") and not model.get("flow"):
        report.note("calibrate/model.json holds no elastic, yield or flow coefficients.")
    if model:
        ci = dig(model, "provenance", "confidence_intervals") or {}
        report.para(f"Calibrated from {fmt(dig(model, 'provenance', 'data_directory'))}. Intervals: "
                    f"{fmt(ci.get('level_percent'))} % {fmt(ci.get('method'))}; "
                    f"{fmt(ci.get('replicates_succeeded'))} of {fmt(ci.get('replicates_requested'))} replicates succeeded.")
        report.table(["coefficient", "ours", "95 % interval", "paper", "paper inside interval"],
                     coefficient_rows(model, report),
                     "Calibrated coefficients beside the paper's (K: Eq. 12; τ1, τ2: Eq. 14 laws in ρ_plast; ω: Eq. 22).")
        rng = dig(model, "yield", "rho_plast_range")
        if isinstance(rng, list) and len(rng) == 2:
            report.para(f"Yield laws valid for ρ_plast in [{fmt(num(rng[0]))}, {fmt(num(rng[1]))}] (held at the ends outside).")
        res = dig(model, "provenance", "fit_residuals") or {}
        for key, label in (("elastic_K_rms_GPa", "K(ρ) fit RMS [GPa]"), ("tau1_law_rms", "τ1 law RMS"),
                           ("tau2_law_rms", "τ2 law RMS"), ("omega_law_rms", "ω law RMS")):
            if num(res.get(key)) is not None:
                report.error("Calibration: fit residuals", "calibration", label, fmt(num(res[key])))
        warnings = dig(model, "provenance", "warnings")
        if isinstance(warnings, list) and warnings:
            report.pre(f"{len(warnings)} calibration warning(s)", "\n".join(str(w) for w in warnings))
    levels = read_csv(os.path.join(d, "figures", "tables", "levels.csv"))
    if levels:
        header, rows = levels
        keep = [h for h in ("rho_plast", "p_a", "tau1", "tau1_lo", "tau1_hi", "tau2", "tau2_lo", "tau2_hi", "points", "rms")
                if h in header] or header
        report.table(keep, [[fmt(num(r.get(h))) if num(r.get(h)) is not None else r.get(h, "") for h in keep] for r in rows],
                     "Eq. (14) fitted per ρ_plast level (calibrate/figures/tables/levels.csv; _lo/_hi: bootstrap interval).")
    figs = sorted(glob.glob(os.path.join(d, "figures", "*.png")), key=figure_order)
    if not figs:
        report.note("No calibration figures in calibrate/figures/ (scripts/calibration_figures.py not run?).")
    for p in figs:
        stem = os.path.splitext(os.path.basename(p))[0]
        report.figure(p, "calibration-" + stem, CALIBRATION_CAPTIONS.get(stem, humanize(stem) + "."))
    md = read_text(os.path.join(d, "calibration.md"))
    if md:
        # HTML embeds it (self-contained); report.md links it, since its figure links are relative to calibrate/
        report.pre("The full calibration report (calibrate/calibration.md)", md, "../calibrate/calibration.md")
    else:
        report.note("No calibrate/calibration.md.")


def figure_order(path):
    """fig3 < fig4 < ... < fig10 < other names (plain sorting puts fig10 before fig3)."""
    stem = os.path.splitext(os.path.basename(path))[0]
    m = re.match(r"fig(\d+)", stem)
    return (0, int(m.group(1)), stem) if m else (1, 0, stem)


# ----------------------------------------------------------------------------------------------
# Material point: the error table of cli/point.cpp's stdout, or the same numbers from the CSV.

ERROR_LINE = re.compile(r"^\s*(load|unload)\s+(\S+)\s+(\d+)\s+(\S+)\s+(\S+)\s+(.*)$")
DENSITY_LINE = re.compile(r"loading density at equal p_z: rms\s+(\S+), max\s+(\S+)")
PZ_LINE = re.compile(r"p_z\s*=\s*(\S+)\s*GPa: rho_model - rho_DEM = (\S+)")
UNLOADED_LINE = re.compile(r"unloaded density: DEM\s+(\S+), model\s+(\S+)")


def parse_point_text(text):
    """The comparison part of `nanopress point --compare` stdout; None without an error table."""
    out = {"errors": [], "density": None, "at_pz": [], "unloaded": None, "header": []}
    in_table = False
    for line in text.splitlines():
        if line.startswith(("$ ", "nanopress point:", "done:")):  # "$ ...": the command, as run_logged logs it
            out["header"].append(line.strip())
        if line.strip().startswith("phase") and "rms" in line:
            in_table = True
            continue
        m = ERROR_LINE.match(line) if in_table else None
        if m:
            out["errors"].append({"phase": m.group(1), "qty": m.group(2), "points": int(m.group(3)),
                                  "rms": num(m.group(4)), "max": num(m.group(5)), "sem": m.group(6).strip()})
            continue
        in_table = in_table and bool(m)
        if (m := DENSITY_LINE.search(line)):
            out["density"] = (num(m.group(1)), num(m.group(2)))
        elif (m := PZ_LINE.search(line)):
            out["at_pz"].append((num(m.group(1)), num(m.group(2))))
        elif (m := UNLOADED_LINE.search(line)):
            out["unloaded"] = (num(m.group(1)), num(m.group(2)))
    return out if out["errors"] or out["density"] else None


def interp(xy, x):
    """Linear interpolation on points sorted by x; None outside (as curve_compare.cpp)."""
    if len(xy) < 2 or x < xy[0][0] or x > xy[-1][0]:
        return None
    lo, hi = 0, len(xy) - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if xy[mid][0] < x:
            lo = mid
        else:
            hi = mid
    (x0, y0), (x1, y1) = xy[lo], xy[hi]
    return y1 if x1 == x0 else y0 + (y1 - y0) * (x - x0) / (x1 - x0)


def compare_point_csv(rows):
    """The numbers of constitutive/src/curve_compare.cpp from the <tag>.csv table (source, phase,
    density, p_x, p_y, p_z, p, tau): used when <tag>.txt is missing or has no table. The CSV
    carries no _sem columns, so 'within 2 SEM' is not available here."""
    def pick(src, phase):
        return [r for r in rows if r.get("source") == src and r.get("phase") == phase]
    result = {"errors": [], "density": None, "at_pz": [], "unloaded": None, "header": []}
    for phase in ("load", "unload"):
        dem, model = pick("dem", phase), pick("model", phase)
        for q in POINT_QUANTITIES:
            xy = sorted((num(r.get("density")), num(r.get(q))) for r in model
                        if num(r.get("density")) is not None and num(r.get(q)) is not None)
            errs = []
            for r in dem:
                rho, v = num(r.get("density")), num(r.get(q))
                mv = interp(xy, rho) if rho is not None and v is not None else None
                if mv is not None:
                    errs.append(mv - v)
            if errs:
                result["errors"].append({"phase": phase, "qty": q, "points": len(errs),
                                         "rms": math.sqrt(sum(e * e for e in errs) / len(errs)),
                                         "max": max(abs(e) for e in errs), "sem": "n/a (from CSV)"})
    # density at equal p_z on loading: model rho(p_z) on its increasing-p_z points
    rho_of_pz = []
    for r in pick("model", "load"):
        pz, rho = num(r.get("p_z")), num(r.get("density"))
        if pz is not None and rho is not None and (not rho_of_pz or pz > rho_of_pz[-1][0]):
            rho_of_pz.append((pz, rho))
    dem_load = [(num(r.get("p_z")), num(r.get("density"))) for r in pick("dem", "load")]
    dem_load = [(pz, rho) for pz, rho in dem_load if pz is not None and rho is not None]
    errs = [interp(rho_of_pz, pz) - rho for pz, rho in dem_load if pz >= 1e-3 and interp(rho_of_pz, pz) is not None]
    if errs:
        result["density"] = (math.sqrt(sum(e * e for e in errs) / len(errs)), max(abs(e) for e in errs))
    for target in PZ_LEVELS:
        dem_rho = None
        for (p0, r0), (p1, r1) in zip(dem_load, dem_load[1:]):
            if p0 < target <= p1:
                dem_rho = r0 + (r1 - r0) * (target - p0) / (p1 - p0)
                break
        m = interp(rho_of_pz, target)
        if dem_rho is not None and m is not None:
            result["at_pz"].append((target, m - dem_rho))
    dem_all = [r for r in rows if r.get("source") == "dem"]
    model_all = [r for r in rows if r.get("source") == "model"]
    if dem_all and model_all:
        result["unloaded"] = (num(dem_all[-1].get("density")), num(model_all[-1].get("density")))
    return result if result["errors"] else None


def point_tags(d):
    """Tags of the comparisons: every <tag>.png/.csv/.txt, without the plot helper."""
    tags = set()
    for p in glob.glob(os.path.join(d, "*")):
        stem, ext = os.path.splitext(os.path.basename(p))
        # log.txt is the pipeline's stage log, <tag>_plot.py the plot helper of `point --compare`
        if ext in (".png", ".csv", ".txt") and not stem.endswith("_plot") and stem != "log":
            tags.add(stem)
    return sorted(tags)


def section_point(report, out):
    report.heading(2, "Material point vs DEM", "point")
    d = stage_directory(out, "point", report, "material-point")
    if d is None:
        return
    tags = point_tags(d)
    if not tags:
        report.note("point/ holds no comparison (<tag>.png, .csv or .txt).")
    for tag in tags:
        report.heading(3, f"Comparison {tag}", f"point-{tag}")
        text = read_text(os.path.join(d, tag + ".txt"))
        data, source = (parse_point_text(text), f"{tag}.txt") if text else (None, None)
        if data is None:
            table = read_csv(os.path.join(d, tag + ".csv"))
            data, source = (compare_point_csv(table[1]), f"{tag}.csv (recomputed)") if table else (None, None)
        if data is None:
            # a failed run: show what it printed, which usually says why
            report.note(f"No error table for {tag}." + (" Output of the command:" if text else " (no .txt, no usable .csv)"))
            report.error(f"Point {tag}", f"point-{tag}", "comparison", "none", "–", "failed: no error table")
            if text:
                report.pre(f"{tag}.txt", text.strip())
        else:
            point_tables(report, tag, data, source)
        png = os.path.join(d, tag + ".png")
        if os.path.isfile(png):
            report.figure(png, "point-" + tag, f"Material point driver (lines) against the averaged DEM curve (points), "
                                              f"{tag}: p_z, lateral stresses p_x, p_y and τ against density.")
        else:
            report.note(f"No figure {tag}.png.")


def point_tables(report, tag, data, source):
    if data["header"]:
        report.para("; ".join(data["header"]))
    rows = [[e["phase"], e["qty"], e["points"], fmt(e["rms"]), fmt(e["max"]), e["sem"]] for e in data["errors"]]
    report.table(["phase", "quantity", "points", "rms [GPa]", "max [GPa]", "within 2 SEM"], rows,
                 f"Model − DEM at equal density ({source}). \"Exact mean\": the share a curve equal to the DEM's "
                 "mean over infinitely many realizations would meet in expectation (the SEM is that of the few "
                 "realizations averaged: Student's t).")
    for e in data["errors"]:
        if e["qty"] == "p_z":
            # "76 % (exact mean: 90 %)": the share, and what the DEM's exact mean would meet
            m = re.match(r"([0-9.]+ %)(?: \(exact mean: ([0-9.]+ %)\))?", e["sem"])
            share = "–"
            if m:
                share = m.group(1) + " within 2 SEM"
                if m.group(2):
                    share += f" (the DEM's exact mean would meet {m.group(2)})"
            report.error(f"Point {tag}", f"point-{tag}", f"p_z {e['phase']}: rms / max [GPa]",
                         f"{fmt(e['rms'])} / {fmt(e['max'])}", "–", share)
    rows = []
    if data["density"]:
        rows.append(["loading, rms / max over the curve", f"{fmt(data['density'][0])} / {fmt(data['density'][1])}"])
        report.error(f"Point {tag}", f"point-{tag}", "density at equal p_z (load): rms / max",
                     f"{fmt(data['density'][0])} / {fmt(data['density'][1])}", "paper: within 0.003 (0.3 %)")
    rows += [[f"p_z = {fmt(pz)} GPa", f"{d:+.4f}"] for pz, d in data["at_pz"] if d is not None]
    if data["unloaded"]:
        dem, model = data["unloaded"]
        rows.append(["unloaded density: DEM / model", f"{fmt(dem)} / {fmt(model)}"])
    report.table(["density error ρ_model − ρ_DEM at equal p_z", "value"], rows)


# ----------------------------------------------------------------------------------------------
# Pressed parts: the per-increment CSV of `nanopress press` (docs/fem.md "Outputs").

def columns(rows):
    return {k: [num(r.get(k)) for r in rows] for k in rows[0]} if rows else {}


def press_pressure_key(c):
    """The load measure plot_press.py plots: punch pressure for a die, else the applied pressure."""
    def nonzero(k):
        return any(v for v in c.get(k, []) if v is not None)
    if nonzero("top_force") and "punch_pressure" in c:
        return "punch_pressure", "max top punch pressure [GPa]"
    if nonzero("applied_pressure"):
        return "applied_pressure", "max applied pressure [GPa]"
    return ("p_z", "max p_z [GPa]") if "p_z" in c else (None, None)


def relative_change(a, b):
    return None if a is None or b is None or a == 0 else (b - a) / a


def press_numbers(rows):
    """Final numbers of one scene, rows of (quantity, value), and its error figures."""
    c = columns(rows)
    key, label = press_pressure_key(c)
    table, errors = [], []
    imax = None
    if key:
        vals = [v if v is not None else -math.inf for v in c[key]]
        imax = max(range(len(vals)), key=vals.__getitem__)
        table.append([label, fmt(c[key][imax])])
    last = len(rows) - 1

    def at(k, i):
        return c[k][i] if k in c and i is not None else None
    if imax is not None:
        table.append(["mean density at maximum load", fmt(at("density", imax))])
        table.append(["min / max density at maximum load", f"{fmt(at('min_density', imax))} / {fmt(at('max_density', imax))}"])
    table.append(["final mean density", fmt(at("density", last))])
    table.append(["final min / max density", f"{fmt(at('min_density', last))} / {fmt(at('max_density', last))}"])
    # springback: from maximum load to the end (unloaded, ejected for a die), as the CLI prints it
    for k, name in (("height", "height"), ("radius", "radius"), ("volume", "volume")):
        ch = relative_change(at(k, imax), at(k, last))
        if ch is not None:
            table.append([f"springback: {name} change, max load → end", f"{100 * ch:+.3f} %"])
    # pushed out of the die (Eject by = push): the bottom punch's largest force while ejecting
    ej = [i for i, r in enumerate(rows) if r.get("phase") == "eject"]
    if ej and ej[0] > 0 and imax is not None and None not in (at("bottom_displacement", last), at("radius", imax)) \
            and at("bottom_displacement", last) > (at("bottom_displacement", ej[0] - 1) or 0.0):
        force = [at("bottom_force", i) or 0.0 for i in ej]
        bore = math.pi * at("radius", imax) ** 2
        table.append(["ejection (push-out): largest bottom punch force / bore area [GPa]", fmt(max(force) / bore)])
    phases = []
    for r in rows:
        if r.get("phase") and (not phases or phases[-1] != r["phase"]):
            phases.append(r["phase"])
    table.append(["increments (phases)", f"{len(rows)} ({', '.join(phases)})"])
    for k, name in (("newton_iterations", "Newton iterations"), ("cuts", "increment cuts")):
        if k in c:
            table.append([name, fmt(int(sum(v or 0 for v in c[k])))])
    if "wall_time" in c and c["wall_time"][last] is not None:
        table.append(["wall time [s]", fmt(c["wall_time"][last], 3)])
    # mass conservation: volume-averaged density against initial mass / current volume
    if "density" in c and "geometric_density" in c:
        diffs = [abs(a - b) for a, b in zip(c["density"], c["geometric_density"]) if a is not None and b is not None]
        if diffs:
            errors.append(("max |mean density − initial mass / volume|", fmt(max(diffs), 3)))
    # die force balance: top = bottom + wall friction, relative to the largest top force
    if key == "punch_pressure" and all(k in c for k in ("top_force", "bottom_force", "wall_force_z")):
        top = max(abs(v) for v in c["top_force"] if v is not None)
        res = [abs(t - b - w) for t, b, w in zip(c["top_force"], c["bottom_force"], c["wall_force_z"])
               if None not in (t, b, w)]
        if top > 0 and res:
            errors.append(("max |top − bottom − wall friction force| / max top force", fmt(max(res) / top, 3)))
    return table, errors


def press_runs(scene_dir):
    """Base names of the curve CSVs in a scene directory (not the _wall/_field companions)."""
    names = []
    for p in sorted(glob.glob(os.path.join(scene_dir, "*.csv"))):
        stem = os.path.splitext(os.path.basename(p))[0]
        if not re.search(r"_(wall|field|maxload_field)$", stem):
            names.append(stem)
    return names


def section_press(report, out):
    report.heading(2, "Pressed parts", "press")
    d = stage_directory(out, "press", report, "pressing")
    if d is None:
        return
    scenes = sorted(p for p in glob.glob(os.path.join(d, "*")) if os.path.isdir(p))
    if not scenes:
        report.note("press/ holds no scene directory.")
    for scene_dir in scenes:
        scene = os.path.basename(scene_dir)
        report.heading(3, f"Scene {scene}", f"press-{scene}")
        runs = press_runs(scene_dir)
        if not runs:
            report.note(f"No curve CSV in press/{scene}/.")
        for name in runs:
            anchor = f"press-{scene}" if name == scene else f"press-{scene}-{name}"
            if name != scene:
                report.heading(4, name, anchor)
            table = read_csv(os.path.join(scene_dir, name + ".csv"))
            if table and table[1]:
                numbers, errors = press_numbers(table[1])
                report.table(["quantity", "value"], numbers, f"Final numbers of {scene}/{name}.csv.")
                for q, v in errors:
                    report.error(f"Press {scene}", anchor, q, v)
            else:
                report.note(f"{name}.csv is empty or unreadable.")
            for suffix, caption in (("_pressure_density", "Top punch (die) or applied (isostatic) pressure against mean density, load, unload and ejection"),
                                    ("_density_field", "Relative density field at maximum load and at the end")):
                png = os.path.join(scene_dir, name + suffix + ".png")
                if os.path.isfile(png):
                    report.figure(png, f"press-{scene}-{name}{suffix}", f"{caption} ({scene}).")
                else:
                    report.note(f"No figure {name}{suffix}.png (scripts/plot_press.py not run?).")
            png = os.path.join(scene_dir, name + "_ejection.png")
            if os.path.isfile(png):  # a die pushed out
                report.figure(png, f"press-{scene}-{name}_ejection",
                              f"Ejection pressure (bottom punch force / bore area) and radial wall force against the bottom punch's travel ({scene}).")


def section_errors(report):
    report.heading(2, "Every error figure", "errors")
    if not report.errors:
        report.note("No error figures: none of the stages left numbers to compare.")
        return
    report.para("Every error number of this report in one table; the first column links to its section.")
    report.table(["section", "quantity", "value", "reference", "verdict"], report.errors)
    report.para(f"{len(report.figures)} figures in this report: " +
                ", ".join(f"Figure {n} ({fid})" for fid, _, _, n in report.figures) + "." if report.figures else "No figures.")


# ----------------------------------------------------------------------------------------------
# Rendering

CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222;line-height:1.45}
h1{border-bottom:2px solid #345;padding-bottom:.2em}h2{border-bottom:1px solid #ccd;margin-top:2em}
table{border-collapse:collapse;margin:.8em 0;font-size:.9em}th,td{border:1px solid #bbc;padding:.25em .6em;text-align:left;vertical-align:top}
th{background:#eef1f6}caption{caption-side:bottom;font-size:.85em;color:#555;text-align:left;padding-top:.3em}
figure{margin:1.2em 0;padding:.5em;border:1px solid #dde}figure img{max-width:100%;height:auto;display:block}
figcaption{font-size:.9em;color:#333;margin-top:.4em}.note{background:#fff6dd;border-left:4px solid #e0b000;padding:.4em .8em}
pre{background:#f5f5f7;padding:.6em;overflow-x:auto;font-size:.8em;white-space:pre-wrap}nav a{margin-right:1em}
details{margin:.6em 0}summary{cursor:pointer;color:#345}
"""

# After load (images decoded or failed), record how many decoded, for headless checks.
SCRIPT = """
window.addEventListener("load", function () {
  var imgs = document.getElementsByTagName("img"), n = 0;
  for (var i = 0; i < imgs.length; i++) {
    var ok = imgs[i].complete && imgs[i].naturalWidth > 0;
    if (ok) n++;
    var f = imgs[i].closest("figure");
    if (f) f.dataset.loaded = ok ? "1" : "0";
  }
  document.body.dataset.imagesLoaded = n;
  document.body.dataset.imagesTotal = imgs.length;
});
"""


def cell_html(v):
    if isinstance(v, Link):
        return f'<a href="#{html.escape(v.anchor)}">{html.escape(v.text)}</a>'
    return html.escape(fmt(v) if not isinstance(v, str) else v)


def render_html(report, title, anchors):
    e = html.escape
    ids = " ".join(fid for fid, _, _, _ in report.figures)
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             '<meta name="viewport" content="width=device-width, initial-scale=1">',
             f'<meta name="nanopress-figure-ids" content="{e(ids)}">',
             f"<title>{e(title)}</title><style>{CSS}</style></head><body>",
             f"<header><h1>{e(title)}</h1><nav>" + "".join(f'<a href="#{a}">{e(t)}</a>' for a, t in anchors) + "</nav></header>"]
    for b in report.blocks:
        kind = b[0]
        if kind == "h":
            parts.append(f'<h{b[1]} id="{e(b[3])}">{e(b[2])}</h{b[1]}>')
        elif kind == "p":
            parts.append(f"<p>{e(b[1])}</p>")
        elif kind == "note":
            parts.append(f'<p class="note">{e(b[1])}</p>')
        elif kind == "pre":
            parts.append(f"<details><summary>{e(b[1])}</summary><pre>{e(b[2])}</pre></details>")
        elif kind == "table":
            _, header, rows, caption = b
            t = ["<table>"]
            if caption:
                t.append(f"<caption>{e(caption)}</caption>")
            if any(h for h in header):
                t.append("<thead><tr>" + "".join(f"<th>{e(h)}</th>" for h in header) + "</tr></thead>")
            t.append("<tbody>" + "".join("<tr>" + "".join(f"<td>{cell_html(v)}</td>" for v in r) + "</tr>" for r in rows) + "</tbody></table>")
            parts.append("".join(t))
        elif kind == "fig":
            _, fid, src, caption, number = b
            with open(src, "rb") as f:
                data = base64.b64encode(f.read()).decode("ascii")
            parts.append(f'<figure id="{e(fid)}"><img src="data:image/png;base64,{data}" alt="{e(caption)}">'
                         f"<figcaption><b>Figure {number}.</b> {e(caption)}</figcaption></figure>")
    parts.append(f"<script>{SCRIPT}</script></body></html>")
    return "\n".join(parts) + "\n"


def md_escape(text):
    return str(text).replace("|", "\\|").replace("\n", " ")


def cell_md(v):
    if isinstance(v, Link):
        return f"[{md_escape(v.text)}](#{v.anchor})"
    return md_escape(fmt(v) if not isinstance(v, str) else v)


def render_markdown(report, title):
    lines = [f"# {title}", ""]
    for b in report.blocks:
        kind = b[0]
        if kind == "h":
            lines += [f'<a id="{b[3]}"></a>', "", "#" * b[1] + " " + b[2], ""]
        elif kind == "p":
            lines += [b[1], ""]
        elif kind == "note":
            lines += [f"> **Note:** {b[1]}", ""]
        elif kind == "pre" and b[3]:
            lines += [f"{b[1]}: [{b[3]}]({b[3]})", ""]
        elif kind == "pre":
            fence = "~~~~" if "```" in b[2] else "```"
            lines += [f"<details><summary>{html.escape(b[1])}</summary>", "", fence, b[2], fence, "", "</details>", ""]
        elif kind == "table":
            _, header, rows, caption = b
            head = [md_escape(h) or " " for h in header]
            lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
            lines += ["| " + " | ".join(cell_md(v) for v in r) + " |" for r in rows]
            lines += ["", f"*{caption}*", ""] if caption else [""]
        elif kind == "fig":
            _, fid, _, caption, number = b
            lines += [f'<a id="{fid}"></a>', "", f"![{md_escape(caption)}](figures/{fid}.png)", "",
                      f"*Figure {number}: {caption}*", ""]
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------------------------
# Atomic output

def write_atomic(path, data):
    """Write to a temporary name in the same directory, then rename over the target (atomic on
    POSIX): a reader or a killed run sees the old file or the new one, never half of one."""
    tmp = os.path.join(os.path.dirname(path), f".{os.path.basename(path)}.tmp-{os.getpid()}")
    mode = "wb" if isinstance(data, bytes) else "w"
    with open(tmp, mode, **({} if isinstance(data, bytes) else {"encoding": "utf-8"})) as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def clean_stale_temporaries(directory):
    """Temporaries a killed earlier run left behind."""
    for p in glob.glob(os.path.join(directory, "**", ".*.tmp-*"), recursive=True):
        try:
            os.remove(p)
        except OSError:
            pass


def write_report(report, out, title, anchors):
    rdir = os.path.join(out, "report")
    fdir = os.path.join(rdir, "figures")
    os.makedirs(fdir, exist_ok=True)
    clean_stale_temporaries(rdir)
    # figures first, so report.md never links a copy that is not there yet
    for fid, src, _, _ in report.figures:
        with open(src, "rb") as f:
            write_atomic(os.path.join(fdir, fid + ".png"), f.read())
    write_atomic(os.path.join(rdir, "report.md"), render_markdown(report, title))
    write_atomic(os.path.join(rdir, "index.html"), render_html(report, title, anchors))
    # copies of figures this report no longer has (a stage switched off since the last run)
    wanted = {fid + ".png" for fid, _, _, _ in report.figures}
    for p in glob.glob(os.path.join(fdir, "*.png")):
        if os.path.basename(p) not in wanted:
            os.remove(p)
    return rdir


def build(out):
    report = Report()
    section_run(report, out)
    section_dem(report, out)
    section_calibration(report, out)
    section_point(report, out)
    section_press(report, out)
    section_errors(report)
    return report


def main(argv):
    if len(argv) != 2 or argv[1] in ("-h", "--help"):
        print(__doc__.strip())
        return 0 if len(argv) == 2 else 2
    out = argv[1]
    if not os.path.isdir(out):
        print(f"pipeline_report.py: error: '{out}' is not a directory", file=sys.stderr)
        return 1
    report = build(out)
    title = "nanopress pipeline report"
    anchors = [("run", "Run"), ("dem", "From particles"), ("calibration", "Calibration"),
               ("point", "Material point vs DEM"), ("press", "Pressed parts"), ("errors", "Every error figure")]
    rdir = write_report(report, out, title, anchors)
    print(f"report: {os.path.join(rdir, 'index.html')} and report.md, {len(report.figures)} figures, "
          f"{len(report.errors)} error figures")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
