#!/usr/bin/env python3
"""Writes docs/input_reference.md: every option of every `nanopress` subcommand, every scene
parameter of `nanopress press`, and the keys of pipeline and campaign files.

    python3 scripts/make_input_reference.py BUILD/cli/nanopress                # (re)write the file
    python3 scripts/make_input_reference.py BUILD/cli/nanopress --check docs/input_reference.md

--check writes nothing: it exits 1 and prints a unified diff when the committed file differs from
what this binary and these sources give (meant to run as a CTest, so that an option added
without regenerating the reference fails CI). Exit status 2: the binary or a source could not be read.

Where the text comes from, and why:
  * options: the binary's own --help (what a user gets; CLI11 formats it independently of the
    terminal). Subcommands are discovered from the "Subcommands:" sections, so a new one appears
    without touching this script.
  * scene parameters: `nanopress press --print-parameters` (deal.II's documented listing).
  * pipeline and campaign keys: parsed from the readers in cli/pipeline.cpp and
    dem/src/campaign.cpp (the allowed-key lists, the members they set, the ranges they check) and
    the defaults from the structs they fill, because no command prints them. Only the one-line
    meanings live here (KEY_MEANINGS); a key in the source without a meaning here, or the reverse,
    is an error, so the reference cannot silently fall behind the reader.
  * which subcommands let the command line override an --input file: the CLI sources that set
    CLI11's TakeLast policy on a subcommand.
The output is deterministic: no dates, and the binary's path is replaced by `nanopress`.

Python 3 standard library only.
"""
import argparse
import difflib
import os
import re
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_OUTPUT = os.path.join(REPO, "docs", "input_reference.md")

PIPELINE_SOURCE = "cli/pipeline.cpp"
CAMPAIGN_SOURCE = "dem/src/campaign.cpp"
CAMPAIGN_HEADER = "dem/include/nanopress/dem/campaign.hpp"
CAMPAIGN_CLI = "cli/dem_campaign.cpp"

# One line per key; (file kind, subsection, key). Checked against the parsed sources.
KEY_MEANINGS = {
    ("pipeline", "", "output directory"): "folder of every stage's results (`--output` overrides it)",
    ("pipeline", "", "stages"): "comma-separated subset of `dem, calibrate, point, press, report`; "
                                "they always run in that order",
    ("pipeline", "dem", "data directory"): "a `nanopress dem campaign` output directory: averaged "
                                           "`<process>.csv` and `runs/<process>_seed<k>.csv.gz`",
    ("pipeline", "dem", "campaign file"): "if set, run this campaign file first (it skips completed runs) "
                                          "and use its `output directory` as the data set",
    ("pipeline", "dem", "campaign ranks"): "above 1: run that campaign under "
                                           "`mpirun --allow-run-as-root -np N`",
    ("pipeline", "calibrate", "bootstrap"): "bootstrap replicates over realizations for the confidence "
                                            "intervals (`calibrate --bootstrap`; 0: none)",
    ("pipeline", "calibrate", "bootstrap seed"): "seed of the bootstrap (`calibrate --seed`)",
    ("pipeline", "calibrate", "refine"): "Nelder-Mead evaluations of the joint refinement after the sequential "
                                         "fit (`calibrate --refine`); empty: calibrate's default (1000); 0: the "
                                         "sequential fit alone",
    ("pipeline", "calibrate", "flow direction"): "the flow rule the model is fitted for (`calibrate "
                                                 "--flow-direction`): secant (default), the one the press stage's "
                                                 "scenes integrate, or implicit, the paper's",
    ("pipeline", "calibrate", "levels"): "comma-separated rho_plast iso-lines of the yield surface "
                                         "(`calibrate --levels`); empty: calibrate's default, the paper's seven",
    ("pipeline", "point", "processes"): "comma-separated `kx:ky` to compare with the DEM; empty: every "
                                        "averaged curve of the data set",
    ("pipeline", "point", "model"): "`calibrated` (this pipeline's calibrate stage), `paper` "
                                    "(`data/models/paper.json`) or a model file",
    ("pipeline", "point", "strain step"): "|d eps_zz| of the material runs (`point --strain-step`; the "
                                          "averaged DEM curves are on a density grid, not the DEM's steps)",
    ("pipeline", "press", "scenes"): "comma-separated scene files (`nanopress press`)",
    ("pipeline", "press", "model"): "as `point/model`",
    ("pipeline", "press", "overrides"): "`Section/Entry=value` entries separated by `;`, applied to every "
                                        "scene after the pipeline's own (`Material/Model`, `Material/Model file`, "
                                        "`Scene/Output directory`, `Scene/Output name`, `Geometry/Mesh file`)",
    ("campaign", "", "processes"): "the strain paths, `kx:ky` separated by blanks or commas "
                                   "(a trailing `\\` continues the line)",
    ("campaign", "", "realizations"): "runs per process, seeds `first seed` ... `first seed + realizations - 1`",
    ("campaign", "", "first seed"): "seed of the first realization (`dem run --seed`)",
    ("campaign", "", "output directory"): "`runs/` (one curve per finished run: its presence means done) "
                                          "and the averaged data set (`<process>.csv`, `dem.h5`, `README.md`)",
    ("campaign", "", "work directory"): "run files, checkpoints, `.lock` and `.failed` markers "
                                        "(shared by the ranks and machines of one campaign; not committed)",
    ("campaign", "", "threads per run"): "OpenMP threads of each run (`dem run --threads`; 0: "
                                         "OMP_NUM_THREADS or all cores)",
    ("campaign", "", "density spacing"): "averaging grid in density on loading",
    ("campaign", "", "pressure spacing"): "averaging grid in p_z on unloading [GPa]",
}


