#!/usr/bin/env bash
# Reliability of the command line (issue 6). $1 is the mrsusp binary.
#  1. every malformed case of tests/fixtures/malformed/ through the CLI:
#     identify (CSV, MAT), params (parameter files; a sample of them through
#     simulate, fit, load-study, reproduce and damper): exit 1 or 2,
#     one line on stderr with the file name and the expected fragment, no
#     output file or folder, no temporary file;
#  2. numerical faults: huge gains and stiffnesses, max steps, a record too
#     short for the spectral settings: a clear error naming the time and
#     state component (or the window), no file; successful results hold no
#     NaN/Inf;
#  3. output safety: SIGINT 0.5 s into a long simulate exits 130 and leaves
#     nothing; an unwritable folder; a full disk (a 64 KiB tmpfs; skipped
#     with a message where mount is not permitted) -> clear error, no file;
#  4. determinism: the same command twice gives byte-identical files
#     (simulate CSV, identify frf.csv and summary.json).
set -u
BIN=${1:?usage: cli_reliability.sh path/to/mrsusp}
BIN=$(cd "$(dirname "$BIN")" && pwd)/$(basename "$BIN")
M=tests/fixtures/malformed
. "$(dirname "$0")/cli_lib.sh"
MOUNTS=()
cleanup() { # the tmpfs mounts of section 3 first, then cli_lib's folder
  for m in "${MOUNTS[@]}"; do umount "$m" 2>/dev/null; done
  rm -rf "$T"
}
trap cleanup EXIT

# run_fail NAME FRAGMENT OUTPUT_PATH -- command...: non-zero exit (1 or 2),
# one stderr line with FRAGMENT, OUTPUT_PATH absent, no *.tmp under $T.
run_fail() {
  local name=$1 frag=$2 out=$3; shift 4
  "$@" >"$T/stdout" 2>"$T/stderr"
  local rc=$?
  if [ "$rc" -ne 1 ] && [ "$rc" -ne 2 ]; then bad "$name: exit $rc: $(head -c 300 "$T/stderr")"; return; fi
  if [ "$(wc -l <"$T/stderr")" -ne 1 ]; then bad "$name: not one line on stderr: $(head -c 300 "$T/stderr")"; return; fi
  if ! grep -qF -- "$frag" "$T/stderr"; then bad "$name: stderr lacks '$frag': $(cat "$T/stderr")"; return; fi
  if [ -e "$out" ]; then bad "$name: output '$out' exists"; rm -rf "$out"; return; fi
  if find "$T" -name '*.tmp' | grep -q .; then bad "$name: temporary file left: $(find "$T" -name '*.tmp')"; return; fi
  ok
}

no_nonfinite() { # FILE...: no nan/inf token in text result files
  for f in "$@"; do
    if grep -qiE '(^|[^A-Za-z_])[-+]?(nan|inf|infinity)([^A-Za-z_]|$)' "$f"; then
      bad "non-finite value in $f: $(grep -iE -m1 '(^|[^A-Za-z_])[-+]?(nan|inf)' "$f" | head -c 200)"
    else ok; fi
  done
}

