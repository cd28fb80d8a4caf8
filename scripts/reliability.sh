#!/usr/bin/env bash
# Reliability checks of issue 6 (the CI part). Steps, each timed:
#  1. contract  release build; `nm -u` on every object of libmrsusp.a: none may
#               refer to a symbol that ends the process or prints on the
#               terminal (list below); fprintf/fputs/fwrite to a FILE the
#               caller passes in, and snprintf, are allowed.
#  2. fuzz      libFuzzer harnesses (clang, ASan + UBSan; fuzz/build.sh), each
#               for MRS_FUZZ_SECONDS (default 30) from the committed corpus;
#               a crash, leak or sanitizer report fails the step and leaves
#               the input in build-fuzz/findings/<format>/ (add it to
#               fuzz/corpus/<format>/ as a regression input once fixed).
#  3. replay    the committed corpus through every harness under ASan + UBSan
#               (the libFuzzer binaries run each file once).
#  4. valgrind  memcheck (definite leaks and errors fail) on test_params, the
#               malformed-file suite, the corpus replays, and a short simulate
#               + identify through the CLI.
#  4b. valgrind-sim  memcheck of the simulator's inner loop alone (the code
#               the sanitizer build compiles without ASan: src/sim/fast.c,
#               integrators.c, src/model/vehicle.c), with the fast and the
#               rk4 integrators through the CLI; part of the test command.
#  5. o0-vs-o2  the same simulate + identify built -O0 (the coverage build)
#               and -O2 (the release build): every number within 1e-9 of its
#               column's largest magnitude (relative), and NaN/Inf nowhere.
#  6. coverage  scripts/coverage.sh: >= 90 % line coverage of each parser.
# Usage: scripts/reliability.sh [STEP...]   (default: all steps, in order)
set -uo pipefail
cd "$(dirname "$0")/.."
SECS=${MRS_FUZZ_SECONDS:-30}
jobs=$(nproc 2>/dev/null || echo 2)
REL=${MRS_REL_BUILD:-build-rel}
FUZZ=${MRS_FUZZ_BUILD:-build-fuzz}
COV=${MRS_COV_BUILD:-build-cov}
export LSAN_OPTIONS=suppressions=$PWD/fuzz/lsan.supp
# A huge request (matio trusts sizes in a corrupt header) returns NULL as in
# production, instead of ASan's allocation-size-too-big report; mrsusp and
# matio must handle that NULL (fuzz/corpus/mat/regress_matio_huge_calloc.mat).
export ASAN_OPTIONS=${ASAN_OPTIONS:+$ASAN_OPTIONS:}allocator_may_return_null=1
steps=${*:-contract fuzz replay valgrind o0-vs-o2 coverage}
failed=""
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT

log() { echo "reliability: $*" >&2; }

build_release() {
  # An existing build tree (e.g. the test command's `build`) is reused as it is.
  { [ -f "$REL/CMakeCache.txt" ] ||
    cmake -S . -B "$REL" -DCMAKE_BUILD_TYPE=Release -DCMAKE_C_FLAGS_RELEASE="-O2 -DNDEBUG" >/dev/null; } &&
    cmake --build "$REL" -j"$jobs" --target mrsusp mrsusp_cli test_params test_reliability_malformed \
      replay_fuzz_csv replay_fuzz_mat replay_fuzz_params replay_fuzz_cli >/dev/null
}

step_contract() {
  build_release || return 1
  # Forbidden: ending the process, assert, the stdout/stderr streams by name,
  # the stdout printing family, perror and the err/warn family.
  local bad='^(exit|_exit|_Exit|quick_exit|abort|__assert_fail|__assert_perror_fail|__assert|stdout|stderr|printf|vprintf|__printf_chk|__vprintf_chk|puts|putchar|putchar_unlocked|perror|psignal|psiginfo|err|errx|verr|verrx|warn|warnx|vwarn|vwarnx|error|error_at_line)$'
  local hits
  hits=$(nm -u -A "$REL/libmrsusp.a" 2>/dev/null | awk '{print $1, $NF}' | sed 's|^.*libmrsusp.a:||' |
         awk -v re="$bad" '$2 ~ re')
  local n
  n=$(ar t "$REL/libmrsusp.a" | wc -l)
  if [ -n "$hits" ]; then
    log "contract: FORBIDDEN symbols referenced:"; echo "$hits" >&2; return 1
  fi
  log "contract: $n objects of libmrsusp.a, none refers to exit/abort/assert/stdout/stderr/printf/puts/perror"
}

