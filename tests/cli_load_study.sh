#!/bin/bash
# mrsusp load-study end to end (SPEC §7): files and figures, the JSON fields,
# a sweep, determinism, and bad input (clear one-line errors, exit codes, no
# output left behind). $1 = the mrsusp binary.
set -u
BIN=${1:?usage: cli_load_study.sh path/to/mrsusp}
PY=/usr/bin/python3
. "$(dirname "$0")/cli_lib.sh"

# --help
check "--help exit code" eval '"$BIN" load-study --help > "$T/help.txt"'
check "--help describes --mass" grep -q -- '--mass' "$T/help.txt"

# Experiment-based study, short hold protocol, rendered figures.
if "$BIN" load-study -o "$T/exp" --protocol hold --hold 20 2> "$T/exp.err"; then
    for f in summary.json paths_experiment.csv paths_linear.csv params.cfg command.txt \
             magnitude.png magnitude.svg magnitude.csv magnitude.gp phase.png phase.svg \
             phase_change.png phase_change.svg phase_change.gp coherence.png \
             ident_unloaded/frf.csv ident_m460/summary.json; do
        check "experiment run writes $f" test -s "$T/exp/$f"
    done
    no_tmp "experiment run: no temporary file" "$T"
    check "experiment run: figures drawn without a warning" eval '! grep -q "not drawn" "$T/exp.err"'
    $PY - "$T/exp/summary.json" <<'EOF' && ok || bad "experiment summary.json fields"
import json, sys
d = json.load(open(sys.argv[1]))
assert d["source"] == "experiment"
for src in (d, d["linear_model"]):
    fr = src["first_resonance_hz"]
    for k in ("unloaded", "loaded"):
        assert len(fr[k]) == 2 and all(isinstance(x, float) for x in fr[k]), fr
        # the resonance falls with the load
    assert all(l < u for l, u in zip(fr["loaded"], fr["unloaded"])), fr
    for k in ("magnitude_ratio", "max_abs_phase_change_deg", "max_abs_phase_change_at_hz",
              "phase_change_at_loaded_resonance_deg"):
        assert len(src[k]) == 2, k
    lo, hi = d["analysed_band_hz"]
    assert all(lo <= f <= hi for f in src["max_abs_phase_change_at_hz"])
    assert all(0 <= x <= 180 for x in src["max_abs_phase_change_deg"])
    assert src["fxlms_condition_met"] == all(x < 90 for x in src["max_abs_phase_change_deg"])
    assert abs(src["mass_ratio"] - 460 / 300) < 1e-12
    assert all(0.4 < r < 0.9 for r in src["magnitude_ratio"]), src["magnitude_ratio"]
assert d["loaded"]["m_s_kg"] == 460 and abs(d["loaded"]["I_sp_kg_m2"] - 75 * 460 / 300) < 1e-9
assert isinstance(d["coherence_drops"], list) and isinstance(d["notes"], list)
assert len(d["per_mass"]) == 1
assert d["experiment"]["protocol"] == "hold" and d["experiment"]["seed"] == 1
EOF
    # Determinism: the same command again gives the same bytes.
    check "second experiment run" "$BIN" load-study -o "$T/exp2" --protocol hold --hold 20 \
        --no-figures
    check "summary.json is the same in identical runs" \
        cmp -s <(grep -v '"command"' "$T/exp/summary.json") <(grep -v '"command"' "$T/exp2/summary.json")
    check "paths_experiment.csv is the same in identical runs" \
        cmp -s <(grep -v '^# command' "$T/exp/paths_experiment.csv") \
               <(grep -v '^# command' "$T/exp2/paths_experiment.csv")
else
    bad "experiment run failed: $(cat "$T/exp.err")"
fi

# A sweep with the linearised model only (no figures rendered).
if "$BIN" load-study -o "$T/sweep" --linear-only --mass 380,460,540 --no-render \
        2> "$T/sweep.err"; then
    check "linear-only run writes no experiment files" test ! -e "$T/sweep/paths_experiment.csv"
    check "sweep writes magnitude.gp" test -s "$T/sweep/magnitude.gp"
    check "--no-render draws nothing" test ! -e "$T/sweep/magnitude.png"
    $PY - "$T/sweep/summary.json" <<'EOF' && ok || bad "sweep summary.json"
import json, sys
d = json.load(open(sys.argv[1]))
assert d["source"] == "linear_model" and "experiment" not in d
pm = d["per_mass"]
assert [m["mass_kg"] for m in pm] == [380, 460, 540]
f = [m["linear_model"]["first_resonance_hz"]["loaded"][0] for m in pm]
assert f[0] > f[1] > f[2], f
r = [m["linear_model"]["magnitude_ratio"][0] for m in pm]
assert r[0] > r[1] > r[2], r
assert d["first_resonance_hz"] == pm[0]["linear_model"]["first_resonance_hz"]
EOF
else
    bad "sweep run failed: $(cat "$T/sweep.err")"
