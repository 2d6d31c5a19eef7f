#!/usr/bin/env bash
# usage: kill_resume.sh <nanopress> <workdir>
# Kills a running `dem run` with SIGKILL once it has written a checkpoint, resumes it, and
# requires the resumed curve to equal an uninterrupted run's (every column but wall time).
# Checkpoints are written by rename, so the kill may follow their appearance at once. A machine
# fast enough to finish the run between checkpoint and kill gets a run twice as long, up to 3 times.
set -u
exe=$1; dir=$2
mkdir -p "$dir" && cd "$dir" || exit 1
steps=60
for attempt in 1 2 3; do
  rm -f a.* b.*
  opts=(dem run --process 0:0 --particles 200 --seed 4 --strain-step 0.004 --max-steps $steps --no-unload)
  "$exe" "${opts[@]}" --quiet --output b.h5 --csv b.csv --checkpoint-interval 0.2 &
  pid=$!
  for _ in $(seq 1 6000); do [ -e b.h5.checkpoint ] || [ -e b.h5 ] && break; sleep 0.01; done  # up to 60 s
  kill -9 $pid 2>/dev/null
  wait $pid 2>/dev/null
  if [ -e b.h5 ]; then
    echo "attempt $attempt: the run of $steps steps finished before it could be killed; doubling it"
    steps=$((2 * steps)); continue
  fi
  [ -e b.h5.checkpoint ] || { echo "no checkpoint was written within 60 s"; exit 1; }
  "$exe" "${opts[@]}" --quiet --output a.h5 --csv a.csv || { echo "uninterrupted run failed"; exit 1; }
  "$exe" "${opts[@]}" --output b.h5 --csv b.csv --resume > resume.log || { echo "resume failed"; exit 1; }
  grep -q "^resumed 'b.h5.checkpoint' at step" resume.log || { echo "the resume did not start from the checkpoint:"; head -3 resume.log; exit 1; }
  [ ! -e b.h5.checkpoint ] || { echo "checkpoint left behind after completion"; exit 1; }
  cut -d, -f1-19 a.csv > a.cut; cut -d, -f1-19 b.csv > b.cut
  if ! cmp -s a.cut b.cut; then echo "resumed curve differs:"; diff a.cut b.cut | head; exit 1; fi
  echo "ok: killed, $(head -1 resume.log), $(($(wc -l < a.csv) - 1)) steps identical"
  exit 0
done
echo "the run finished before the kill 3 times"; exit 1
