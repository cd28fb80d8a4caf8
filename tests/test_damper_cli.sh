#!/usr/bin/env bash
# End-to-end tests of `mrsusp damper` (issue 4): every subcommand's outputs,
# its figures (each subcommand draws them at least once: the data and script
# with --no-render, one run renders PNG and SVG for real), and the error
# contract (one line on stderr, non-zero exit; an input error leaves no
# output folder). $1 is the mrsusp binary; run from the project root (the
# benchmark and Dyke data are in ../shared/data).
set -u
BIN=${1:?usage: test_damper_cli.sh path/to/mrsusp}
PY=/usr/bin/python3
. "$(dirname "$0")/cli_lib.sh"

# figure NAME DIR BASENAME: the figure's data and script exist (non-empty)
figure() {
  [ -s "$2/$3.csv" ] && [ -s "$2/$3.gp" ] && ok || bad "$1: figure $3 data or script missing"
}
# rendered NAME DIR BASENAME: and its PNG and SVG
rendered() {
  figure "$@"
  [ -s "$2/$3.png" ] && [ -s "$2/$3.svg" ] && ok || bad "$1: figure $3 not rendered"
  head -c 8 "$2/$3.png" | od -An -c | grep -q 'P   N   G' && ok || bad "$1: $3.png is not a PNG"
}
# not_rendered NAME DIR BASENAME: --no-render wrote no image
not_rendered() {
  [ ! -e "$2/$3.png" ] && [ ! -e "$2/$3.svg" ] && ok || bad "$1: $3 rendered despite --no-render"
}

# check NAME PYTHON-EXPRESSION-ON-d FILE
check() {
  if $PY -c "import json,math,sys; d=json.load(open('$3')); sys.exit(0 if ($2) else 1)"; then ok
  else bad "$1: ($2) false for $3"; fi
}

DYKE=../shared/data/mr-damper-dyke/ranran_50.csv
BENCH=../shared/data/boucwen-benchmark
DY="--velocity V --displacement D --control Y --force-channel F --length-unit cm --control-range -0.5,2.7"

# --- help ---------------------------------------------------------------------
"$BIN" damper --help | grep -q "loops" && ok || bad "damper --help"
for s in loops modulation benchmark fit; do
  "$BIN" damper $s --help | grep -q "^usage: mrsusp damper $s" && ok || bad "damper $s --help"
  "$BIN" damper $s --help | grep -q -- "--no-render" && ok || bad "damper $s --help lacks --no-render"
done

# --- loops --------------------------------------------------------------------
if "$BIN" damper loops --no-figures -o "$T/loops" 2>"$T/err"; then
  S="$T/loops/summary.json"
  check "loops count" "len(d['cases']) == 10" "$S"
  check "loops fields" "all(k in c for c in d['cases'] for k in ('frequency_hz','amplitude_m','current_a','peak_force_n','loop_width_mps'))" "$S"
  check "peak rises with current" "all(d['cases'][i]['peak_force_n'] < d['cases'][i+1]['peak_force_n'] for i in range(6))" "$S"
  check "loop widens with frequency" "d['cases'][7]['loop_width_mps'] < d['cases'][8]['loop_width_mps'] < d['cases'][9]['loop_width_mps']" "$S"
  [ -s "$T/loops/loops.csv" ] && [ -s "$T/loops/params.cfg" ] && ok || bad "loops files"
  [ ! -e "$T/loops/loops_fv.gp" ] && ok || bad "loops --no-figures wrote a figure"
else bad "loops run: $(cat "$T/err")"; fi
# The figures rendered for real (gnuplot): PNG and SVG beside data and script.
"$BIN" damper loops --case 10,0.003,0.5 -o "$T/loops1" 2>"$T/err" && \
  check "loops one case + figure" "len(d['cases']) == 1" "$T/loops1/summary.json" || bad "loops --case: $(cat "$T/err")"
rendered "loops" "$T/loops1" loops_fv
rendered "loops" "$T/loops1" loops_fx

# --- modulation ---------------------------------------------------------------
if "$BIN" damper modulation --duration 32 --no-render -o "$T/mod" 2>"$T/err"; then
  S="$T/mod/summary.json"
  check "mod cases" "len(d['cases']) == 4" "$S"
  check "mod sidebands 5 Hz" "abs(d['cases'][1]['sideband_lo_hz'] - 7) <= 1.5 and abs(d['cases'][1]['sideband_hi_hz'] - 17) <= 1.5" "$S"
  check "mod odd harmonics" "all(c['harmonics'][2]['force_psd_db'] > c['harmonics'][1]['force_psd_db'] + 10 and c['harmonics'][4]['force_psd_db'] > c['harmonics'][3]['force_psd_db'] + 10 for c in d['cases'])" "$S"
  [ -s "$T/mod/psd.csv" ] && ok || bad "mod psd.csv"
  figure "modulation" "$T/mod" modulation
  not_rendered "modulation" "$T/mod" modulation
else bad "modulation run: $(cat "$T/err")"; fi

# --- benchmark ----------------------------------------------------------------
if "$BIN" damper benchmark --data "$BENCH" --sweep-samples 20000 --no-render -o "$T/bench" 2>"$T/err"; then
  check "benchmark multisine" "d['multisine_error_db'] < -60" "$T/bench/summary.json"
  check "benchmark short sweep" "d['sweep_error_db'] < -55 and d['sweep_samples'] == 20000" "$T/bench/summary.json"
  figure "benchmark" "$T/bench" benchmark
  [ -s "$T/bench/multisine.csv" ] && [ -s "$T/bench/sweep.csv" ] && ok || bad "benchmark csv"
