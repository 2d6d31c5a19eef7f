#!/usr/bin/env bash
# usage: kill_resume.sh <nanopress> <workdir>
# Kills a running `dem run` with SIGKILL once it has written a checkpoint, resumes it, and
# requires the resumed curve to equal an uninterrupted run's (every column but wall time).
set -u
exe=$1; dir=$2
mkdir -p "$dir" && cd "$dir" && rm -f a.* b.*
opts=(dem run --process 0:0 --particles 200 --seed 4 --strain-step 0.004 --max-steps 60 --no-unload --quiet)
"$exe" "${opts[@]}" --output a.h5 --csv a.csv || { echo "uninterrupted run failed"; exit 1; }

"$exe" "${opts[@]}" --output b.h5 --csv b.csv --checkpoint-interval 0.2 &
pid=$!
for _ in $(seq 1 1200); do [ -e b.h5.checkpoint ] && break; sleep 0.05; done  # up to 60 s on a loaded machine
sleep 0.3
kill -9 $pid 2>/dev/null
wait $pid 2>/dev/null
[ -e b.h5.checkpoint ] || { echo "no checkpoint was written before the kill"; exit 1; }
[ ! -e b.h5 ] || { echo "the run finished before it could be killed: make it longer"; exit 1; }
"$exe" "${opts[@]}" --output b.h5 --csv b.csv --resume || { echo "resume failed"; exit 1; }
[ ! -e b.h5.checkpoint ] || { echo "checkpoint left behind after completion"; exit 1; }
cut -d, -f1-19 a.csv > a.cut; cut -d, -f1-19 b.csv > b.cut
if ! cmp -s a.cut b.cut; then echo "resumed curve differs:"; diff a.cut b.cut | head; exit 1; fi
echo "ok: killed, resumed, $(($(wc -l < a.csv) - 1)) steps identical"
