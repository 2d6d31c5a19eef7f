#!/usr/bin/env bash
# usage: tiny_run.sh <nanopress> <workdir>
# A few steps of a small run through the command line and an input file; checks the CSV
# header contract and that the HDF5 file exists and the checkpoint is gone.
set -eu
exe=$1; dir=$2
mkdir -p "$dir" && cd "$dir"
cat > tiny.toml <<'TOML'
process = "0:0.5"
particles = 200
seed = 3
strain-step = 0.01
max-steps = 4
quiet = true
TOML
"$exe" dem run --input tiny.toml --output tiny.h5 --csv tiny.csv
header=$(head -1 tiny.csv)
for col in step phase density p_x p_y p_z p tau dp_x_ela dp_y_ela dp_z_ela coordination bonded_fraction iterations residual; do
  grep -q "\(^\|,\)$col\(,\|$\)" <<<"$header" || { echo "missing column $col in: $header"; exit 1; }
done
rows=$(($(wc -l < tiny.csv) - 1))
[ "$rows" -eq 5 ] || { echo "expected 5 rows (initial + 4 steps), got $rows"; exit 1; }
[ -s tiny.h5 ] || { echo "no HDF5 file"; exit 1; }
[ ! -e tiny.h5.checkpoint ] || { echo "checkpoint left behind"; exit 1; }
echo "ok: $rows rows, header $header"
