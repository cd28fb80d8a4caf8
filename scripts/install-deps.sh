#!/usr/bin/env bash
# Installs the Debian packages mrsusp needs to build, test and draw figures
# (OpenMPI: the MPI mode of `mrsusp sweep`, optional in the build, tested by
# tests/cli_sweep.sh under mpirun).
# Idempotent: skips apt entirely when everything is already present.
set -eu
pkgs="build-essential cmake pkg-config libgsl-dev libfftw3-dev libnlopt-dev \
libconfig-dev libmatio-dev libcsv-dev libcjson-dev libcmocka-dev gnuplot-nox \
python3-numpy python3-scipy clang libclang-rt-14-dev lcov valgrind \
libopenmpi-dev openmpi-bin"
missing=""
for p in $pkgs; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
if [ -n "$missing" ]; then
  echo "install-deps: installing:$missing" >&2
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends $missing >/dev/null
fi