fuzz_one() {
  local f=$1 ml
  case $f in csv) ml=4096;; mat) ml=8192;; params) ml=2048;; cli) ml=1024;; esac
  mkdir -p "$FUZZ/findings/$f" "$T/new_$f"
  "$FUZZ/fuzz_$f" -dict="fuzz/$f.dict" -max_len=$ml -timeout=10 -rss_limit_mb=2048 \
    -max_total_time="$SECS" -close_fd_mask=3 -print_final_stats=1 \
    -artifact_prefix="$FUZZ/findings/$f/" "$T/new_$f" "fuzz/corpus/$f" >"$T/fuzz_$f.log" 2>&1
  echo $? >"$T/fuzz_$f.rc"
}

step_fuzz() {
  fuzz/build.sh "$FUZZ" || return 1
  local rc=0
  # One harness per core at a time.
  local running=0
  for f in csv mat params cli; do
    fuzz_one "$f" &
    running=$((running + 1))
    if [ "$running" -ge "$jobs" ]; then wait -n; running=$((running - 1)); fi
  done
  wait
  for f in csv mat params cli; do
    local r execs found
    r=$(cat "$T/fuzz_$f.rc")
    execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$T/fuzz_$f.log")
    found=$(ls "$FUZZ/findings/$f" 2>/dev/null | wc -l)
    log "fuzz: $f: ${execs:-?} executions in ${SECS} s, exit $r, $found finding(s) in $FUZZ/findings/$f"
    if [ "$r" -ne 0 ]; then
      grep -m3 -E 'ERROR|SUMMARY' "$T/fuzz_$f.log" >&2
      rc=1
    fi
  done
  return $rc
}

