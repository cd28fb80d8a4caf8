#!/usr/bin/env bash
# Lab files as they come (issue 15): one short simulated recording dressed
# the way lab exports look — other channel names, units in the header,
# ';' with decimal commas, tabs, a time column named otherwise and not
# starting at 0, a `# Fs =` line, empty cells — each read by `identify` to
# the frf.csv of the original within 1e-9 relative, or refused with one line
# naming the file, line, channel or option; and the settings that run but
# look wrong (f0 against the exciter channels or the spectrum, too short
# Welch segments) warned about on stderr and in summary.json.
# Usage: cli_lab.sh MRSUSP
set -u
BIN=${1:?usage: cli_lab.sh MRSUSP}
. "$(dirname "$0")/cli_lib.sh"

# frf_close A B TOL: the same header, and every absH_* and coherence* value
# of B within TOL relative of A's (NaN where A has NaN).
frf_close() {
  awk -F, -v tol="$3" '
    /^#/ { next }
    FNR == NR { a[++na] = $0; next }
    { b[++nb] = $0 }
    END {
      if (na != nb || na < 2 || a[1] != b[1]) exit 1
      nc = split(a[1], h, ",")
      for (r = 2; r <= na; r++) {
        split(a[r], x, ","); split(b[r], y, ",")
        for (c = 1; c <= nc; c++) {
          if (h[c] !~ /^(absH|coherence)/) continue
          if (x[c] == y[c]) continue
          d = x[c] - y[c]; if (d < 0) d = -d
          m = x[c] < 0 ? -x[c] : x[c]
          if (d > tol * m) exit 1
        }
      }
    }' "$1" "$2"
}

"$BIN" simulate --protocol hold --hold 14 --settle 1 --fs 2000 --seed 3 -o "$T/rec.csv" 2>/dev/null ||
  { echo "simulate failed"; exit 1; }
# The original, with its own names and SI units.
ID=(--window-length 10 --no-figures)
"$BIN" identify "$T/rec.csv" "${ID[@]}" -o "$T/ref" 2>"$T/ref.err" || { cat "$T/ref.err"; exit 1; }
check "the original: no warning" test ! -s "$T/ref.err"
check "the original: summary.json warnings empty" grep -q '"warnings":[[:space:]]*\[\]' "$T/ref/summary.json"

MAP="F_sa_fr=ForceRight,F_sa_fl=ForceLeft,z_sa_fr=LvdtRight,z_sa_fl=LvdtLeft,a_sf=AccFront,f_exc_r=ExcR,f_exc_l=ExcL,F_mr_fr=TrueR,F_mr_fl=TrueL,t=Time"
# Columns kept, their lab names, units and the factor from SI.
COLS="t:Time:s:1 F_sa_fr:ForceRight:kN:0.001 F_sa_fl:ForceLeft:kN:0.001 z_sa_fr:LvdtRight:mm:1000 \
z_sa_fl:LvdtLeft:mm:1000 a_sf:AccFront:g:0.10197162129779283 f_exc_r:ExcR:Hz:1 f_exc_l:ExcL:Hz:1 \
F_mr_fr:TrueR:kN:0.001 F_mr_fl:TrueL:kN:0.001"

