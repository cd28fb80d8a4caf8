#!/bin/bash
# mrsusp spath and mrsusp control end to end (SPEC §10, issue 10): the chain
# from the simulated identification to controllers in closed loop, its files
# and figures, the recordings readable by 'identify', a measured FRF through
# --frf, determinism, and bad input (one clear line, exit status, nothing left
# behind). $1 = the mrsusp binary.
set -u
BIN=${1:?usage: cli_control.sh path/to/mrsusp}
PY=/usr/bin/python3
. "$(dirname "$0")/cli_lib.sh"

check "control --help" eval '"$BIN" control --help > "$T/help.txt"'
for o in --frf --controllers --loaded-mass --delayed-model --scenario --mu --bias --fs-c; do
    check "control --help describes $o" grep -q -- "$o" "$T/help.txt"
done
check "spath --help" eval '"$BIN" spath --help | grep -q -- --delay-search'

# The whole chain, short runs: the identification experiment, the models, the
# passive sweep, Skyhook and the FxLMS, robustness on the loaded car, the
# delayed model and the linearised car.
SHORT=(--duration 8 --controllers passive,skyhook,fxlms --passive-step 0.7
       --linear-duration 10)
if "$BIN" control -o "$T/c" "${SHORT[@]}" 2> "$T/c.err"; then
    for f in summary.json params.cfg command.txt psd.csv psd.png psd.svg running_rms.png \
             currents.png weights.png weights.csv identification/frf.csv \
             identification/summary.json spath/spath.json spath/frf.csv spath/spath_errors.csv \
             passive_best/recording.mat passive_best/params.cfg fxlms/recording.mat \
             skyhook/recording.mat fxlms_loaded/recording.mat fxlms_loaded/params.cfg \
             passive_loaded/recording.mat fxlms_delayed/recording.mat; do
        check "control writes $f" test -s "$T/c/$f"
    done
    no_tmp "control: no temporary file" "$T"
    $PY - "$T/c/summary.json" <<'EOF' && ok || bad "control summary.json fields"
import json, math, sys
d = json.load(open(sys.argv[1]))
c = d["controllers"]
assert set(c) == {"passive_best", "skyhook", "fxlms", "passive_loaded", "fxlms_loaded",
                  "fxlms_delayed"}, set(c)
for name, e in c.items():
    for k in ("rms_a_sf", "rms_a_sf_wk", "harmonic_a_sf", "rms_deflection_fr",
              "rms_tire_force_fr", "i_min", "i_max", "wk_vs_passive_db"):
        assert isinstance(e[k], (int, float)) and math.isfinite(e[k]), (name, k, e[k])
    assert 0 <= e["i_min"] <= e["i_max"] <= 1.4, name
    assert isinstance(e["energy_violations"], int), name
    assert e["energy_violations"] == 0, name
    # the Wk weighting attenuates the 12 Hz hold: below the plain RMS
    assert e["rms_a_sf_wk"] < e["rms_a_sf"], name
sweep = d["passive_sweep"]
wk = sweep["rms_a_sf_wk"]
assert sweep["current_a"] == [0, 0.7, 1.4], sweep
assert c["passive_best"]["rms_a_sf_wk"] == min(wk)
# the relative figure is the ratio it says (against the sweep's 0 A run)
e = c["fxlms"]
assert abs(e["wk_vs_passive_db"] - 20 * math.log10(e["rms_a_sf_wk"] / wk[0])) < 1e-9
lin = d["linear_car"]
assert set(lin) == {"unloaded", "loaded", "delayed"}, set(lin)
assert lin["unloaded"]["converged"] and lin["unloaded"]["attenuation_db"] < -20
assert not lin["delayed"]["converged"] and lin["delayed"]["model_phase_error_deg"] > 120
assert d["robustness"]["delayed_phase_error_deg_at_f0"] > 120
for p in ("r", "l"):
    assert d["paths"][p]["kind"] == "iir" and d["paths"][p]["fs_hz"] == 500
assert isinstance(d["verdict"], list) and len(d["verdict"]) >= 3
assert any("90" in v or "phase" in v for v in d["verdict"])
EOF
    # the recordings are SPEC §11 recordings: 'identify' reads them
    check "a controller's recording identifies" "$BIN" identify "$T/c/fxlms/recording.mat" \
        -o "$T/c_id" --window-length 6 --no-figures
    # 'spath' on the same FRF with the same options gives the study's models
    check "spath on the identification's FRF" "$BIN" spath "$T/c/identification/frf.csv" \
        -o "$T/s" --no-figures
    $PY - "$T/s/spath.json" "$T/c/spath/spath.json" <<'EOF' && ok || bad "spath CLI = the study's models"
import json, sys
a = json.load(open(sys.argv[1]))["paths"]
b = json.load(open(sys.argv[2]))["paths"]
assert list(a) == list(b), (list(a), list(b))
for k in a:
    assert a[k]["b"] == b[k]["b"] and a[k]["a"] == b[k]["a"], k
