#!/usr/bin/env bash
# Installs every Debian 12 package nanopress needs to build, test and run.
# Idempotent: apt-get skips what is already installed. Run as root.
set -euo pipefail

packages=(
  build-essential cmake pkg-config git
  libeigen3-dev            # small dense algebra
  libhdf5-openmpi-dev      # HDF5 results; the OpenMPI build, the one deal.II links (docs/architecture)
  hdf5-tools               # h5dump/h5ls for inspecting results
  libopenmpi-dev openmpi-bin   # DEM campaigns across ranks; deal.II's MPI
  zlib1g-dev               # gzip-compressed campaign curves
  python3-matplotlib python3-numpy  # PNG figures (calibration, pressing, reports)
  catch2                   # unit tests (Catch2 2.13)
  libcli11-dev             # the nanopress command line
  nlohmann-json3-dev       # JSON settings in run files, model files
  python3                  # benchmark and report scripts (standard library only)
  libdeal.ii-dev           # fem/: deal.II 9.4 (MPI, p4est, Trilinos) for nanopress press
  chromium                 # headless check that the pipeline report renders (tests)
  clang libclang-rt-14-dev # fuzz/: libFuzzer targets and their sanitizers (scripts/fuzz.sh; not needed to build or test)
  valgrind                 # benchmarks/material_instructions.py: instruction counts (not needed to build or test)
)

if [ "$(id -u)" -ne 0 ]; then
  echo "install-deps.sh: run as root (apt-get needs it)" >&2
  exit 1
fi

export DEBIAN_FRONTEND=noninteractive
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps.sh: all ${#packages[@]} packages already installed"
  exit 0
fi
apt-get update
apt-get install -y --no-install-recommends "${missing[@]}"
