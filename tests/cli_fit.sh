#!/bin/bash
# End-to-end test of `mrsusp fit` (SPEC §6): $1 is the mrsusp binary.
# A recording simulated with known altered parameters is fitted from the
# defaults (recovery within 5 %, error cut tenfold, every output file, the
# fitted parameters load with --params); bad input gives one line on stderr,
# a non-zero exit and no output folder; Ctrl-C writes the best point so far.
set -u
M=${1:?usage: cli_fit.sh path/to/mrsusp}
. "$(dirname "$0")/cli_lib.sh"

# fit_fails EXIT PATTERN OUTDIR ARGS... : exit EXIT, exactly one stderr line
# containing PATTERN, OUTDIR not created.
fit_fails() {
    local code=$1 pat=$2 out=$3
    shift 3
    expect_fail "fit $*" "$code" "$pat" -- "$M" "$@"
    expect_absent "fit $*" "$out"
}

# The target: c_us x 1.5, k_t_fr x 0.8, zeta_res x 2, g_res x 1.3.
"$M" simulate --protocol hold --hold 12 --fs 2000 --settle 3 --phase-offset 0.5 \
    --set c_us=450 --set k_t_fr=60000 --set zeta_res=0.08 --set g_res=1.0946e-3 \
    -o "$T/alt.mat" 2> /dev/null && ok || bad "simulate"

# (the figure drawn too: the fit's figure code end to end)
"$M" fit "$T/alt.mat" --window-length 10 --fit-params c_us,k_t_fr,zeta_res,g_res \
    -o "$T/fit" > "$T/stdout" 2> "$T/stderr" && ok || bad "fit exit $?: $(cat "$T/stderr")"
for f in fitted.cfg summary.json fit.csv fit.gp fit.png fit.svg params.cfg command.txt; do
    check "fit writes $f" test -s "$T/fit/$f"
done
check "fit: its figure is drawn without a warning" eval '! grep -q "not drawn" "$T/stderr"'
/usr/bin/python3 - "$T/fit/summary.json" <<'EOF' && ok || bad "fit recovers the altered parameters (summary.json)"
import json, sys
d = json.load(open(sys.argv[1]))
truth = {"c_us": 450.0, "k_t_fr": 60000.0, "zeta_res": 0.08, "g_res": 1.0946e-3}
for k, v in truth.items():
    rel = d["fitted"][k] / v - 1
    print(f"{k}: fitted {d['fitted'][k]:.6g}, true {v:.6g} ({100 * rel:+.3f} %)")
    assert abs(rel) < 0.05, k
assert d["fitted_members"]["c_us_rl"] == d["fitted"]["c_us"]
assert d["start"]["c_us"] == 300
print(f"error {d['error_before']:.4g} -> {d['error_after']:.4g}, {d['evaluations']} evaluations")
assert d["error_after"] * 10 <= d["error_before"]
assert d["drive"]["source"] == "road" and d["drive"]["lead_in_s"] == 0, d["drive"]
assert "z_r_fr, z_r_fl" in d["drive"]["note"], d["drive"]
assert d["interrupted"] is False
EOF
# fitted.cfg is a parameter file every command loads.
check "params --params fitted.cfg" eval '"$M" params --params "$T/fit/fitted.cfg" > "$T/p.cfg"'
check "c_us in the loaded parameter file" grep -q '^c_us' "$T/p.cfg"
check "identify --params fitted.cfg" "$M" identify "$T/alt.mat" --window-length 10 \
    --params "$T/fit/fitted.cfg" --no-figures -o "$T/id"

# The time-domain check beside the fit (issue 14): the fitted model replays
# the car far more closely than the start; a recording with other channel
# names replays through --map.
check "replay with the start model" "$M" simulate --replay "$T/alt.mat" -o "$T/rep0" --no-render
check "replay with the fitted model" "$M" simulate --replay "$T/alt.mat" \
    --params "$T/fit/fitted.cfg" -o "$T/rep1" --no-render
for f in recording.mat comparison.json comparison.csv replay.csv replay.gp replay_zoom.gp \
         params.cfg command.txt; do
    check "replay writes $f" test -s "$T/rep1/$f"
