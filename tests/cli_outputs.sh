#!/usr/bin/env bash
# identify with several outputs (issue 12): the F-16 ground-vibration data
# (one shaker force, three accelerometers) in one run against three
# one-output runs — the same numbers to the bit, frf.csv columns per
# output/input pair (frf.h), the multiple coherence per output — and figures
# labelled with the recording's own channels and units. $1 is the binary.
set -u
BIN=${1:?usage: cli_outputs.sh path/to/mrsusp}
. "$(dirname "$0")/cli_lib.sh"

F16=../shared/data/f16-gvt/F16Data_FullMSine_Level1.csv
ACC=(Acceleration1 Acceleration2 Acceleration3)
COMMON=(--inputs Force --f0 none --window-length all --no-render)

# Columns NAMES... of a frf.csv, as text (17 digits: equal text, equal doubles).
cols() {
  local file=$1; shift
  awk -F, -v want="$*" '
    /^#/ { next }
    !hdr { n = split(want, w, " "); for (i = 1; i <= NF; i++) idx[$i] = i
           for (j = 1; j <= n; j++) if (!(w[j] in idx)) { print "no column " w[j] > "/dev/stderr"; exit 1 }
           hdr = 1; next }
    { line = ""; for (j = 1; j <= n; j++) line = line (j > 1 ? "," : "") $(idx[w[j]]); print line }' "$file"
}

if ! "$BIN" identify "$F16" "${COMMON[@]}" --outputs "$(IFS=,; echo "${ACC[*]}")" \
  -o "$T/all" 2>"$T/err"; then
  bad "identify --outputs failed: $(cat "$T/err")"
  summary cli_outputs
  exit 1
fi
ok
for a in "${ACC[@]}"; do
  check "identify --output $a" "$BIN" identify "$F16" "${COMMON[@]}" --output "$a" -o "$T/$a"
done

# frf.csv of the one run: the lines and columns frf.h documents for p = 3.
check "outputs line" grep -qx '# outputs = Acceleration1, Acceleration2, Acceleration3' "$T/all/frf.csv"
check "unknown units stay unknown" grep -qx '# output_units = ?, ?, ?' "$T/all/frf.csv"
# Each output's paths and coherence equal the one-output run's, bin for bin.
for a in "${ACC[@]}"; do
  S=Force_to_$a
  cols "$T/all/frf.csv" f_Hz "absH_$S" "argH_${S}_deg" "reH_$S" "imH_$S" "coherence_$a" valid \
    cond_S removed >"$T/one_run_$a" &&
    cols "$T/$a/frf.csv" f_Hz absH_Force argH_Force_deg reH_Force imH_Force coherence valid \
      cond_S removed >"$T/single_$a"
  check "$a: H, coherence, valid, cond_S equal to the bit" cmp -s "$T/one_run_$a" "$T/single_$a"
  check "$a: every bin compared" test "$(wc -l <"$T/single_$a")" -gt 4000
done

# summary.json: one coherence object per output, paths named as in frf.csv,
# and the peaks of each path those of its one-output run.
summary_checks() {
  /usr/bin/python3 - "$T" "${ACC[@]}" <<'EOF'
import json, sys
t, accs = sys.argv[1], sys.argv[2:]
a = json.load(open(f"{t}/all/summary.json"))
assert a["outputs"] == accs and "output" not in a, a.get("outputs")
assert a["units"] == {"Force": None, **{x: None for x in accs}}, a["units"]
for x in accs:
    s = json.load(open(f"{t}/{x}/summary.json"))
    assert s["output"] == x
    assert a["coherence"][x] == s["coherence"], x
    for key in ("peaks", "minima", "max_abs_h"):
        assert a[key][f"Force_to_{x}"] == s[key]["Force"], (key, x)
EOF
}
check "summary.json per output and per path" summary_checks

# Figures: the recording's names, no unit where the file states none, and
# nothing of the paper's (H_b, A_sf, m s^-2 N^-1).
check "bode legend names the channels" grep -q "Acceleration2 / Force" "$T/all/bode.gp"
check "bode title names the channels" grep -q "Frequency responses of Acceleration1, Acceleration2, Acceleration3 to Force (H1)" "$T/all/bode.gp"
check "no paper names or units" eval '! grep -qE "A_sf|H_b|m s\^-2|two-input" "$T/all/bode.gp" "$T/all/psd.gp" "$T/all/coherence.gp"'
check "no unit on |H| when the file states none" eval 'grep -q "|H|'"'"' noenhanced" "$T/all/bode.gp"'
check "coherence per output" grep -q "'Acceleration3'" "$T/all/coherence.gp"
check "one input: ordinary coherence" grep -q "Coherence of Acceleration1, Acceleration2, Acceleration3 with Force" "$T/all/coherence.gp"
check "no removal: no before/after" eval '! grep -q "before removal" "$T/all/psd.gp"'

# Units from the CSV header: the figure and frf.csv carry them.
{
  echo 'u [N],y1 [m/s^2],y2 [mm]'
  awk 'BEGIN { srand(5); for (i = 0; i < 8000; i++) { u = rand() - 0.5; printf "%.9f,%.9f,%.9f\n", u, 2 * u + 0.01 * (rand() - 0.5), -u } }'
} >"$T/units.csv"
check "identify a file with units" "$BIN" identify "$T/units.csv" --fs 1000 --inputs u --outputs y1,y2 \
  --f0 none --window-length all --no-render -o "$T/units"
check "units in frf.csv (mm converted to SI)" grep -qx '# output_units = m/s^2, m' "$T/units/frf.csv"
check "units per path in the bode legend" grep -q "y1 / u \[(m/s^2)/N\]" "$T/units/bode.gp"
check "PSD of the input with its unit" grep -q "PSD of u \[N^2/Hz\]" "$T/units/psd.gp"
check "one output with a unit: |H| unit on the axis" "$BIN" identify "$T/units.csv" --fs 1000 \
  --inputs u --output y1 --f0 none --window-length all --no-render -o "$T/units1"
check "axis unit" grep -q "|H| \[(m/s^2)/N\]" "$T/units1/bode.gp"

# --output and --outputs together is a usage error; the limits are named.
expect_fail "--output and --outputs" 2 "--output and --outputs" -- \
  "$BIN" identify "$F16" --inputs Force --output Acceleration1 --outputs Acceleration2 -o "$T/x"
expect_fail "an output given twice" 2 "outputs[1]" -- \
  "$BIN" identify "$F16" "${COMMON[@]}" --outputs Acceleration1,Acceleration1 -o "$T/x"
expect_fail "a missing output is named" 1 "Acceleration9" -- \
  "$BIN" identify "$F16" "${COMMON[@]}" --outputs Acceleration1,Acceleration9 -o "$T/x"
expect_absent "nothing left after the refusals" "$T/x"
summary cli_outputs
