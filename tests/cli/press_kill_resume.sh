#!/usr/bin/env bash
# usage: press_kill_resume.sh <nanopress> <workdir> <scene.prm> [--set ...]
# Kills a running `press` with SIGKILL once it has written a checkpoint, resumes it with --resume,
# and requires the outputs to equal an uninterrupted run's: every column of <name>.csv but
# wall_time, and the wall profile and both field files byte for byte. On 1 rank it is killed
# twice (in the load phase, then the resumed run again in unloading or ejection); then once on
# 2 MPI ranks. Also: the note when a checkpoint exists, --resume without one, another rank count.
# A run that finishes (successfully) before the poll sees its checkpoint (a loaded machine: the
# scene takes half a second, its unloading and ejection a tenth) is not a failure of the product:
# that rank count's part is redone with every phase twice as long (strain and ejection increments
# halved, unloading increments doubled), up to three times (CI failed once that way).
set -u
exe=$1; dir=$2; scene=$3; shift 3
mkdir -p "$dir" && cd "$dir" && rm -rf a b a2 b2 none
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
mpi=(mpirun --allow-run-as-root --bind-to none -np 2)
name=$(sed -n 's/^ *set Output name *= *//p' "$scene" | head -1)
opts=(press "$scene" --set "Solver/Verbosity=0" --set "Scene/Write vtu=false" --set "Checkpoint/Every increments=5" "$@")
off=(--set "Checkpoint/Every increments=0" --set "Checkpoint/Interval=0")  # the reference: no checkpoints

descendants() { local c; for c in $(ps -o pid= --ppid "$1"); do descendants "$c"; echo "$c"; done; }
# run_and_kill <output dir> <min step> <command...>: starts the command, and once the checkpoint
# metadata names a step >= min kills it and all its processes (the MPI ranks first) with SIGKILL
run_and_kill() {
  local out=$1 min=$2 step=; shift 2
  "$@" > "$out.log" 2>&1 &
  local pid=$!
  for _ in $(seq 1 3000); do  # up to 60 s on a loaded machine
    step=$(sed -n 's/^step //p' "$out/$name.checkpoint/metadata.txt" 2>/dev/null)
    [ -n "$step" ] && [ "$step" -ge "$min" ] && break
    kill -0 $pid 2>/dev/null || break
    sleep 0.02
  done
  kill -9 $(descendants $pid) $pid 2>/dev/null
  wait $pid 2>/dev/null
  local status=$?
  [ -e "$out/$name.checkpoint/metadata.txt" ] || { echo "$out: no checkpoint before the kill"; cat "$out.log"; exit 1; }
  if [ -e "$out/$name.csv" ]; then
    # a failed solve also writes its CSV (and keeps its checkpoint): only a clean finish is a retry
    [ $status -eq 0 ] || { echo "$out: the run failed (exit $status) before the kill"; cat "$out.log"; exit 1; }
    echo "$out: the run finished before it could be killed: again, longer"
    return 2
  fi
  echo "$out: killed with the checkpoint of step $step in place"
}
# same <reference dir> <resumed dir>: the outputs agree (all CSV columns but the last, wall_time)
same() {
  [ ! -e "$2/$name.checkpoint" ] || { echo "$2: checkpoint left behind after completion"; exit 1; }
  cut -d, -f1-29 "$1/$name.csv" > "$1.cut"; cut -d, -f1-29 "$2/$name.csv" > "$2.cut"
  [ "$(head -1 "$1/$name.csv" | cut -d, -f30)" = wall_time ] || { echo "column 30 is not wall_time"; exit 1; }
  cmp -s "$1.cut" "$2.cut" || { echo "$2: resumed curve differs:"; diff "$1.cut" "$2.cut" | head; exit 1; }
  for f in _wall.csv _field.csv _maxload_field.csv; do
    cmp -s "$1/$name$f" "$2/$name$f" || { echo "$2: $name$f differs"; exit 1; }
  done
  echo "$2: $(($(wc -l < "$1/$name.csv") - 1)) increments identical to the uninterrupted run"
}
expect_fail() {  # <regex> <command...>
  local pattern=$1 out rc; shift
  out=$("$@" 2>&1); rc=$?
  [ $rc -ne 0 ] || { echo "expected a failure: $*"; exit 1; }
  grep -Eq -- "$pattern" <<<"$out" || { echo "exit $rc but no /$pattern/ in:"; echo "$out"; exit 1; }
}