def fail(message):
    sys.stderr.write("make_input_reference.py: " + message + "\n")
    sys.exit(2)


def read_source(relative):
    path = os.path.join(REPO, relative)
    try:
        with open(path, encoding="utf-8") as f:
            return f.read()
    except OSError as e:
        fail(f"cannot read {relative}: {e}")


def strip_comments(code):
    """C++ without // and /* */ comments (string literals here contain neither)."""
    code = re.sub(r"/\*.*?\*/", "", code, flags=re.S)
    return re.sub(r"//[^\n]*", "", code)


class Binary:
    def __init__(self, path):
        self.path = os.path.abspath(path)
        if not os.access(self.path, os.X_OK):
            fail(f"'{path}' is not an executable (build first: cmake --build build)")

    def run(self, args):
        # The repository root as working directory, so relative defaults resolve as in the docs;
        # C locale so no message depends on the user's language.
        env = dict(os.environ, LC_ALL="C", LANG="C")
        try:
            r = subprocess.run([self.path] + args, cwd=REPO, env=env, capture_output=True, text=True, timeout=120)
        except (OSError, subprocess.TimeoutExpired) as e:
            fail(f"nanopress {' '.join(args)}: {e}")
        if r.returncode != 0:
            fail(f"nanopress {' '.join(args)} exited with {r.returncode}:\n{r.stderr}")
        text = r.stdout.replace(self.path, "nanopress")
        # trailing blanks (deal.II pads empty values) carry nothing and upset markdown linters
        return "\n".join(line.rstrip() for line in text.strip("\n").split("\n"))


def subcommands(help_text):
    """Names listed under "Subcommands:" in CLI11's help, in its order."""
    names, inside = [], False
    for line in help_text.split("\n"):
        if line.startswith("Subcommands:"):
            inside = True
            continue
        if inside:
            m = re.match(r"^  (\S+)", line)
            if m:
                names.append(m.group(1))
            elif line.strip() and not line.startswith("    "):
                inside = False
    return names


def command_tree(binary):
    """[(["dem", "run"], help text), ...] depth first, in the order the help lists them."""
    out = []

    def visit(path):
        text = binary.run(path + ["--help"])
        out.append((path, text))
        for name in subcommands(text):
            visit(path + [name])

    visit([])
    return out


def long_options(help_text):
    return re.findall(r"^\s+(?:-\w,)?--([A-Za-z0-9][\w-]*)", help_text, flags=re.M)


# ---------------------------------------------------------------------------------------------
# Parsing the readers of pipeline and campaign files.

def struct_defaults(code, struct):
    """{member: default text} of `struct NAME { ... };` (members without initialiser: "")."""
    m = re.search(r"struct\s+" + struct + r"\s*\{(.*?)\n\};", code, flags=re.S)
    if not m:
        fail(f"struct {struct} not found")
    out = {}
    for stmt in strip_comments(m.group(1)).split(";"):
        d = re.match(r"\s*([\w:<>, ]+?)\s+(\w+)\s*(?:=\s*(.*))?\s*$", stmt, flags=re.S)
        if d and "(" not in stmt.split("=")[0]:  # a member, not a method declaration
            out[d.group(2)] = render_default((d.group(3) or "").strip())
    return out


