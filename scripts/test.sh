#!/usr/bin/env bash
# The README's test command: installs what is missing, builds the release and
# the sanitizer (ASan + UBSan) configurations, and runs the whole default test
# suite in both. Extra arguments are passed to ctest (e.g. -L slow, -R io).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
jobs=$(nproc 2>/dev/null || echo 2)
# The default run leaves out the long checks (label slow); a label asked for
# (-L slow) replaces that selection instead of meeting it empty.
sel=(-LE slow)
for a in "$@"; do
  case $a in -L | --label-regex | -L?* ) [ "$a" = "-LE" ] || sel=() ;; esac
done

# The release build also makes the Python package and the Octave MEX
# functions (ON: a missing tool is an error, not a silent skip) and runs
# their tests and the installed-tree test (tests/iface.cmake).
echo "== release build ==" >&2
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DMRS_STRICT_TESTS=ON -DMRS_PYTHON=ON \
  -DMRS_OCTAVE=ON >/dev/null
cmake --build build -j"$jobs"
ctest --test-dir build -j"$jobs" --output-on-failure "${sel[@]}" "$@"

echo "== sanitizer build (ASan + UBSan) ==" >&2
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DMRS_SANITIZE=ON -DMRS_STRICT_TESTS=ON >/dev/null
cmake --build build-asan -j"$jobs"
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir build-asan -j"$jobs" --output-on-failure "${sel[@]}" "$@"

# Issue 6 in the test command: the library's no-exit/abort contract, a bounded
# fuzzing run of every harness (MRS_FUZZ_SECONDS each, 8 by default here;
# scripts/reliability.sh alone runs 30 and adds the full valgrind step, -O0/-O2
# and coverage), the corpus replay under the sanitizers, and valgrind on the
# simulator's inner loop (which the sanitizer build leaves to UBSan).
echo "== reliability: contract, fuzz, replay, valgrind-sim ==" >&2
MRS_REL_BUILD=build MRS_FUZZ_SECONDS=${MRS_FUZZ_SECONDS:-8} scripts/reliability.sh contract fuzz replay valgrind-sim