EOF
    # a measured FRF: no identification, the same paths give the same models
    check "control --frf" "$BIN" control -o "$T/f" --frf "$T/c/spath/frf.csv" --duration 8 \
        --controllers passive,fxlms --passive-step 0.7 --linear-duration 0 --loaded-mass 0 \
        --no-figures
    expect_absent "control --frf: no identification folder" "$T/f/identification"
    expect_fail "control --frf with an experiment option" 2 "which --frf replaces" -- \
      "$BIN" control -o "$T/f2x" --frf "$T/c/spath/frf.csv" --config 3
    $PY - "$T/f/summary.json" "$T/c/summary.json" <<'EOF' && ok || bad "control --frf summary"
import json, sys
f = json.load(open(sys.argv[1]))
c = json.load(open(sys.argv[2]))
# no loaded car: the delayed model still runs
assert set(f["controllers"]) == {"passive_best", "fxlms", "fxlms_delayed"}, set(f["controllers"])
assert f["linear_car"] == {} or "linear_car" not in f or not f["linear_car"]
# the same FRF, models, scenario and seed: the same FxLMS run
assert f["controllers"]["fxlms"]["rms_a_sf"] == c["controllers"]["fxlms"]["rms_a_sf"]
EOF
    # determinism: the same command, the same numbers (wall time and command aside)
    check "control again" "$BIN" control -o "$T/f2" --frf "$T/c/spath/frf.csv" --duration 8 \
        --controllers passive,fxlms --passive-step 0.7 --linear-duration 0 --loaded-mass 0 \
        --no-figures
    check "control is deterministic" cmp -s \
        <(grep -v -e '"command"' -e '"time_s"' "$T/f/summary.json") \
        <(grep -v -e '"command"' -e '"time_s"' "$T/f2/summary.json")
else
    bad "control run failed: $(cat "$T/c.err")"
fi

# Bad input: one line naming what is wrong, nothing written.
expect_fail "unknown controller" 2 "unknown controller 'lqr'" -- \
    "$BIN" control -o "$T/bad1" --controllers passive,lqr
expect_absent "unknown controller: no folder" "$T/bad1"
expect_fail "mu out of range" 2 "mu = 5 outside (0, 1]" -- "$BIN" control -o "$T/bad2" --mu 5
# refused before the identification runs (it was found after 1.4 s of it,
# naming running_window, which has no option)
expect_fail "an empty controller list" 2 "names no controller" -- "$BIN" control -o "$T/bad_none" --controllers ""
expect_fail "a duration within the running RMS window" 2 "must exceed the running RMS window of 4 s" -- \
  timeout 1 "$BIN" control -o "$T/bad_dur" --duration 4
expect_fail "record rate not a divisor" 2 "--record-fs 3000: 3000 Hz does not divide" -- \
    "$BIN" control -o "$T/bad3" --record-fs 3000
expect_fail "missing FRF" 1 "$T/none.csv" -- "$BIN" control -o "$T/bad4" --frf "$T/none.csv"
expect_absent "missing FRF: no folder" "$T/bad4"
expect_fail "unknown scenario" 2 "'bumpy'" -- "$BIN" control -o "$T/bad5" --scenario bumpy
expect_fail "spath without a file" 2 "missing the frf.csv file" -- "$BIN" spath -o "$T/bad6"
if [ -s "$T/c/spath/frf.csv" ]; then
    # a non-finite H: the reader names the line
    awk -F, 'BEGIN{OFS=","} /^[0-9]/ && !done {$2="nan"; done=1} {print}' \
        "$T/c/spath/frf.csv" > "$T/nan.csv"
    expect_fail "FRF with a NaN" 1 "nan.csv:" -- "$BIN" control -o "$T/bad7" --frf "$T/nan.csv"
    expect_absent "FRF with a NaN: no folder" "$T/bad7"
    # no bin inside the band (a table cut below 0.5 Hz): the path and the band named
    awk -F, '!/^[0-9]/ || $1 < 0.5' "$T/c/spath/frf.csv" > "$T/low.csv"
    expect_fail "no bin in the band" 1 "path F_mr_fr: no used bin in the band [1, 25] Hz" -- \
        "$BIN" spath "$T/low.csv" -o "$T/bad8"
    expect_absent "no bin in the band: no folder" "$T/bad8"
    expect_fail "control: no bin in the band" 1 "path models: path F_mr_fr: no used bin" -- \
        "$BIN" control --frf "$T/low.csv" -o "$T/bad9"
    # a band past the models' Nyquist frequency
    expect_fail "band past Nyquist" 1 "reaches the Nyquist frequency 250 Hz" -- \
        "$BIN" spath "$T/c/spath/frf.csv" -o "$T/bad10" --band 300,400
fi

summary cli_control