done
/usr/bin/python3 - "$T/rep0/comparison.json" "$T/rep1/comparison.json" <<'EOF' && ok || bad "replay: the fitted model is closer"
import json, sys
a, b = (json.load(open(p))["channels"] for p in sys.argv[1:3])
assert set(a) == set(b) and {"a_sf", "F_sa_fr", "F_sa_fl", "z_sa_fr", "z_sa_fl"} <= set(a), set(a)
for k in a:
    print(f"{k}: nrmse start {a[k]['nrmse']:.3g}, fitted {b[k]['nrmse']:.3g}")
    assert b[k]["nrmse"] < 0.1 * a[k]["nrmse"], k
    assert b[k]["nrmse"] < 0.01 and b[k]["correlation"] > 0.9999, k
d = json.load(open(sys.argv[2]))
assert d["drive"]["source"] == "road" and d["drive"]["lead_in_s"] == 0, d["drive"]
EOF
check "replay of the fitted model is a recording identify reads" "$M" identify \
    "$T/rep1/recording.mat" --window-length 10 --no-figures -o "$T/rep1_id"
# other channel names: a CSV whose a_sf is 'AccFront' and whose z_r columns are gone
"$M" simulate --protocol hold --hold 4 --fs 1000 --settle 3 -o "$T/small.csv" 2>/dev/null \
    && ok || bad "simulate small.csv"
awk -F, 'BEGIN { OFS = "," }
  /^#/ { print; next }
  !h { for (i = 1; i <= NF; i++) { if ($i ~ /^a_sf/) $i = "AccFront [m/s^2]";
                                    if ($i ~ /^z_r_/) drop[i] = 1 }
       h = 1 }
  { line = ""; for (i = 1; i <= NF; i++) if (!drop[i]) line = line (line == "" ? "" : ",") $i
    print line }' "$T/small.csv" > "$T/renamed.csv"
check "replay through --map, the road estimated" eval '"$M" simulate --replay "$T/renamed.csv" \
    --map a_sf=AccFront -o "$T/rep2" --no-figures 2> "$T/rep2.err"'
check "replay says the road was estimated" grep -q "estimated from z_sa_fr, z_sa_fl" "$T/rep2.err"
/usr/bin/python3 - "$T/rep2/comparison.json" <<'EOF' && ok || bad "replay through --map: a_sf compared"
import json, sys
d = json.load(open(sys.argv[1]))
assert "a_sf" in d["channels"] and d["drive"]["source"] == "estimate", d
assert d["channels"]["a_sf"]["correlation"] > 0.99, d["channels"]["a_sf"]
EOF
awk -F, 'BEGIN { OFS = "," } /^#/ { print; next }
  !h { for (i = 1; i <= NF; i++) if ($i !~ /^(t|i_|f_exc_|z_r_)/) drop[i] = 1; h = 1 }
  { line = ""; for (i = 1; i <= NF; i++) if (!drop[i]) line = line (line == "" ? "" : ",") $i
    print line }' "$T/small.csv" > "$T/inputs.csv"
fit_fails 1 "none of the model's outputs" "$T/rep3" simulate --replay "$T/inputs.csv" -o "$T/rep3"
awk -F, 'BEGIN { OFS = "," } /^#/ { print; next }
  !h { for (i = 1; i <= NF; i++) if ($i ~ /^(z_r_|f_exc_)/) drop[i] = 1; h = 1 }
  { line = ""; for (i = 1; i <= NF; i++) if (!drop[i]) line = line (line == "" ? "" : ",") $i
    print line }' "$T/small.csv" > "$T/noroad.csv"
fit_fails 1 "the road that drove the car is unknown" "$T/rep4" simulate --replay "$T/noroad.csv" \
    -o "$T/rep4"
fit_fails 1 "the road that drove the car is unknown" "$T/b0" fit "$T/noroad.csv" -o "$T/b0" \
    --window-length 2