def render_default(init):
    init = " ".join(init.split())
    if init.startswith("{"):
        items = re.findall(r'"([^"]*)"', init)
        return ", ".join(items)
    if init.startswith('"'):
        return init.strip('"')
    return init


def value_rule(body):
    """The range a reader checks, from its parse_int/parse_long/parse_double call."""
    m = re.search(r"parse_(?:int|long)\([^;]*?,\s*([^,;]+?),\s*([^,;]+?)\)\)?;", body)
    if m:
        return f"integer in [{m.group(1).strip()}, {m.group(2).strip()}]"
    m = re.search(r"parse_double\([^;]*?,\s*([^,;]+?),\s*([^,;]+?)\);", body)
    if m:
        return f"number in ({m.group(1).strip()}, {m.group(2).strip()}]"
    return ""


def branches(code, condition_re):
    """[(keys of one if/else-if condition, body up to the next condition)]."""
    found = list(re.finditer(condition_re, code))
    out = []
    for i, m in enumerate(found):
        end = found[i + 1].start() if i + 1 < len(found) else len(code)
        out.append((m, code[m.end():end]))
    return out


def pipeline_keys():
    code = strip_comments(read_source(PIPELINE_SOURCE))
    m = re.search(r"allowed\s*=\s*\{(.*?)\};", code, flags=re.S)
    if not m:
        fail(f"{PIPELINE_SOURCE}: the 'allowed' key map of the pipeline file reader was not found")
    sections = re.findall(r'\{"([^"]*)",\s*\{([^}]*)\}\}', m.group(1))
    if not sections:
        fail(f"{PIPELINE_SOURCE}: no sections in the 'allowed' key map")
    defaults = struct_defaults(code, "PipelineSpec")
    members = {}
    for cond, body in branches(code, r'if \(((?:\s*(?:\|\|)?\s*id == "[^"]*")+)\)'):
        ids = re.findall(r'id == "([^"]*)"', cond.group(1))
        used = re.findall(r"\bs\.(\w+)", body)
        for ident in ids:
            section = ident.split("/")[0]
            pick = [u for u in used if section and u.startswith(section + "_")] or used[:1]
            if pick:
                members[ident] = (pick[0], value_rule(body))
    rows = []
    for section, keys in sections:
        for key in re.findall(r'"([^"]+)"', keys):
            ident = section + "/" + key
            if ident not in members:
                fail(f"{PIPELINE_SOURCE}: key '{ident}' is allowed but no `id == \"{ident}\"` branch sets it")
            member, rule = members[ident]
            if member not in defaults:
                fail(f"{PIPELINE_SOURCE}: PipelineSpec has no member '{member}' (key '{ident}')")
            rows.append((section, key, defaults[member], rule))
    return rows


def campaign_keys():
    # The whole file, not one function by name: the reader's name and layout may change, the
    # `e.key == "..."` comparisons are what define the keys (nothing else in the file makes them).
    text = strip_comments(read_source(CAMPAIGN_SOURCE))
    required = set(re.findall(r"'set ([\w ]+?) = \.\.\.' is missing", read_source(CAMPAIGN_SOURCE)))
    defaults = struct_defaults(strip_comments(read_source(CAMPAIGN_HEADER)), "CampaignSpec")
    rows = []
    for cond, branch in branches(text, r'e\.key == "([^"]+)"'):
        key = cond.group(1)
        used = re.findall(r"\bs\.(\w+)", branch)
        if not used or used[0] not in defaults:
            fail(f"{CAMPAIGN_SOURCE}: cannot tell which CampaignSpec member key '{key}' sets")
        default = "(required)" if key in required else defaults[used[0]]
        rows.append(("", key, default, value_rule(branch)))
    if not rows:
        fail(f"{CAMPAIGN_SOURCE}: no key comparisons (e.key == \"...\") found")
    return rows


