#!/usr/bin/env bash
# Bad inputs for every subcommand, run through a nanopress binary; prints the markdown table
# of docs/reliability.md ("Bad inputs tried"): command, input, first line of the message, exit
# code. A case that is still running after $LIMIT seconds was accepted and started work; it is
# killed (with its process group) and shown as "accepted".
#
#   scripts/reliability_bad_inputs.sh [NANOPRESS] [WORKDIR]      (default build/cli/nanopress)
set -u
ROOT=$(cd "$(dirname "$0")/.." && pwd)
NP=$(realpath "${1:-$ROOT/build/cli/nanopress}")
W=${2:-$(mktemp -d /tmp/np_bad_inputs.XXXXXX)}
LIMIT=${LIMIT:-15}
mkdir -p "$W" && cd "$W" || exit 2
PAPER=$ROOT/data/models/paper.json
CAL=$ROOT/tests/data/calibration_small

# ---- input files ----
printf 'a file, not a folder\n' > notadir     # "<W>/notadir/x": a folder that cannot exist or be created
SCENE_OUT=(--set "Scene/Output directory=$W/press_out" --set "Material/Model file=$PAPER")
printf 'particles = "many"\n' > wrong_type.toml
printf 'particles = = 3\n' > syntax.toml
printf 'resume = 3\n' > bad_switch.toml
printf '[run]\nparticles = 100\n' > section.toml
printf 'set processes = 1:1\nset realizations = 0\n' > c_real0.prm
printf 'set processes = 1:1\nset density spacing = -1\n' > c_spacing.prm
printf 'set processes = 1:1\nsubsection dem rn\nset particles = 100\nend\n' > c_subsection.prm
printf 'set processes = 2:1\n' > c_process.prm
printf 'set processes = 1:1\nset realizations\n' > c_syntax.prm
printf 'set processes = 1:1\nsubsection dem run\nset particles = 100\n' > c_unclosed.prm
printf 'set processes = 1:1 0:0 1:1\nset output directory = %s/c_dup_out\nset work directory = %s/c_dup_work\nsubsection dem run\nset particles = 100\nset max-steps = 1\nend\n' "$W" "$W" > c_dup.prm
printf 'set processes = 0.1234567:1 0.1234568:1\nset output directory = %s/c_tag_out\nset work directory = %s/c_tag_work\nsubsection dem run\nset particles = 100\nset max-steps = 1\nend\n' "$W" "$W" > c_tag.prm
printf 'set processes = 1:1\nset output directory = %s/c_val_out\nset work directory = %s/c_val_work\nsubsection dem run\nset particles = abc\nend\n' "$W" "$W" > c_value.prm
printf 'set processes = 1:1\nset output directory = /proc/nanopress_out\nset work directory = /proc/nanopress_work\nsubsection dem run\nset particles = 100\nset max-steps = 1\nend\n' > c_unwritable.prm
sed 's/"k1_GPa": 10.987/"k1_GPa": 1e400/' "$PAPER" > m_overflow.json
sed 's/"law": "K_rho_eq15"/"law": 5/' "$PAPER" > m_law_type.json
sed 's/"version": 1/"version": 7/' "$PAPER" > m_version.json
sed 's/"k1_GPa": 10.987/"k1_GPa": -1/' "$PAPER" > m_range.json
sed 's/"omega2": 1.0/"omega2": "one"/' "$PAPER" > m_type.json
head -c 300 "$PAPER" > m_truncated.json
printf 'step,phase,density\n1,0,abc\n' > garbage.csv
mkdir -p bad_data/runs && printf 'not gzip' > bad_data/runs/kx1_ky1_seed1.csv.gz
printf 'set output directory = %s/p_out\nset stgaes = dem\n' "$W" > p_unknown.prm
printf 'set output directory = %s/p_out\nset stages = dem, calibrate, fly\n' "$W" > p_stage.prm
printf 'set output directory = %s/p_out\nsubsection calibrate\nset bootstrap = many\nend\n' "$W" > p_value.prm
printf 'set output directory = %s/p_out\nsubsection point\nset processes = 2:1\nend\n' "$W" > p_process.prm
printf 'set output directory = %s/p_out\nsubsection dem\nset data directory = %s/data\nend\nsubsection press\nset scenes = /nonexistent/scene.prm\nend\n' "$W" "$W" > p_scene.prm
printf 'set output directory = %s/p_out\nsubsection dem\nset data directory = %s/data\nend\nsubsection press\nset model = /nonexistent/model.json\nend\n' "$W" "$W" > p_model.prm
printf 'subsection dem\nset data directory = %s/data\nend\n' "$W" > p_small.prm
printf 'set output directory = %s/p_out\nsubsection press\nset overrides = Loading/Target pressure\nend\n' "$W" > p_override.prm
sed "s|subsection Friction|subsection Friction\n  set Coefficent = 0.2|; s|set Output directory = die_single_action|set Output directory = $W/press_out|; s|data/models/paper.json|$PAPER|" "$ROOT/examples/die_single_action.prm" > s_unknown.prm
sed "s|set Model file      = data/models/paper.json|set Model file      = /nonexistent/model.json|; s|set Output directory = die_single_action|set Output directory = $W/press_out|" "$ROOT/examples/die_single_action.prm" > s_model.prm