step_replay() {
  [ -x "$FUZZ/fuzz_csv" ] || fuzz/build.sh "$FUZZ" || return 1
  local rc=0
  for f in csv mat params cli; do
    local n
    n=$(ls "fuzz/corpus/$f" | wc -l)
    if "$FUZZ/fuzz_$f" -runs=1 -close_fd_mask=3 fuzz/corpus/$f/* >"$T/replay_$f.log" 2>&1; then
      log "replay: $f: $n corpus inputs, no sanitizer report"
    else
      log "replay: $f: FAILED"; grep -m3 -E 'ERROR|SUMMARY' "$T/replay_$f.log" >&2; rc=1
    fi
  done
  return $rc
}

step_valgrind() {
  command -v valgrind >/dev/null || { log "valgrind: not installed (apt-get install valgrind)"; return 1; }
  build_release || return 1
  local VG="valgrind -q --error-exitcode=99 --leak-check=full --errors-for-leak-kinds=definite --show-leak-kinds=definite"
  local rc=0
  run_vg() {
    local name=$1; shift
    if $VG "$@" >"$T/vg.out" 2>"$T/vg.err"; then log "valgrind: $name: clean"
    else log "valgrind: $name: FAILED"; grep -m10 '==' "$T/vg.err" >&2; rc=1; fi
  }
  run_vg test_params "$REL/test_params"
  run_vg malformed-suite "$REL/test_reliability_malformed"
  run_vg replay-csv "$REL/replay_fuzz_csv" fuzz/corpus/csv
  run_vg replay-params "$REL/replay_fuzz_params" fuzz/corpus/params
  run_vg simulate "$REL/mrsusp" simulate --protocol hold --hold 3 --settle 0.5 --fs 1000 --seed 4 -o "$T/vg.csv"
  run_vg identify "$REL/mrsusp" identify "$T/vg.csv" --window-length 2 --nperseg 256 --no-figures -o "$T/vg_id"
  return $rc
}

step_valgrind_sim() {
  command -v valgrind >/dev/null || { log "valgrind-sim: not installed (apt-get install valgrind)"; return 1; }
  build_release || return 1
  local VG="valgrind -q --error-exitcode=99 --leak-check=full --errors-for-leak-kinds=definite --show-leak-kinds=definite"
  local rc=0 integ
  for integ in fast rk4; do
    if $VG "$REL/mrsusp" simulate --protocol hold --hold 1 --settle 0.2 --fs 1000 --seed 4 \
         --integrator "$integ" -o "$T/vgs_$integ.csv" >"$T/vg.out" 2>"$T/vg.err"; then
      log "valgrind-sim: $integ: clean"
    else log "valgrind-sim: $integ: FAILED"; grep -m10 '==' "$T/vg.err" >&2; rc=1; fi
  done
  return $rc
}

step_o0_vs_o2() {
  build_release || return 1
  cmake -S . -B "$COV" -DCMAKE_BUILD_TYPE=Debug -DMRS_COVERAGE=ON >/dev/null &&
    cmake --build "$COV" -j"$jobs" --target mrsusp_cli >/dev/null || return 1
  local args=(simulate --protocol hold --hold 12 --settle 1 --fs 1000 --seed 11 --noise-force 1)
  mkdir -p "$T/o2" "$T/o0"
  (cd "$T/o2" && "$OLDPWD/$REL/mrsusp" "${args[@]}" -o rec.csv 2>/dev/null &&
     "$OLDPWD/$REL/mrsusp" identify rec.csv --window-length 10 --no-figures -o id 2>/dev/null) || return 1
  (cd "$T/o0" && "$OLDPWD/$COV/mrsusp" "${args[@]}" -o rec.csv 2>/dev/null &&
     "$OLDPWD/$COV/mrsusp" identify rec.csv --window-length 10 --no-figures -o id 2>/dev/null) || return 1
  /usr/bin/python3 - "$T/o2" "$T/o0" <<'PY'
import math, sys
a_dir, b_dir = sys.argv[1], sys.argv[2]
TOL = 1e-9
def table(path):
    rows, names = [], None
    for line in open(path):
        if line.startswith("#") or not line.strip():
            continue
        if names is None:
            names = line.strip().split(","); continue
        rows.append([float(x) for x in line.strip().split(",")])
    return names, rows
worst, where, ok = 0.0, "", True
for f in ("rec.csv", "id/frf.csv"):
    na, ra = table(f"{a_dir}/{f}"); nb, rb = table(f"{b_dir}/{f}")
    if na != nb or len(ra) != len(rb):
        print(f"o0-vs-o2: {f}: different shape"); sys.exit(1)
    for j, name in enumerate(na):
        col_a = [r[j] for r in ra]; col_b = [r[j] for r in rb]
        if not all(math.isfinite(x) for x in col_a + col_b):
            print(f"o0-vs-o2: {f}: non-finite value in {name}"); ok = False
        scale = max(max(abs(x) for x in col_a), 1e-300)
        d = max(abs(x - y) for x, y in zip(col_a, col_b)) / scale
        if d > worst:
            worst, where = d, f"{f}:{name}"
        if d > TOL:
            ok = False
print(f"o0-vs-o2: largest relative difference {worst:.3g} ({where or 'none'}); tolerance {TOL:g}")
sys.exit(0 if ok else 1)
PY
}

step_coverage() { scripts/coverage.sh "$COV"; }

for s in $steps; do
  t0=$(date +%s)
  fn="step_${s//-/_}"
  if ! declare -F "$fn" >/dev/null; then log "unknown step '$s'"; exit 2; fi
  if "$fn"; then st=ok; else st=FAILED; failed="$failed $s"; fi
  log "== $s: $st in $(( $(date +%s) - t0 )) s"
done
if [ -n "$failed" ]; then log "FAILED:$failed"; exit 1; fi
log "all steps passed"