def campaign_owned_options():
    code = strip_comments(read_source(CAMPAIGN_CLI))
    m = re.search(r"campaign_owned\s*=\s*\{([^}]*)\}", code)
    if not m:
        fail(f"{CAMPAIGN_CLI}: the campaign_owned option set was not found")
    return re.findall(r'"([^"]+)"', m.group(1))


def take_last_commands():
    """Last words of the subcommands whose options take the last value given (CLI11's TakeLast):
    for them the command line overrides an --input file; the others refuse or append repeats."""
    names = set()
    cli = os.path.join(REPO, "cli")
    for name in sorted(os.listdir(cli)):
        if not name.endswith(".cpp"):
            continue
        code = strip_comments(read_source("cli/" + name))
        apps = dict(re.findall(r'CLI::App\*\s+(\w+)\s*=\s*\w+(?:->|\.)add_subcommand\(\s*"([\w-]+)"', code))
        for var in re.findall(r"(\w+)->option_defaults\(\)->multi_option_policy\(CLI::MultiOptionPolicy::TakeLast\)", code):
            if var in apps:
                names.add(apps[var])
    return names


def check_meanings(rows_by_kind):
    parsed = {(kind, s, k) for kind, rows in rows_by_kind.items() for s, k, _, _ in rows}
    missing = sorted(parsed - KEY_MEANINGS.keys())
    stale = sorted(KEY_MEANINGS.keys() - parsed)
    if missing or stale:
        msg = []
        if missing:
            msg.append("keys without a meaning in KEY_MEANINGS (add one): " + ", ".join("/".join(x) for x in missing))
        if stale:
            msg.append("KEY_MEANINGS entries the sources no longer read (remove them): " +
                       ", ".join("/".join(x) for x in stale))
        fail("; ".join(msg))


# ---------------------------------------------------------------------------------------------

def md_cell(text):
    return text.replace("|", "\\|") if text else "–"


def key_table(kind, rows):
    lines = ["| subsection | key | default | values | meaning |", "|---|---|---|---|---|"]
    for section, key, default, rule in rows:
        lines.append(f"| {('`' + section + '`') if section else '(top level)'} | `{key}` | "
                     f"{('`' + default + '`') if default and default != '(required)' else md_cell(default)} | "
                     f"{md_cell(rule)} | {KEY_MEANINGS[(kind, section, key)]} |")
    return lines