# averaged curves of the small committed data set, so that pipeline checks beyond the data set run
cp -r "$CAL" data && printf 'set processes = 1:1 0.5:1 0:1 0:0.5 0:0 0:-0.1 0:-0.2 0:-0.3\nset realizations = 3\nset output directory = data\nset work directory = work\nsubsection dem run\nset particles = 400\nset density0 = 0.34\nset strain step = 0.001\nend\n' > average.prm
"$NP" dem campaign average.prm --average-only > average.log 2>&1 || { echo "averaging the small data set failed" >&2; cat average.log >&2; }

row() {  # row SUBCOMMAND "INPUT DESCRIPTION" ARGS...
  local sub=$1 what=$2
  shift 2
  local out rc
  out=$(timeout -s KILL "$LIMIT" "$NP" "$@" 2>&1 < /dev/null)
  rc=$?
  local msg
  msg=$(printf '%s\n' "$out" | grep -v '^\s*$' | grep -iE 'error|cannot|must|unknown|not |invalid|out of range|missing|allowed|refus|failed|expected|needs|require|excludes|does not|is |terminate|what\(\)' | head -1)
  [ -z "$msg" ] && msg=$(printf '%s\n' "$out" | grep -v '^\s*$' | head -1)
  if grep -q 'Additional information:' <<<"$out"; then  # a deal.II exception: its message, not the frame
    msg="$(head -1 <<<"$out") (deal.II) $(sed -n '/Additional information:/,/Stacktrace/p' <<<"$out" | sed '1d;$d' | tr -s ' \n' ' ')"
  fi
  msg=${msg//|/\\|}
  [ ${#msg} -gt 220 ] && msg="${msg:0:217}..."
  local shown="${*//$W\//}"
  shown=${shown//$ROOT\//}
  if [ $rc -eq 137 ] || [ $rc -eq 124 ]; then
    printf '| %s | `%s` | %s | ACCEPTED: still running after %s s (killed); first output: %s | - |\n' "$sub" "nanopress $shown" "$what" "$LIMIT" "$msg"
  else
    printf '| %s | `%s` | %s | %s | %s |\n' "$sub" "nanopress $shown" "$what" "$msg" "$rc"
  fi
}

echo '| subcommand | command | input | message (first line) | exit |'
echo '|---|---|---|---|---|'
row - "no subcommand"
row - "unknown subcommand" fly
row "dem run" "strain path with kx > 1" dem run --process 2:1
row "dem run" "malformed process" dem run --process 1:1:1
row "dem run" "process without ':'" dem run --process 11
row "dem run" "negative p_max" dem run --pmax -1
row "dem run" "NaN p_max" dem run --pmax nan
row "dem run" "N = 1" dem run --particles 1
row "dem run" "negative N" dem run --particles -5
row "dem run" "not a number" dem run --particles abc
row "dem run" "zero strain step" dem run --strain-step 0
row "dem run" "huge strain step" dem run --strain-step 2
row "dem run" "rho0 > 1" dem run --density0 1.5
row "dem run" "unknown law" dem run --law lj
row "dem run" "unknown normal law" dem run --normal-law foo
row "dem run" "unknown bond unloading" dem run --bond-unloading foo
row "dem run" "unknown preconditioner" dem run --fire-preconditioner foo
row "dem run" "negative threads" dem run --threads -1
row "dem run" "zero checkpoint interval" dem run --checkpoint-interval 0
row "dem run" "Poisson ratio 0.7" dem run --poisson 0.7
row "dem run" "negative friction" dem run --friction -1
row "dem run" "zero Young's modulus" dem run --young 0
row "dem run" "negative diameter" dem run --diameter -10
row "dem run" "negative seed" dem run --seed -1
row "dem run" "zero max steps" dem run --max-steps 0 --particles 100 --output "$W/ms0.h5"
row "dem run" "unknown option" dem run --partcles 100
row "dem run" "missing input file" dem run --input /nonexistent/x.toml
row "dem run" "unknown key in input file" dem run --input "$ROOT/tests/cli/misspelt.toml"
row "dem run" "wrong type in input file" dem run --input "$W/wrong_type.toml"
row "dem run" "TOML syntax error" dem run --input "$W/syntax.toml"
row "dem run" "switch given a number" dem run --input "$W/bad_switch.toml"
row "dem run" "TOML section" dem run --input "$W/section.toml"
row "dem run" "output folder impossible (under a file)" dem run --particles 100 --max-steps 2 --output "$W/notadir/run.h5"
row "dem run" "CSV folder impossible (under a file)" dem run --particles 100 --max-steps 2 --output "$W/csv.h5" --csv "$W/notadir/run.csv"
row "dem run" "non-finite forces (epsilon 1e308)" dem run --particles 100 --max-steps 2 --hamaker-epsilon 1e308 --output "$W/nf.h5"
row "dem campaign" "missing file" dem campaign /nonexistent/c.prm
row "dem campaign" "no file" dem campaign
row "dem campaign" "unknown key in dem run" dem campaign "$ROOT/tests/cli/bad_run_key.prm"
row "dem campaign" "key owned by the campaign" dem campaign "$ROOT/tests/cli/owned_key.prm"
row "dem campaign" "realizations = 0" dem campaign "$W/c_real0.prm"
row "dem campaign" "negative density spacing" dem campaign "$W/c_spacing.prm"
row "dem campaign" "unknown subsection" dem campaign "$W/c_subsection.prm"
row "dem campaign" "bad process" dem campaign "$W/c_process.prm"
row "dem campaign" "'set' without '='" dem campaign "$W/c_syntax.prm"
row "dem campaign" "subsection not closed" dem campaign "$W/c_unclosed.prm"
row "dem campaign" "bad value in dem run" dem campaign "$W/c_value.prm"
row "dem campaign" "process listed twice" dem campaign "$W/c_dup.prm" --dry-run
row "dem campaign" "processes equal to 6 digits" dem campaign "$W/c_tag.prm" --dry-run
row "dem campaign" "unwritable output/work folders" dem campaign "$W/c_unwritable.prm"
row calibrate "missing data folder" calibrate --data /nonexistent --bootstrap 0 --out "$W/m.json"
row calibrate "folder without runs/" calibrate --data "$ROOT/tests/data" --bootstrap 0 --out "$W/m.json"
row calibrate "corrupt run file" calibrate --data "$W/bad_data" --bootstrap 0 --out "$W/m.json"
row calibrate "level > 1" calibrate --data "$CAL" --levels 0.6,1.5
row calibrate "level never reached" calibrate --data "$CAL" --levels 0.6,0.9 --bootstrap 0 --out "$W/m.json"
row calibrate "negative bootstrap" calibrate --data "$CAL" --bootstrap -1
row calibrate "p_max = 0" calibrate --data "$CAL" --pmax 0
row calibrate "3 p_a nodes" calibrate --data "$CAL" --pa-nodes 3
row calibrate "negative omega angle" calibrate --data "$CAL" --omega-min-angle -5 --bootstrap 0 --out "$W/m2.json"
row calibrate "output folder impossible (under a file)" calibrate --data "$CAL" --bootstrap 0 --out "$W/notadir/m.json"
row calibrate "--paper-model-out without --paper-model" calibrate --data "$CAL" --bootstrap 0 --out "$W/m3.json" --paper-model-out "$W/pp.json"
row calibrate "missing --data" calibrate
row point "missing model file" point --model /nonexistent.json
row point "unknown model key" point --model "$ROOT/tests/cli/bad_model.json"
row point "model: number overflow" point --model "$W/m_overflow.json"
row point "model: law not a string" point --model "$W/m_law_type.json"
row point "model: version 7" point --model "$W/m_version.json"
row point "model: k1 < 0" point --model "$W/m_range.json"
row point "model: omega2 a string" point --model "$W/m_type.json"
row point "model: truncated JSON" point --model "$W/m_truncated.json"
row point "bad process" point --model "$PAPER" --process 2:1
row point "isostatic and lateral" point --model "$PAPER" --isostatic --lateral 1
row point "negative stress ratio" point --model "$PAPER" --stress-ratio -1
row point "p_max = 0" point --model "$PAPER" --pmax 0
row point "zero strain step" point --model "$PAPER" --strain-step 0
row point "zero stress steps" point --model "$PAPER" --isostatic --stress-steps 0
row point "rho0 = 0" point --model "$PAPER" --density0 0
row point "rho0 > 1" point --model "$PAPER" --density0 1.2
row point "zero max steps" point --model "$PAPER" --max-steps 0
row point "missing comparison curve" point --model "$PAPER" --compare /nonexistent.csv
row point "garbage comparison curve" point --model "$PAPER" --compare "$W/garbage.csv"
row point "CSV folder impossible (under a file)" point --model "$PAPER" --csv "$W/notadir/p.csv"
row press "missing scene" press /nonexistent/scene.prm
row press "no scene" press
row press "not a number" press "$ROOT/examples/die_single_action.prm" --set "Loading/Target pressure=abc" "${SCENE_OUT[@]}"
row press "unknown entry" press "$ROOT/examples/die_single_action.prm" --set "Nowhere/Entry=1" "${SCENE_OUT[@]}"
row press "negative target pressure" press "$ROOT/examples/die_single_action.prm" --set "Loading/Target pressure=-1" "${SCENE_OUT[@]}"
row press "--set without '='" press "$ROOT/examples/die_single_action.prm" --set "Loading/Target pressure" "${SCENE_OUT[@]}"
row press "unknown entry in the scene" press "$W/s_unknown.prm"
row press "missing model file" press "$W/s_model.prm"
row press "friction > 1" press "$ROOT/examples/die_single_action.prm" --set "Friction/Coefficient=5" "${SCENE_OUT[@]}"
row press "initial density 0" press "$ROOT/examples/die_single_action.prm" --set "Material/Initial density=0" "${SCENE_OUT[@]}"
row press "zero refinement, 0 cells" press "$ROOT/examples/die_single_action.prm" --set "Mesh/Cells radial=0" "${SCENE_OUT[@]}"
row press "output folder impossible (under a file)" press "$ROOT/examples/die_single_action.prm" --set "Material/Model file=$PAPER" --set "Scene/Output directory=$W/notadir/out" --set "Mesh/Refinement=0"
row press "missing mesh" press "$ROOT/examples/isostatic_hollow_3d.prm" --set "Geometry/Mesh file=/nonexistent.msh" "${SCENE_OUT[@]}"
row pipeline "missing data set" pipeline "$ROOT/tests/cli/pipeline_missing_data.prm" --dry-run
row pipeline "missing pipeline file" pipeline /nonexistent/p.prm --dry-run
row pipeline "unknown key" pipeline "$W/p_unknown.prm" --dry-run
row pipeline "unknown stage" pipeline "$W/p_stage.prm" --dry-run
row pipeline "bootstrap not a number" pipeline "$W/p_value.prm" --dry-run
row pipeline "bad process" pipeline "$W/p_process.prm" --dry-run
row pipeline "missing scene" pipeline "$W/p_scene.prm" --dry-run
row pipeline "missing model file" pipeline "$W/p_model.prm" --dry-run
row pipeline "override without '='" pipeline "$W/p_override.prm" --dry-run
row pipeline "output under a file" pipeline "$W/p_small.prm" --output "$W/notadir/results"
row "bench dem" "N = 0" bench dem --particles 0
row "bench dem" "unknown law" bench dem --law foo
row "bench dem" "bad process" bench dem --process 2:1
row "bench dem" "solid fraction 1.5" bench dem --solid-fraction 1.5
row "bench dem" "zero steps" bench dem --steps 0
row "bench dem" "negative threads" bench dem --threads -1
row "bench dem" "packing folder impossible (under a file)" bench dem --particles 50 --steps 1 --iterations 1 --packing "$W/notadir/p.h5"
row "bench material" "missing model" bench material --model /nonexistent.json
row "bench material" "negative updates" bench material --model "$PAPER" --updates -5
row "bench material" "zero fuzz increments" bench material --model "$PAPER" --updates 10 --stress-tests --fuzz 0 --tangent-samples 0