fit_fails 2 "--drive" "$T/rep5" simulate --replay "$T/alt.mat" --drive measured -o "$T/rep5"
# a zoom beyond the record is moved, and said so
"$M" simulate --replay "$T/alt.mat" --zoom 1000,1 --no-figures -o "$T/rep8" 2> "$T/rep8.err"
check "replay: a zoom beyond the record is named" grep -q "zoom 1000,1 lies beyond the compared record" "$T/rep8.err"
# the recording's protocol, currents and sensors: options for them would be ignored
fit_fails 2 "--fs does not apply to --replay" "$T/rep6" simulate --replay "$T/alt.mat" --fs 2000 -o "$T/rep6"
fit_fails 2 "--config does not apply to --replay" "$T/rep7" simulate --replay "$T/alt.mat" --config 3 -o "$T/rep7"

# Bad input.
printf 'f_Hz,absH_F_mr_fr,absH_F_mr_fl\n30,1,1\n40,1,1\n50,1,1\n' > "$T/far.csv"
fit_fails 1 "no valid frequency in the fitted band 1-25 Hz" "$T/b1" \
    fit "$T/alt.mat" --target "$T/far.csv" -o "$T/b1"
awk 'BEGIN { print "# fs = 1000"; print "f_exc_r,f_exc_l,a_sf";
             for (i = 0; i < 3000; i++) printf "12,12,%g\n", sin(i / 10) }' > "$T/nocur.csv"
fit_fails 1 "i_fr" "$T/b2" fit "$T/nocur.csv" -o "$T/b2"
fit_fails 2 "unknown parameter 'nope'" "$T/b3" fit "$T/alt.mat" --fit-params c_us,nope -o "$T/b3"
fit_fails 2 "--bounds c_us=400:900: bounds 400:900 of 'c_us'" "$T/b4" \
    fit "$T/alt.mat" --fit-params c_us --bounds c_us=400:900 -o "$T/b4"
check "bounds refusal gives the reason" grep -q "exclude its start value 300" "$T/err"
fit_fails 2 "not among the fitted" "$T/b5" \
    fit "$T/alt.mat" --fit-params c_us --bounds k_t_fr=1:2 -o "$T/b5"
fit_fails 2 "missing -o" "$T/b6" fit "$T/alt.mat"
fit_fails 1 "cannot open" "$T/b7" fit "$T/none.mat" -o "$T/b7"
fit_fails 2 "--bound-factor 0.5: " "$T/b8" fit "$T/alt.mat" --bound-factor 0.5 -o "$T/b8"
fit_fails 2 "--xtol 0: " "$T/b9" fit "$T/alt.mat" --xtol 0 -o "$T/b9"
fit_fails 2 "unknown option '--fit-param'" "$T/b10" fit "$T/alt.mat" --fit-param c_us -o "$T/b10"
# the simulator options of fit are checked by the library too
fit_fails 2 "--substeps 0: " "$T/b11" fit "$T/alt.mat" --substeps 0 -o "$T/b11"
no_tmp "no temporary folders after refused fits" "$T"

# Ctrl-C: the best point so far is written, exit status 130. (If the signal
# comes before the start point is evaluated — a slow sanitizer build on a busy
# machine — there is no point yet: try again with a longer wait.)
for wait_s in 4 20; do
    rm -rf "$T/int"
    "$M" fit "$T/alt.mat" --window-length 10 --no-render -o "$T/int" > /dev/null 2> "$T/stderr" &
    pid=$!
    sleep $wait_s
    kill -INT $pid
    wait $pid
    rc=$?
    grep -q "before the start point" "$T/stderr" || break
done
if [ $rc -eq 130 ]; then
    check "interrupted fit writes fitted.cfg" test -s "$T/int/fitted.cfg"
    check "summary marked interrupted" grep -q '"interrupted":[[:space:]]*true' "$T/int/summary.json"
    check "interrupt message names the best point" grep -q "best point so far" "$T/stderr"
    check "interrupt: one stderr line" test "$(wc -l < "$T/stderr")" -eq 1
    no_tmp "interrupted fit leaves no temporary folder" "$T"
    echo "interrupted: $(tail -1 "$T/stderr")"
else
    bad "interrupted fit exited $rc: $(cat "$T/stderr")"
fi
summary "cli_fit"
