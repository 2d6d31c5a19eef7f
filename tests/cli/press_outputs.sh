#!/usr/bin/env bash
# usage: press_outputs.sh <nanopress> <workdir> <repo> <scene.prm> [--set ...]
# Runs a scene through the command line, checks the CSV columns and the field files, and turns
# the CSV into the PNG plots with scripts/plot_press.py.
set -eu
exe=$1; dir=$2; repo=$3; scene=$4; shift 4
mkdir -p "$dir" && cd "$dir"
rm -rf out
"$exe" press "$scene" --set "Scene/Output directory=out" --set "Solver/Verbosity=0" "$@"
name=$(sed -n 's/^ *set Output name *= *//p' "$scene" | head -1)
header=$(head -1 "out/$name.csv")
for col in step phase top_force bottom_force punch_pressure density min_density max_density p_x p_y p_z p tau newton_iterations cuts; do
  grep -q "\(^\|,\)$col\(,\|$\)" <<<"$header" || { echo "missing column $col"; exit 1; }
done
for f in "$name.pvd" "${name}_field.csv" "${name}_newton.log"; do
  [ -s "out/$f" ] || { echo "missing out/$f"; exit 1; }
done
/usr/bin/python3 "$repo/scripts/plot_press.py" "out/$name"
for f in "${name}_pressure_density.png" "${name}_density_field.png"; do
  [ -s "out/$f" ] || { echo "missing out/$f"; exit 1; }
done
# a die pushed out (the default ejection) has its ejection force curve
if grep -q ",eject," "out/$name.csv" && ! grep -q "Eject by=opening" <<<"$*"; then
  [ -s "out/${name}_ejection.png" ] || { echo "missing out/${name}_ejection.png"; exit 1; }
fi
echo "ok: $(($(wc -l < "out/$name.csv") - 1)) increments"