# lab OUT DELIM DECIMAL UNITS(1/0) SCALE(1/0) TSHIFT META
lab() {
  awk -v cols="$COLS" -v d="$2" -v dec="$3" -v units="$4" -v scale="$5" -v tshift="$6" \
      -v meta="$7" -F, '
    /^#/ { next }
    !hdr { hdr = 1
      n = split(cols, c, " ")
      for (k = 1; k <= n; k++) { split(c[k], p, ":"); want[k] = p[1]; name[k] = p[2]; unit[k] = p[3]; fac[k] = p[4] }
      for (i = 1; i <= NF; i++) { h = $i; sub(/ \[.*/, "", h); at[h] = i }
      if (meta != "") print meta
      line = ""
      for (k = 1; k <= n; k++) line = line (k > 1 ? d : "") name[k] (units ? " [" unit[k] "]" : "")
      print line; next }
    { line = ""
      for (k = 1; k <= n; k++) {
        v = $(at[want[k]])
        if (want[k] == "t") v += tshift
        else if (scale) v *= fac[k]
        s = sprintf("%.17g", v)
        if (dec == ",") gsub(/\./, ",", s)
        line = line (k > 1 ? d : "") s }
      print line }' "$T/rec.csv" >"$1"
}

# same NAME FILE ARGS...: identify FILE to the reference frf.csv (|H| within
# 1e-9 relative, coherence within 1e-9).
same() {
  local name=$1 file=$2; shift 2
  rm -rf "$T/o"
  if ! "$BIN" identify "$file" "${ID[@]}" "$@" -o "$T/o" 2>"$T/err"; then
    bad "$name: identify failed: $(cat "$T/err")"; return
  fi
  if frf_close "$T/ref/frf.csv" "$T/o/frf.csv" 1e-9; then ok; else bad "$name: frf.csv differs"; fi
}

lab "$T/units.csv" , . 1 1 0 ""
same "units in the header (kN, mm, g)" "$T/units.csv" --map "$MAP"
check "units: the conversions reported" grep -q "converted 7 channel(s) to SI" "$T/err"
check "units: recorded in summary.json" grep -q 'unit_conversion_ForceRight' "$T/o/summary.json"
expect_fail "--keep-units: a kN force is refused, not used as N" 1 "channel 'F_sa_fr' is still in 'kN'" \
  -- "$BIN" identify "$T/units.csv" "${ID[@]}" --map "$MAP" --keep-units -o "$T/x"

lab "$T/nounits.csv" , . 0 1 0 ""
same "--units for a header without units" "$T/nounits.csv" --map "$MAP" \
  --units "ForceRight=kN,ForceLeft=kN,LvdtRight=mm,LvdtLeft=mm,AccFront=g,TrueR=kN,TrueL=kN"
sed '1s/ForceRight \[kN\]/ForceRight [furlong]/' "$T/units.csv" >"$T/badunit.csv"
expect_fail "an unknown unit: named with its channel" 1 "channel 'F_sa_fr' is in 'furlong', a unit mrsusp cannot convert" \
  -- "$BIN" identify "$T/badunit.csv" "${ID[@]}" --map "$MAP" -o "$T/x"

lab "$T/semi.csv" ";" , 0 0 0 ""
same "';' and decimal commas (detected)" "$T/semi.csv" --map "$MAP"
same "';' and decimal commas (--delimiter, --decimal)" "$T/semi.csv" --map "$MAP" --delimiter ";" --decimal ,
lab "$T/tab.tsv" "$(printf '\t')" . 0 0 0 ""
same "tab-separated .tsv" "$T/tab.tsv" --map "$MAP"
same "tab-separated, --delimiter tab" "$T/tab.tsv" --map "$MAP" --delimiter tab
lab "$T/t0.csv" , . 0 0 100 ""
same "a time axis from 100 s, --map t=Time" "$T/t0.csv" --map "$MAP"
# --window-start counts in the file's own time.
"$BIN" identify "$T/rec.csv" --window-length 10 --window-start 2 --no-figures -o "$T/ws_ref" 2>/dev/null
rm -rf "$T/o"
"$BIN" identify "$T/t0.csv" --map "$MAP" --window-length 10 --window-start 102 --no-figures -o "$T/o" 2>"$T/err"
check "--window-start 102 on a time axis from 100 s = 2 s into the record" frf_close "$T/ws_ref/frf.csv" "$T/o/frf.csv" 1e-9
expect_fail "--window-start before the file's time: usage, naming its range" 2 "runs from 100 to" \
  -- "$BIN" identify "$T/t0.csv" --map "$MAP" --window-length 10 --window-start 50 -o "$T/x"
expect_fail "a time column the map names but the file lacks" 1 "no time column 'Clock'" \
  -- "$BIN" identify "$T/nounits.csv" "${ID[@]}" --map "${MAP/Time/Clock}" --units ForceRight=kN -o "$T/x"
# '# Fs = 2000' and no time column at all.
lab "$T/fsmeta.csv" , . 0 0 0 "# Fs = 2000"
{ echo "# Fs = 2000"; cut -d, -f2- "$T/fsmeta.csv" | sed 1d; } >"$T/fsmeta2.csv"
same "'# Fs = 2000', no time column" "$T/fsmeta2.csv" --map "${MAP%,t=Time}"
expect_fail "--fs against the time column" 1 "contradictory sample rates" \
  -- "$BIN" identify "$T/t0.csv" "${ID[@]}" --map "$MAP" --fs 1000 -o "$T/x"

# A gap of 5 samples in the time column: located at its line, named as in the file.
awk 'NR < 1002 || NR > 1006' "$T/t0.csv" >"$T/gap.csv"
expect_fail "a gap in the time column: its line and the file's column name" 1 \
  "gap.csv:1002: time column 'Time' is not uniformly sampled" \
  -- "$BIN" identify "$T/gap.csv" "${ID[@]}" --map "$MAP" -o "$T/x"

# Missing samples: refused by default at their line, dropped on request.
lab "$T/nan.csv" , . 0 0 0 ""
awk -F, 'NR == 2 || NR == 3 { $2 = "" } 1' OFS=, "$T/nan.csv" >"$T/nan2.csv"
expect_fail "an empty cell: refused, located" 1 "nan2.csv:2" \
  -- "$BIN" identify "$T/nan2.csv" "${ID[@]}" --map "$MAP" -o "$T/x"
"$BIN" identify "$T/nan2.csv" "${ID[@]}" --map "$MAP" --nan drop -o "$T/drop" 2>"$T/err"
check "--nan drop: runs" test -s "$T/drop/frf.csv"
check "--nan drop: the count reported" grep -q "dropped 2 row(s) at the start" "$T/err"
expect_fail "--nan: an unknown policy" 2 "--nan" \
  -- "$BIN" identify "$T/nan2.csv" --nan maybe -o "$T/x"

# Mistakes with --map.
expect_fail "--map onto an unknown channel name" 2 "'F_sa_rf' is not a channel" \
  -- "$BIN" identify "$T/t0.csv" --map "F_sa_rf=ForceRight" -o "$T/x"
same "--map with spaces around '='" "$T/t0.csv" --map "${MAP//=/ = }"
printf 'F_sa_rf = ForceRight\n' >"$T/typo.map"
expect_fail "--map-file onto an unknown name: file and line" 2 "typo.map:1" \
  -- "$BIN" identify "$T/t0.csv" --map-file "$T/typo.map" -o "$T/x"
expect_fail "--set out of range: a usage error (2), as a value that is no number" 2 \
  "--set c_us=-5: parameter 'c_us_fr' = -5 must be >= 0" -- "$BIN" params --set c_us=-5 -o "$T/p.cfg"
expect_fail "--set no number: a usage error (2)" 2 "--set c_us=abc" -- "$BIN" params --set c_us=abc -o "$T/p.cfg"
printf 'c_us = -5.0;\n' >"$T/bad.cfg"
expect_fail "a parameter file out of range: a failure (1), naming the value" 1 "must be >= 0" \
  -- "$BIN" params --params "$T/bad.cfg" -o "$T/p.cfg"
expect_fail "--delimiter: an unknown one" 2 "--delimiter" \
  -- "$BIN" identify "$T/t0.csv" --delimiter "|" -o "$T/x"

# Settings that run but look wrong: one warning each, also in summary.json.
"$BIN" identify "$T/rec.csv" "${ID[@]}" --f0 5 -o "$T/f0" 2>"$T/err"
check "--f0 5 on a 12 Hz recording: against the exciter channels" \
  grep -q "f0 = 5 Hz disagrees with the exciter channels" "$T/err"
check "--f0 5: removal took little power" grep -q "harmonic removal at f0 = 5 Hz took only" "$T/err"
check "--f0 5: summary.json warnings" grep -q '"f0 = 5 Hz disagrees' "$T/f0/summary.json"
cut -d, -f1-8 "$T/t0.csv" >"$T/noexc.csv" # no exciter channels: the spectrum decides
"$BIN" identify "$T/noexc.csv" "${ID[@]}" --map "${MAP%,f_exc_r*},t=Time" --f0 5 -o "$T/f0s" 2>"$T/err"
check "--f0 5 without exciter channels: against the spectrum" \
  grep -q "f0 = 5 Hz disagrees with the spectrum" "$T/err"
"$BIN" identify "$T/rec.csv" --window-length 0.1 --no-figures -o "$T/short" 2>"$T/err"
check "a 0.1 s window: segments too short for the band" grep -q "Welch segments of .* samples resolve only" "$T/err"
expect_fail "the default window on a short recording names 'all'" 1 "--window-length (all: the whole record)" \
  -- "$BIN" identify "$T/rec.csv" -o "$T/x2"

# A MATLAB matrix variable: the message names --split-matrix, which reads it.
F16=../shared/data/f16-gvt/F16Data_FullMSine_Level1.mat
if [ -f "$F16" ]; then
  expect_fail "a matrix variable: the message names --split-matrix" 1 "--split-matrix makes it channels" \
    -- "$BIN" identify "$F16" --inputs Force --output Acceleration --f0 none -o "$T/x"
  "$BIN" identify "$F16" --split-matrix --inputs Force --output Acceleration_2 --f0 none \
    --window-length all --no-figures -o "$T/f16" 2>"$T/err"
  check "--split-matrix: Acceleration_2 identified" test -s "$T/f16/frf.csv"
fi
# Ctrl-C while simulate writes a large CSV (or still simulates): exit 130
# within a second, one line, no file and no temporary file. 300 s of
# recording: a run that the signal did not stop would take several seconds
# (56 s, as before, could finish within the 0.8 s once the writer got faster).
"$BIN" simulate --protocol hold --hold 300 --settle 0.5 -o "$T/int.csv" 2>"$T/int.err" &
pid=$!
sleep 0.8
kill -INT "$pid"
t0=$(date +%s%N)
wait "$pid"
rc=$?
ms=$(( ($(date +%s%N) - t0) / 1000000 ))
check "SIGINT during simulate: exit 130" test "$rc" -eq 130
check "SIGINT during simulate: stopped promptly (${ms} ms; under 3 s even under load)" test "$ms" -lt 3000
check "SIGINT during simulate: one line naming the interrupt" \
  eval 'test "$(wc -l <"$T/int.err")" -eq 1 && grep -qi interrupt "$T/int.err"'
expect_absent "SIGINT during simulate: no file" "$T/int.csv"
# SIGHUP (the terminal closed) as SIGINT: killed by it, the run left its
# temporary file; under nohup (SIGHUP ignored at start) the run goes on
"$BIN" simulate --protocol hold --hold 300 --settle 0.5 -o "$T/hup.mat" 2>"$T/int.err" &
pid=$!
sleep 0.8
kill -HUP "$pid"
wait "$pid"
rc=$?
check "SIGHUP during simulate: exit 130" test "$rc" -eq 130
expect_absent "SIGHUP during simulate: no file" "$T/hup.mat"
no_tmp "SIGHUP during simulate: no temporary file" "$T"
nohup "$BIN" simulate --protocol hold --hold 12 --settle 0.5 --fs 2000 -o "$T/nohup.mat" >/dev/null 2>"$T/int.err" &
pid=$!
sleep 0.2
kill -HUP "$pid" 2>/dev/null
wait "$pid"
rc=$?
check "SIGHUP under nohup: the run goes on (exit $rc)" test "$rc" -eq 0
check "SIGHUP under nohup: the file written" test -s "$T/nohup.mat"
# ... while identify reads and processes, and in the middle of reproduce:
# 130, nothing of the result folder left.
for at in 0.05 0.3; do
  "$BIN" identify "$T/rec.csv" --window-length 10 -o "$T/int_id" 2>"$T/int.err" &
  pid=$!
  sleep "$at"
  kill -INT "$pid"
  wait "$pid"
  rc=$?
  # a run that finished before the signal is fine; one that saw it exits 130
  if [ "$rc" -eq 130 ]; then ok; expect_absent "SIGINT during identify at $at s: no folder" "$T/int_id"
  elif [ "$rc" -eq 0 ]; then ok; rm -rf "$T/int_id"
  else bad "SIGINT during identify at $at s: exit $rc ($(cat "$T/int.err"))"; fi
done
"$BIN" reproduce --quick -o "$T/int_rep" >/dev/null 2>"$T/int.err" &
pid=$!
sleep 3
kill -INT "$pid"
wait "$pid"
rc=$?
check "SIGINT during reproduce: exit 130" test "$rc" -eq 130
expect_absent "SIGINT during reproduce: no folder" "$T/int_rep"
# ... during the control study and the damper benchmark.
BW=../shared/data/boucwen-benchmark
for c in "control:2" "damper:0.3"; do
  name=${c%%:*}
  if [ "$name" = control ]; then "$BIN" control -o "$T/int_$name" >/dev/null 2>"$T/int.err" &
  elif [ -d "$BW" ]; then "$BIN" damper benchmark --data "$BW" -o "$T/int_$name" >/dev/null 2>"$T/int.err" &
  else continue; fi
  pid=$!
  sleep "${c##*:}"
  kill -INT "$pid"
  wait "$pid"
  rc=$?
  check "SIGINT during $name: exit 130 ($rc)" test "$rc" -eq 130
  expect_absent "SIGINT during $name: no folder" "$T/int_$name"
done
no_tmp "no temporary file left" "$T"
# A simulated recording whose LVDT clipped (config 4: the body sits low):
# identify says so too, not only simulate
"$BIN" simulate --protocol hold --hold 20 --config 4 --seed 3 -o "$T/cfg4.mat" 2>/dev/null
"$BIN" identify "$T/cfg4.mat" --window-length 15 --no-figures -o "$T/cfg4" 2>"$T/err"
check "identify of a clipped recording: exit 0" test $? -eq 0
check "identify of a clipped recording: the clipping named" \
  grep -q "samples of sensor channel z_sa_fl were clipped" "$T/err"
# the CSV dialect's options on a MAT file: refused, not ignored
expect_fail "--delimiter on a MAT file" 2 "--delimiter is for CSV files" -- \
  "$BIN" identify "$T/cfg4.mat" --delimiter ';' --no-figures -o "$T/delim_mat"
expect_absent "--delimiter on a MAT file: no folder" "$T/delim_mat"
summary cli_lab
