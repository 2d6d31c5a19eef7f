#!/usr/bin/env bash
# usage: pipeline.sh <nanopress> <workdir> <source dir>
# The whole pipeline on the small committed data set (N = 400, 8 processes x 3 seeds): every
# stage runs once and writes what it promises; the report renders in headless chromium with
# every figure decoded (skipped, exit 77, only where chromium is missing); the scenes fill at the
# data's density; a second run skips
# every stage; a changed press setting reruns only press and report; a bad file is refused
# with file:line and the key.
set -u
exe=$1; dir=$2; src=$3
python=/usr/bin/python3
rm -rf "$dir" && mkdir -p "$dir" && cd "$dir" || exit 1
fail() { echo "FAIL: $*"; exit 1; }
# top punch pressure at maximum load, from a press log, equal to $2 within 1 %
reached() { awk -v t="$2" '/at maximum load/ { for (i = 1; i <= NF; ++i) if ($i == "punch" && $(i - 1) == "top") { v = $(i + 1) } }
  END { exit !(v != "" && (v - t) < 0.01 * t && (t - v) < 0.01 * t) }' "$1"; }

# the averaged curves of the small data set (the committed runs only)
cp -r "$src/tests/data/calibration_small" data || exit 1
cat > average.prm <<PRM
set processes = 1:1 0.5:1 0:1 0:0.5 0:0 0:-0.1 0:-0.2 0:-0.3
set realizations = 3
set output directory = data
set work directory = work
subsection dem run
  set particles = 400
  set density0 = 0.34
  set strain step = 0.001
  set pmax = 5
end
PRM
"$exe" dem campaign average.prm --average-only > average.log 2>&1 || { cat average.log; fail "averaging"; }

write_pipeline() {  # <file> <target pressure>
  cat > "$1" <<PRM
set output directory = out
subsection dem
  set data directory = data
end
subsection calibrate
  set bootstrap = 10
  # the small data set (N = 400) has one usable point at rho_plast 0.50: the paper's levels
  set levels    = 0.55, 0.58, 0.60, 0.61, 0.617, 0.622, 0.626
end
subsection point
  set processes = 0:0
end
subsection press
  set scenes    = examples/die_single_action.prm
  set overrides = Mesh/Refinement=0; Loading/Target pressure=$2; Loading/Eject=false; Loading/Strain increment=0.02
end
PRM
}
write_pipeline a.prm 0.3
"$exe" pipeline a.prm > first.log 2>&1 || { cat first.log; fail "first pipeline run"; }
for f in out/pipeline.json out/dem/summary.json out/dem/fig1_loading.png out/calibrate/model.json \
         out/calibrate/calibration.md out/calibrate/figures/fig7_yield_surface.png out/point/kx0_ky0.csv \
         out/point/kx0_ky0.png out/press/die_single_action/die_single_action.csv \
         out/press/die_single_action/die_single_action_pressure_density.png out/report/index.html out/report/report.md; do
  [ -s "$f" ] || fail "missing $f"
done
for st in dem calibrate point press/die_single_action report; do
  grep -q "\] $st: running" first.log || fail "stage $st did not run the first time"
  [ -f "out/${st}/stage.hash" ] || fail "no stage.hash for $st"
done
# the die stage reached its target and its log sits beside its results
reached out/press/die_single_action/log.txt 0.3 || fail "die scene did not reach 0.3 GPa"
# ... pressed from the data's fill (0.34), not the scene's 0.24, below the calibrated p_a table:
# the first increment's mean density lies above 0.34 by at most its strain increment (0.02:
# 0.3469; one cut halves it), far from the 0.245 a fill at 0.24 would give
awk -F, 'NR == 1 { for (i = 1; i <= NF; ++i) if ($i == "density") c = i } NR == 2 { exit !(c && $c > 0.34 && $c < 0.3475) }' \
  out/press/die_single_action/die_single_action.csv || fail "die scene not filled at the data's density 0.34"

$python "$src/scripts/check_report_browser.py" out/report/index.html > browser.log 2>&1
rc=$?
cat browser.log
[ $rc -eq 0 ] || [ $rc -eq 77 ] || fail "report check in chromium"
browser_rc=$rc

# unchanged inputs: every stage skipped, nothing rewritten
stamp=$(stat -c %Y out/calibrate/model.json)
"$exe" pipeline a.prm > second.log 2>&1 || { cat second.log; fail "second run"; }
[ "$(grep -c 'inputs unchanged, skipped' second.log)" -eq 5 ] || { cat second.log; fail "second run did not skip all 5 stages"; }
[ "$(stat -c %Y out/calibrate/model.json)" = "$stamp" ] || fail "model rewritten on an unchanged run"

# a changed press setting: dem, calibrate, point skipped; press and report rerun
write_pipeline a.prm 0.25
"$exe" pipeline a.prm > third.log 2>&1 || { cat third.log; fail "third run"; }
for st in dem calibrate point; do grep -q "\] $st: inputs unchanged, skipped" third.log || { cat third.log; fail "$st reran after a press change"; }; done
for st in press/die_single_action report; do grep -q "\] $st: running" third.log || { cat third.log; fail "$st did not rerun"; }; done
reached out/press/die_single_action/log.txt 0.25 || fail "press stage kept the old result"

# a killed stage is not taken for a finished one: without stage.hash it reruns
rm out/point/stage.hash
"$exe" pipeline a.prm --dry-run > dry.log 2>&1 || { cat dry.log; fail "dry run"; }
grep -q "^point .*would run" dry.log || { cat dry.log; fail "point without stage.hash not rerun"; }
grep -q "^calibrate .*up to date" dry.log || { cat dry.log; fail "dry run: calibrate"; }

# bad input: file, line and key named; non-zero exit before any work
printf 'set output directory = out\nsubsection calibrate\n  set bootstrp = 3\nend\n' > bad.prm
if "$exe" pipeline bad.prm > bad.log 2>&1; then fail "bad file accepted"; fi
grep -q "bad.prm:3: unknown key 'bootstrp' in subsection 'calibrate'" bad.log || { cat bad.log; fail "bad key message"; }
printf 'subsection calibrate\n  set bootstrap = -2\nend\n' > bad2.prm
if "$exe" pipeline bad2.prm > bad2.log 2>&1; then fail "negative bootstrap accepted"; fi
grep -q "bad2.prm:2: 'bootstrap' = '-2' must be an integer in \[0, 100000\]" bad2.log || { cat bad2.log; fail "range message"; }
echo "pipeline: all checks passed (browser check rc $browser_rc)"
[ $browser_rc -eq 77 ] && exit 77
exit 0