def generate(binary):
    tree = command_tree(binary)
    params = binary.run(["press", "--print-parameters"])
    pipeline = pipeline_keys()
    campaign = campaign_keys()
    check_meanings({"pipeline": pipeline, "campaign": campaign})
    owned = campaign_owned_options()
    helps = {tuple(path): text for path, text in tree}
    run_help = helps.get(("dem", "run"))
    if run_help is None:
        fail("no `nanopress dem run` among the subcommands")
    run_keys = [o for o in long_options(run_help) if o not in owned and o != "help"]
    with_input = [" ".join(p) for p, t in tree if re.search(r"^\s+--input\b", t, flags=re.M)]
    last = take_last_commands()
    overriding = [c for c in with_input if c.split()[-1] in last]
    others = [c for c in with_input if c.split()[-1] not in last]

    out = ["# nanopress input reference", "",
           "Generated by `scripts/make_input_reference.py build/cli/nanopress` — do not edit. It is the "
           "binary's own `--help` of every subcommand, `nanopress press --print-parameters`, and the keys "
           "that the readers of pipeline and campaign files accept (parsed from `" + PIPELINE_SOURCE +
           "` and `" + CAMPAIGN_SOURCE + "`). Regenerate after changing an option:",
           "", "```bash", "python3 scripts/make_input_reference.py build/cli/nanopress", "```", "",
           "Units and signs of every quantity: [theory.md](theory.md); meaning of every output: "
           "[outputs.md](outputs.md).", "", "## Contents", ""]
    for path, _ in tree:
        name = " ".join(["nanopress"] + path)
        out.append(f"- [`{name}`](#{'-'.join(['nanopress'] + path)})")
    out += ["- [Input files of the options (`--input`, TOML)](#input-files-toml)",
            "- [Scene files (`nanopress press`)](#scene-files)",
            "- [Pipeline files (`nanopress pipeline FILE`)](#pipeline-files)",
            "- [Campaign files (`nanopress dem campaign FILE`)](#campaign-files)", "",
            "## Commands", ""]
    for path, text in tree:
        name = " ".join(["nanopress"] + path)
        out += [f'<a id="{"-".join(["nanopress"] + path)}"></a>', "", f"### `{name}`", "", "```text", text, "```", ""]

    out += ['<a id="input-files-toml"></a>', "", "## Input files of the options (`--input`, TOML)", "",
            "These subcommands read options from a TOML file: " +
            ", ".join(f"`nanopress {c}`" for c in with_input) + ". "
            "A key is a long option name without the dashes (`strain-step = 0.002`); a switch takes "
            "`true` (set) or `false` (left at its default); an unknown key is an error that lists the "
            "allowed ones. " +
            ("For " + ", ".join(f"`nanopress {c}`" for c in overriding) + " an option given both in the "
             "file and on the command line takes the command line's value. " if overriding else "") +
            ("For " + ", ".join(f"`nanopress {c}`" for c in others) + " give each option in one place "
             "only (its options do not take the last of repeated values). " if others else "") +
            "Example: `examples/dem_quick.toml`.", "",
            '<a id="scene-files"></a>', "", "## Scene files (`nanopress press`)", "",
            "deal.II parameter syntax (`subsection`, `set Entry = value`, `end`; `#` starts a comment). "
            "`--set \"Section/Entry=value\"` overrides one entry after the file (repeatable). Relative "
            "paths (`Model file`, `Mesh file`, `Output directory`) are taken from the working directory. "
            "Lengths are in any consistent unit (the examples use mm), stresses in GPa, so forces are in "
            "GPa × length² (kN with mm). Every entry, its default and its documentation, as "
            "`nanopress press --print-parameters` prints them:", "",
            "```text", params, "```", "",
            '<a id="pipeline-files"></a>', "", "## Pipeline files (`nanopress pipeline FILE`)", "",
            "deal.II parameter syntax, read by `" + PIPELINE_SOURCE + "`; an unknown "
            "subsection or key is an error naming the allowed ones, a key set twice is an error. No file: "
            "the built-in default, which `examples/pipeline.prm` spells out. Relative paths are taken from "
            "the working directory, else from the source tree the binary was built from. Lists are "
            "comma-separated unless said otherwise; `default` is the built-in value.", ""]
    out += key_table("pipeline", pipeline)
    out += ["", '<a id="campaign-files"></a>', "", "## Campaign files (`nanopress dem campaign FILE`)", "",
            "deal.II parameter syntax, read by `" + CAMPAIGN_SOURCE + "`; an unknown "
            "key is an error naming the allowed ones. Top-level keys:", ""]
    out += key_table("campaign", campaign)
    out += ["", "`subsection dem run` passes options to every run: a key is a long option of "
            "`nanopress dem run` (spaces and underscores read as dashes, so `strain step` = `strain-step`); "
            "a switch takes `true` or `false`; a key not set takes the `dem run` default. Refused, because "
            "the campaign sets them per run: " + ", ".join(f"`{o}`" for o in owned) + ". Allowed:", "",
            ", ".join(f"`{k}`" for k in run_keys) + ".", ""]
    return "\n".join(out)


def main():
    ap = argparse.ArgumentParser(description="Write docs/input_reference.md from the nanopress binary and sources.")
    ap.add_argument("binary", help="the built nanopress executable, e.g. build/cli/nanopress")
    ap.add_argument("--check", metavar="FILE", help="compare with FILE instead of writing; exit 1 with a diff if it differs")
    ap.add_argument("--output", metavar="FILE", default=DEFAULT_OUTPUT, help="file to write (default docs/input_reference.md)")
    args = ap.parse_args()
    text = generate(Binary(args.binary))
    if args.check:
        try:
            with open(args.check, encoding="utf-8") as f:
                current = f.read()
        except OSError as e:
            print(f"make_input_reference.py: {args.check}: {e}")
            return 1
        if current == text:
            return 0
        sys.stdout.writelines(difflib.unified_diff(current.splitlines(True), text.splitlines(True),
                                                   args.check, "generated", n=2))
        print(f"\n{args.check} is out of date: python3 scripts/make_input_reference.py {args.binary}")
        return 1
    with open(args.output + ".tmp", "w", encoding="utf-8") as f:
        f.write(text)
    os.replace(args.output + ".tmp", args.output)  # readers never see half a file
    return 0


if __name__ == "__main__":
    sys.exit(main())