else bad "benchmark run: $(cat "$T/err")"; fi

# --- fit ----------------------------------------------------------------------
if "$BIN" damper fit "$DYKE" $DY --method direct --offset --lag --no-render -o "$T/dyke" 2>"$T/err"; then
  S="$T/dyke/summary.json"
  check "dyke beats viscous+Coulomb" "d['tests'][0]['nrms_heldout'] < d['tests'][0]['vc_nrms_heldout']" "$S"
  # The fitted parameter file loads back (params command).
  "$BIN" params --params "$T/dyke/fitted.cfg" >/dev/null 2>"$T/err" && ok || bad "fitted.cfg loads: $(cat "$T/err")"
  # The overlay figure has its own name, so fit_1.csv stays the data.
  figure "fit" "$T/dyke" fit_1_overlay
  not_rendered "fit" "$T/dyke" fit_1_overlay
  grep -v "^#" "$T/dyke/fit_1.csv" | head -n 1 | grep -q "F_bouc_wen" && ok || bad "fit_1.csv is not the fit data"
else bad "dyke fit: $(cat "$T/err")"; fi
if "$BIN" damper fit --synthetic levels --no-figures -o "$T/syn" 2>"$T/err"; then
  check "synthetic recovery" "all(abs(r['gamma_rel_error']) < 0.05 and abs(r['c_rel_error']) < 0.05 and abs(r['lambda_rel_error']) < 0.2 for r in d['recovery']) and max(t['nrms_train'] for t in d['tests']) < 0.02" "$T/syn/summary.json"
else bad "synthetic fit: $(cat "$T/err")"; fi

# --- errors -------------------------------------------------------------------
expect_fail "no subcommand" 2 "missing subcommand" -- "$BIN" damper
expect_fail "bad subcommand" 2 "unknown subcommand" -- "$BIN" damper loopz -o "$T/x"
expect_fail "no -o" 2 "-o DIR" -- "$BIN" damper loops
expect_fail "bad option" 2 "unknown option" -- "$BIN" damper loops --bogus -o "$T/x"
expect_fail "current out of range" 2 "outside the model's range" -- "$BIN" damper loops --case 6,0.005,2 -o "$T/x"
expect_fail "bad case" 2 "--case" -- "$BIN" damper loops --case 6,0.005 -o "$T/x"
expect_fail "benchmark no data" 2 "--data" -- "$BIN" damper benchmark -o "$T/x"
expect_fail "benchmark bad data" 1 "nowhere/uval_multisine.mat" -- "$BIN" damper benchmark --data "$T/nowhere" -o "$T/x"
expect_fail "no files" 2 "no test data" -- "$BIN" damper fit -o "$T/x"
[ ! -e "$T/x/summary.json" ] && ok || bad "a failed run left summary.json"
# damper fit checks its inputs (files, channels, values, options) before it
# creates the output folder: none of these leaves one.
expect_fail "missing file" 1 "$T/nothere.csv" -- "$BIN" damper fit "$T/nothere.csv" -o "$T/f1"
expect_absent "missing file" "$T/f1"
expect_fail "missing column" 1 "'I'" -- "$BIN" damper fit "$DYKE" --velocity V --control I --force-channel F -o "$T/f2"
expect_absent "missing column" "$T/f2"
expect_fail "control outside range" 1 "outside the model's range" -- "$BIN" damper fit "$DYKE" --velocity V --control Y --force-channel F --length-unit cm -o "$T/f3"
expect_absent "control outside range" "$T/f3"
expect_fail "levels needs constant control" 1 "not constant" -- "$BIN" damper fit "$DYKE" $DY --method levels -o "$T/f4"
expect_absent "levels needs constant control" "$T/f4"
expect_fail "lag needs direct" 2 "--lag" -- "$BIN" damper fit "$DYKE" $DY --method levels --lag -o "$T/f5"
expect_absent "lag needs direct" "$T/f5"
expect_fail "warm-up longer than the fitted part" 1 "too short" -- "$BIN" damper fit "$DYKE" $DY --warmup 1000 -o "$T/f6"
expect_absent "warm-up longer than the fitted part" "$T/f6"
expect_fail "bad map" 1 "Nope" -- "$BIN" damper fit "$DYKE" $DY --map F=Nope -o "$T/f7"
expect_absent "bad map" "$T/f7"
expect_fail "control range too wide" 2 "--control-range" -- "$BIN" damper fit "$DYKE" $DY --control-range 0,9 -o "$T/f8"
expect_absent "control range too wide" "$T/f8"
# A failure of the fit itself comes after the folder (the run information is kept).
expect_fail "fit not converging" 1 "did not converge" -- "$BIN" damper fit "$DYKE" $DY --method direct --maxeval 3 -o "$T/f9"
[ ! -e "$T/f9/summary.json" ] && ok || bad "a failed fit left summary.json"
# Library messages name what is at fault, not the command: no doubled prefix.
grep -q 'damper fit: damper fit' "$T/err" && bad "doubled command prefix: $(cat "$T/err")" || ok

summary "damper CLI"