# --- 1. malformed files through the CLI ------------------------------------
n_rec=0
for f in "$M"/csv/*.csv "$M"/mat/*.mat; do
  frag=$(head -n1 "${f%.*}.expect")
  run_fail "identify $f" "mrsusp identify: $f" "$T/out" -- "$BIN" identify "$f" -o "$T/out"
  grep -qF -- "$frag" "$T/stderr" || bad "identify $f: stderr lacks '$frag': $(cat "$T/stderr")"
  n_rec=$((n_rec + 1))
done
n_par=0
for f in "$M"/params/*.cfg; do
  frag=$(head -n1 "${f%.*}.expect")
  run_fail "params $f" "$f" "$T/p.cfg" -- "$BIN" params --params "$f" -o "$T/p.cfg"
  grep -qF -- "$frag" "$T/stderr" || bad "params $f: stderr lacks '$frag': $(cat "$T/stderr")"
  # the other commands read parameter files through the same loader, each
  # before its computation and before creating -o: a sample, every 6th case
  # for simulate and one case in 12 for each of the others
  case $((n_par % 12)) in
    0|6) run_fail "simulate --params $f" "$frag" "$T/r.csv" -- "$BIN" simulate --params "$f" -o "$T/r.csv" ;;
    1) run_fail "fit --params $f" "$frag" "$T/ft" -- "$BIN" fit fuzz/corpus/csv/simulated.csv --params "$f" -o "$T/ft" ;;
    3) run_fail "load-study --params $f" "$frag" "$T/ls" -- "$BIN" load-study --params "$f" -o "$T/ls" ;;
    5) run_fail "reproduce --params $f" "$frag" "$T/rp" -- "$BIN" reproduce --quick --params "$f" -o "$T/rp" ;;
    8) run_fail "damper loops --params $f" "$frag" "$T/dm" -- "$BIN" damper loops --params "$f" -o "$T/dm" ;;
    10) run_fail "damper modulation --params $f" "$frag" "$T/dm" -- "$BIN" damper modulation --params "$f" -o "$T/dm" ;;
  esac
  n_par=$((n_par + 1))
done
# A list of the wrong length in a file is a bad file (exit 1), not a usage error.
"$BIN" params --params "$M/params/list_too_short.cfg" -o "$T/p.cfg" >/dev/null 2>&1
rc=$?
[ "$rc" -eq 1 ] && ok || bad "wrong-length list in a file: exit $rc, expected 1"
"$BIN" params --set 'bw_gamma=[1,2,3]' -o "$T/p.cfg" >/dev/null 2>&1
rc=$?
[ "$rc" -eq 2 ] && ok || bad "wrong-length list in --set: exit $rc, expected 2"
echo "cli_reliability: $n_rec malformed recordings, $n_par malformed parameter files" >&2

# --- 2. numerical faults ------------------------------------------------------
SIM=(simulate --protocol hold --hold 1 --settle 0.5 --fs 1000 --seed 2)
run_fail "huge Bouc-Wen gain" "integration failed at t = " "$T/nf.csv" -- "$BIN" "${SIM[@]}" --set bw_gamma_1=1e12 -o "$T/nf.csv"
grep -qE 'state component [A-Za-z_]+ \(X\[[0-9]+\]\)' "$T/stderr" && ok || bad "huge gain: no state component: $(cat "$T/stderr")"
run_fail "huge tire stiffness" "integration failed at t = " "$T/nf.csv" -- "$BIN" "${SIM[@]}" --set k_t=1e15 -o "$T/nf.csv"
grep -q 'state component' "$T/stderr" && ok || bad "huge k_t: no state component: $(cat "$T/stderr")"
run_fail "huge damper viscosity" "is not finite" "$T/nf.mat" -- "$BIN" "${SIM[@]}" --set 'bw_c=[1e12,0,0,0]' -o "$T/nf.mat"
run_fail "max steps" "more than max_steps = 1 steps" "$T/nf.csv" -- "$BIN" "${SIM[@]}" --integrator rkf45 --max-steps 1 -o "$T/nf.csv"
grep -qE 't = -?[0-9.]+ s' "$T/stderr" && ok || bad "max steps: no time: $(cat "$T/stderr")"
run_fail "zero mass" "parameter 'm_s' = 0 must be > 0" "$T/nf.csv" -- "$BIN" "${SIM[@]}" --set m_s=0 -o "$T/nf.csv"
# a record too short for the spectral settings
"$BIN" simulate --protocol hold --hold 0.3 --settle 0.2 --fs 200 --current-bandwidth 20 -o "$T/short.csv" 2>/dev/null && ok || bad "short simulate"
run_fail "window longer than record" "does not fit in the record" "$T/id" -- "$BIN" identify "$T/short.csv" -o "$T/id"
run_fail "segment longer than record" "shorter than one segment" "$T/id" -- "$BIN" identify "$T/short.csv" --window-length all --nperseg 4096 -o "$T/id"
# successful runs at the edge: finite numbers only
"$BIN" simulate --protocol hold --hold 1 --settle 0.5 --fs 1000 --integrator rkf45 --set k_t=1e9 -o "$T/stiff.csv" 2>/dev/null && ok || bad "stiff rkf45 run"
[ -f "$T/stiff.csv" ] && no_nonfinite "$T/stiff.csv"
"$BIN" identify "$T/short.csv" --window-length all --no-figures -o "$T/id_short" 2>/dev/null && ok || bad "identify short record with window all"
[ -d "$T/id_short" ] && no_nonfinite "$T/id_short/frf.csv" "$T/id_short/summary.json"
rm -rf "$T/id_short" "$T/stiff.csv"

# --- 3. output safety -----------------------------------------------------------
# SIGINT during a long simulate (0.5 s after the start)
mkdir -p "$T/int"
"$BIN" simulate --protocol hold --hold 600 --fs 1000 --integrator rkf45 -o "$T/int/long.csv" 2>"$T/stderr" &
pid=$!
sleep 0.5
kill -INT "$pid"
wait "$pid"
rc=$?
[ "$rc" -eq 130 ] && ok || bad "SIGINT: exit $rc, expected 130 ($(cat "$T/stderr"))"
[ -z "$(ls -A "$T/int")" ] && ok || bad "SIGINT left files: $(ls -A "$T/int")"
grep -qi 'interrupt' "$T/stderr" && ok || bad "SIGINT: no message: $(cat "$T/stderr")"
# unwritable destination (works as root too: a path below a regular file)
run_fail "output below a file" "/dev/null/r.csv" "/dev/null/r.csv" -- "$BIN" "${SIM[@]}" -o /dev/null/r.csv
run_fail "identify into a file" "$T/short.csv" "$T/nothing" -- "$BIN" identify "$T/short.csv" --window-length all -o "$T/short.csv/out"
# the longer commands refuse such a folder before computing (each in well under a second)
for c in "fit fuzz/corpus/csv/simulated.csv" "load-study" "reproduce --quick" "damper modulation"; do
  start=$(date +%s%N)
  # shellcheck disable=SC2086 # $c is the command and its arguments
  run_fail "$c into a file" "$T/short.csv/out" "$T/short.csv/out" -- "$BIN" $c -o "$T/short.csv/out"
  ms=$(( ($(date +%s%N) - start) / 1000000 ))
  [ "$ms" -lt 3000 ] && ok || bad "$c: an unwritable -o took $ms ms to refuse"
done
# a read-only folder and a full disk: tmpfs mounts (root only)
if mkdir -p "$T/ro" "$T/full" && mount -t tmpfs -o ro,size=1m tmpfs "$T/ro" 2>/dev/null; then
  MOUNTS+=("$T/ro")
  run_fail "read-only folder" "$T/ro/r.csv" "$T/ro/r.csv" -- "$BIN" "${SIM[@]}" -o "$T/ro/r.csv"
  run_fail "read-only folder (identify)" "$T/ro/id" "$T/ro/id" -- "$BIN" identify "$T/short.csv" --window-length all -o "$T/ro/id"
  if mount -t tmpfs -o size=64k tmpfs "$T/full" 2>/dev/null; then
    MOUNTS+=("$T/full")
    BIG=(simulate --protocol hold --hold 5 --settle 0.5 --fs 2000 --seed 2)
    run_fail "full disk (CSV)" "$T/full/r.csv" "$T/full/r.csv" -- "$BIN" "${BIG[@]}" -o "$T/full/r.csv"
    grep -qi 'space' "$T/stderr" && ok || bad "full disk: no 'space' in: $(cat "$T/stderr")"
    run_fail "full disk (MAT)" "$T/full/r.mat" "$T/full/r.mat" -- "$BIN" "${BIG[@]}" -o "$T/full/r.mat"
    [ -z "$(ls -A "$T/full")" ] && ok || bad "full disk left files: $(ls -A "$T/full")"
    # v7.3: HDF5 out of space crashed at exit (SIGSEGV) after the message
    run_fail "full disk (MAT v7.3)" "$T/full/r73.mat" "$T/full/r73.mat" -- "$BIN" "${BIG[@]}" --mat73 -o "$T/full/r73.mat"
    grep -qi 'space' "$T/stderr" && ok || bad "full disk v7.3: no 'space' in: $(cat "$T/stderr")"
    [ -z "$(ls -A "$T/full")" ] && ok || bad "full disk v7.3 left files: $(ls -A "$T/full")"
    # identify: the folder is created, its files do not fit
    "$BIN" identify "$T/short.csv" --window-length all -o "$T/full/id" >/dev/null 2>"$T/stderr"
    rc=$?
    [ "$rc" -eq 1 ] && ok || bad "full disk identify: exit $rc ($(cat "$T/stderr"))"
    if find "$T/full" -name '*.tmp' | grep -q .; then bad "full disk identify left temporary files"; else ok; fi
  else
    echo "cli_reliability: SKIP full disk (tmpfs mount refused)" >&2
  fi
else
  echo "cli_reliability: SKIP read-only folder and full disk (mount not permitted)" >&2
fi

# --- 4. determinism --------------------------------------------------------------
mkdir -p "$T/d"
(cd "$T/d" && "$BIN" simulate --protocol hold --hold 12 --settle 1 --fs 1000 --seed 7 --noise-force 2 -o rec.csv 2>/dev/null) \
  && mv "$T/d/rec.csv" "$T/rec1.csv" \
  && (cd "$T/d" && "$BIN" simulate --protocol hold --hold 12 --settle 1 --fs 1000 --seed 7 --noise-force 2 -o rec.csv 2>/dev/null) \
  && cmp -s "$T/rec1.csv" "$T/d/rec.csv" && ok || bad "simulate is not byte-identical across runs"
(cd "$T/d" && "$BIN" identify rec.csv --window-length 10 --no-figures -o id 2>/dev/null) && mv "$T/d/id" "$T/id1" \
  && (cd "$T/d" && "$BIN" identify rec.csv --window-length 10 --no-figures -o id 2>/dev/null) \
  && cmp -s "$T/id1/frf.csv" "$T/d/id/frf.csv" && cmp -s "$T/id1/summary.json" "$T/d/id/summary.json" \
  && ok || bad "identify is not byte-identical across runs"
[ -f "$T/d/id/frf.csv" ] && no_nonfinite "$T/d/id/frf.csv" "$T/d/id/summary.json" "$T/d/rec.csv"

summary cli_reliability
