#!/usr/bin/env bash
# usage: campaign.sh <nanopress> <workdir>
# A tiny campaign on two MPI ranks: every run completes once, a rerun skips them all, the
# average has the realizations it should, and a campaign killed with SIGKILL in the middle of a
# run resumes (stale lock taken over, run resumed from its checkpoint) to the same curves.
set -u
exe=$1; dir=$2
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
rm -rf "$dir" && mkdir -p "$dir" && cd "$dir" || exit 1
write_prm() {  # <file> <output dir>
  cat > "$1" <<PRM
set processes = 1:1, 0:1
set realizations = 2
set output directory = $2
set work directory = $2/work
subsection dem run
  set particles = 100
  set pmax = 0.5
  set strain step = 0.002
  set checkpoint interval = 0.2
end
PRM
}
write_prm a.prm a
mpirun -np 2 "$exe" dem campaign a.prm > a.log 2>&1 || { echo "campaign failed:"; cat a.log; exit 1; }
[ "$(ls a/runs/*.csv.gz | wc -l)" -eq 4 ] || { echo "expected 4 run curves"; ls a/runs; exit 1; }
for f in a/kx1_ky1.csv a/kx0_ky1.csv a/dem.h5 a/README.md; do [ -s "$f" ] || { echo "missing $f"; exit 1; }; done
starts=$(grep -c "start" a.log)
[ "$starts" -eq 4 ] || { echo "expected 4 runs started, got $starts"; cat a.log; exit 1; }

mpirun -np 2 "$exe" dem campaign a.prm > again.log 2>&1 || { echo "rerun failed"; cat again.log; exit 1; }
if grep -q "start" again.log; then echo "a completed run was run again:"; cat again.log; exit 1; fi
grep -q "campaign complete" again.log || { echo "rerun did not average"; cat again.log; exit 1; }

# every averaged row has 2 realizations; the row at p_max (last load row) has p_z = 0.5 within 1e-9
python3 - <<'PY' || exit 1
import csv, sys
rows = list(csv.DictReader(open("a/kx1_ky1.csv")))
assert all(r["realizations"] == "2" for r in rows), "realizations"
load = [r for r in rows if r["phase"] == "load"]
assert abs(float(load[-1]["p_z"]) - 0.5) < 1e-9, load[-1]["p_z"]
assert rows[-1]["phase"] == "unload" and abs(float(rows[-1]["p_z"])) < 1e-9
assert all(float(r["p_z_sem"]) >= 0 for r in rows[1:])
print("ok: averaged rows", len(rows))
PY

# kill a one-rank campaign during its first run, then resume it
write_prm b.prm b
"$exe" dem campaign b.prm > b1.log 2>&1 &
pid=$!
for _ in $(seq 1 6000); do ls b/work/*.checkpoint > /dev/null 2>&1 && break; sleep 0.01; done
kill -9 $pid; wait $pid 2>/dev/null
ls b/work/*.lock > /dev/null 2>&1 || { echo "no lock left by the killed campaign (finished too early?)"; exit 1; }
"$exe" dem campaign b.prm > b2.log 2>&1 || { echo "resumed campaign failed:"; cat b2.log; exit 1; }
for f in a/runs/*.csv.gz; do
  g=b/runs/$(basename "$f")
  cmp -s <(zcat "$f" | cut -d, -f1-19) <(zcat "$g" | cut -d, -f1-19) || { echo "$g differs from $f"; exit 1; }
done
echo "ok: campaign ran 4 runs on 2 ranks, skipped them on rerun, and a killed campaign resumed to identical curves"