# --- 1 rank
one_rank() {  # <extra press arguments...>
  rm -rf a b none
  local o=("${opts[@]}" "$@")
  "$exe" "${o[@]}" "${off[@]}" --set "Scene/Output directory=a" > a.log 2>&1 || { echo "uninterrupted run failed"; cat a.log; exit 1; }
  first_unload=$(awk -F, 'NR > 1 && $2 != "load" { print $1; exit }' "a/$name.csv")
  [ -n "$first_unload" ] || { echo "the scene has no unloading"; exit 1; }
  local b=("${o[@]}" --set "Scene/Output directory=b")
  run_and_kill b 10 "$exe" "${b[@]}" || return $?
  # without --resume: a note says how to resume (this quick run of another target writes nothing)
  out=$("$exe" "${b[@]}" "${off[@]}" --set "Loading/Target pressure=0.02" --set "Loading/Unload=false" \
        --set "Scene/Write csv=false" --set "Solver/Log=false" 2>&1) || { echo "$out"; exit 1; }
  grep -q "holds a checkpoint of step .* run the same command with --resume" <<<"$out" || { echo "no note: $out"; exit 1; }
  run_and_kill b "$first_unload" "$exe" "${b[@]}" --resume || return $?
  grep -q "resuming from step" b.log || { echo "the resumed run did not say so"; cat b.log; exit 1; }
  "$exe" "${b[@]}" --resume > b.log 2>&1 || { echo "resume failed"; cat b.log; exit 1; }
  from=$(sed -n 's/.*resuming from step \([0-9]*\).*/\1/p' b.log)
  [ "${from:-0}" -ge "$first_unload" ] || { echo "resumed from step '$from', not in unloading (>= $first_unload)"; exit 1; }
  same a b
  expect_fail "no checkpoint to resume" "$exe" "${o[@]}" --set "Scene/Output directory=none" --resume
}

# --- 2 MPI ranks
two_ranks() {  # <extra press arguments...>
  rm -rf a2 b2
  local o=("${opts[@]}" "$@")
  "${mpi[@]}" "$exe" "${o[@]}" "${off[@]}" --set "Scene/Output directory=a2" > a2.log 2>&1 || { echo "2-rank run failed"; cat a2.log; exit 1; }
  local b2=("${o[@]}" --set "Scene/Output directory=b2")
  run_and_kill b2 10 "${mpi[@]}" "$exe" "${b2[@]}" || return $?
  expect_fail "written by 2 MPI rank\(s\), this run has 1: resuming requires the same number of ranks" "$exe" "${b2[@]}" --resume
  "${mpi[@]}" "$exe" "${b2[@]}" --resume > b2.log 2>&1 || { echo "2-rank resume failed"; cat b2.log; exit 1; }
  same a2 b2
}

# value <Section/Entry>: the last --set of it in "$@", else the scene file's, else the default
value() {
  local v entry=${1#*/}
  v=$(printf '%s\n' "$@" | sed -n "s|^$1=||p" | tail -1)
  [ -n "$v" ] || v=$(sed -n "s/^ *set $entry *= *\([^ #]*\).*/\1/p" "$scene" | tail -1)
  [ -n "$v" ] || v=$("$exe" press "$scene" --print-parameters | sed -n "s/^ *set $entry *= *\([^ #]*\).*/\1/p" | head -1)
  echo "$v"
}
inc=$(value "Loading/Strain increment" "$@") unl=$(value "Loading/Unload increments" "$@")
ej=$(value "Loading/Eject increment" "$@")
for part in one_rank two_ranks; do
  rc=2 k=1
  for attempt in 1 2 3 4; do
    if [ $attempt -eq 1 ]; then "$part"; else
      "$part" --set "Loading/Strain increment=$(awk -v x="$inc" -v k=$k 'BEGIN { print x / k }')" \
              --set "Loading/Unload increments=$((unl * k))" \
              --set "Loading/Eject increment=$(awk -v x="$ej" -v k=$k 'BEGIN { print x / k }')"
    fi
    rc=$?
    [ $rc -eq 2 ] || break
    k=$((k * 2))
  done
  [ $rc -eq 0 ] || { echo "$part: every run finished before it could be killed"; exit 1; }
done
echo "ok: killed and resumed on 1 rank (twice) and on 2 ranks, results identical"
