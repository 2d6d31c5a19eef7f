#!/usr/bin/env bash
# Writes a checkpoint by a short run, then resumes it with another p_max: must be refused.
set -u
exe=$1; dir=$2
mkdir -p "$dir" && cd "$dir" && rm -f r.h5 r.h5.checkpoint
"$exe" dem run --particles 100 --max-steps 2 --strain-step 0.01 --quiet --output r.h5 || exit 0
cp r.h5 r.h5.checkpoint
"$exe" dem run --particles 100 --max-steps 2 --strain-step 0.01 --quiet --output r.h5 --pmax 3 --resume
