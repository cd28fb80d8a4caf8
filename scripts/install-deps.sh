#!/usr/bin/env bash
# Installs the Debian packages mrsusp needs to build, test and draw figures
# (OpenMPI: the MPI mode of `mrsusp sweep`, optional in the build, tested by
# tests/cli_sweep.sh under mpirun).
# Idempotent: skips apt entirely when everything is already present.
set -eu
# The interfaces (issue 12): python3-dev and python3-numpy build the Python
# package, python3-pytest tests it; octave (octave-cli), liboctave-dev
# (mkoctfile) and fonts-freefont-otf (Octave draws text with it) build and
# test the MEX functions; man-db and groff-base render the man pages in
# their test.
pkgs="build-essential cmake pkg-config libgsl-dev libfftw3-dev libnlopt-dev \
libconfig-dev libmatio-dev zlib1g-dev libcsv-dev libcjson-dev libcmocka-dev gnuplot-nox \
python3-numpy python3-scipy clang libclang-rt-14-dev lcov valgrind \
libopenmpi-dev openmpi-bin \
python3-dev python3-pytest octave liboctave-dev fonts-freefont-otf man-db groff-base"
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