fi

# A sweep with the experiment (short hold; the magnitude ratio falls with the mass).
if "$BIN" load-study -o "$T/xsweep" --protocol hold --hold 20 --mass 380,540 --no-figures \
        --no-ident-outputs 2> "$T/xsweep.err"; then
    $PY - "$T/xsweep/summary.json" <<'EOF' && ok || bad "experiment sweep summary.json"
import json, sys
d = json.load(open(sys.argv[1]))
pm = d["per_mass"]
assert [m["mass_kg"] for m in pm] == [380, 540]
for b in range(2):
    r = [m["experiment"]["magnitude_ratio"][b] for m in pm]
    assert 1 > r[0] > r[1] > 0.4, r
    p = [m["experiment"]["max_abs_phase_change_deg"][b] for m in pm]
    assert p[0] < p[1], p
assert d["magnitude_ratio"] == pm[0]["experiment"]["magnitude_ratio"]
assert any("resolution" in n for n in d["notes"]), d["notes"]
EOF
    check "--no-ident-outputs writes no ident folders" test ! -e "$T/xsweep/ident_m380"
else
    bad "experiment sweep failed: $(cat "$T/xsweep.err")"
fi

# Bad input: exit code, one line on stderr naming the problem, nothing written.
bad_input() { # expected-exit needle args...
    local want=$1 needle=$2
    shift 2
    expect_fail "load-study $*" "$want" "$needle" -- "$BIN" load-study -o "$T/bad" "$@"
    grep -q "^mrsusp load-study: .*$needle" "$T/err" && ok ||
        bad "load-study $*: message lacks 'mrsusp load-study: ...$needle': $(cat "$T/err")"
    expect_absent "load-study $*" "$T/bad"
    rm -rf "$T/bad"
}
# the library's range of the masses, reported against the option
bad_input 2 "--mass 0: " --mass 0 --linear-only
bad_input 2 "--mass -460: " --mass -460
bad_input 2 "--mass: 'abc' is not a number" --mass abc
bad_input 2 "--mass 460,-1: " --mass 460,-1
check "the mass at fault is named" grep -q -- "-1 kg" "$T/err"
bad_input 2 "listed twice" --mass 460,460 --linear-only
bad_input 2 "unknown option '--bogus'" --bogus
bad_input 2 "--band" --band 25,1.2
bad_input 2 "--linear-hysteresis" --linear-hysteresis maybe
bad_input 2 "unexpected argument" extra
expect_fail "missing -o is reported" 2 "missing -o DIR" -- "$BIN" load-study --mass 460
# Unwritable output: a folder below a regular file.
touch "$T/plainfile"
"$BIN" load-study -o "$T/plainfile/out" --linear-only > /dev/null 2> "$T/unw.err"
rc=$?
check "unwritable output: exit 1" test "$rc" -eq 1
check "unwritable output: the message names it" grep -q "plainfile" "$T/unw.err"
expect_absent "unwritable output" "$T/plainfile/out"
# A window that does not fit the hold: the pipeline's error, no output.
bad_input 1 "experiment, m_s = 300 kg" --protocol hold --hold 10 --window-length 48
no_tmp "no temporary folder after the refused runs" "$T"

# Ctrl-C during the computation: exit 130, nothing left.
"$BIN" load-study -o "$T/int" --protocol hold --hold 300 --no-figures > /dev/null 2> "$T/int.err" &
pid=$!
sleep 1
kill -INT "$pid"
wait "$pid"
rc=$?
check "SIGINT: exit 130" test "$rc" -eq 130
expect_absent "SIGINT: no output folder" "$T/int"
no_tmp "SIGINT: no temporary folder" "$T"
check "SIGINT: one line naming the interrupt" eval 'test "$(wc -l < "$T/int.err")" -eq 1 && grep -qi interrupt "$T/int.err"'

# A window too short for the band: the identification's warning on stderr
# (the verdicts rest on 2 bins; it was only in the summary.json)
"$BIN" load-study --protocol hold --hold 2.5 --mass 460 --no-figures -o "$T/short" 2>"$T/short.err"
check "a short window: exit 0" test $? -eq 0
check "a short window: the identification's warning for each mass" \
  eval 'test "$(grep -c "warning: m_s = .* kg: Welch segments" "$T/short.err")" -eq 2'

summary "cli_load_study"
