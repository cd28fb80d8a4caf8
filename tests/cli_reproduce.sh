#!/usr/bin/env bash
# End-to-end test of `mrsusp reproduce --quick`: the report with the SPEC §9
# table, every figure it names (PNG and SVG), summary.json, the per-case
# folders, determinism for a seed, and the error contract (one line on
# stderr, non-zero exit). $1 is the mrsusp binary.
set -u
BIN=$(readlink -f "${1:?usage: cli_reproduce.sh path/to/mrsusp [full]}")
PY=/usr/bin/python3
. "$(dirname "$0")/cli_lib.sh"

MODE=${2:-quick}

# --- the full run (ctest -L slow): the paper's protocol, under 5 minutes -----
if [ "$MODE" = full ]; then
  start=$(date +%s)
  if "$BIN" reproduce -o "$T/full" >"$T/out" 2>"$T/err"; then
    ok
    secs=$(( $(date +%s) - start ))
    echo "reproduce (full) took ${secs} s"
    if grep -qa __asan_init "$BIN"; then ok
    else [ "$secs" -lt 300 ] && ok || bad "the full run took ${secs} s (limit 300)"; fi
    $PY - "$T/full/summary.json" <<'PYEOF' && ok || bad "full summary.json content"
import json, sys
d = json.load(open(sys.argv[1]))
assert d["quick"] is False and d["protocol"]["fs_hz"] == 10000
assert all(c["identified"] for c in d["cases"][1:])
# the fit from Table 2 put off finds Table 2 back (issue 5: within 5 %)
fit = d["fit"]
assert fit["ran"], fit
truth = {"c_us": 300.0, "k_t_fr": 75000.0, "zeta_res": 0.04, "g_res": 8.42e-4}
for k, v in fit["fitted"].items():
    assert abs(v - truth[k]) <= 0.05 * truth[k], (k, v)
assert fit["error_after"] < 0.1 * fit["error_before"], fit
ld = d["load_study"]
assert ld["ran"] and all(ld["experiment"]["fxlms_condition_met"]), ld
for b in range(2):  # the first resonance falls with the load
    assert ld["experiment"]["first_resonance_loaded_hz"][b] < ld["experiment"]["first_resonance_unloaded_hz"][b]
PYEOF
    for f in figures/fig07_force.png figures/fig10_coherence.png figures/fig11_abs_h.png \
             fit/fit.png load_study/magnitude.png load_study/phase.png config4/recording.mat; do
      [ -s "$T/full/$f" ] && ok || bad "full run: missing $f"
    done
  else
    bad "reproduce (full) failed: $(cat "$T/err")"
  fi
  summary "cli_reproduce (full)"
  exit
fi

# --- bad input first (cheap) -----------------------------------------------
: >"$T/afile"
expect_fail "unwritable -o" 1 "$T/afile" -- "$BIN" reproduce --quick -o "$T/afile/out"
expect_fail "unknown option" 2 "unknown option '--bogus'" -- "$BIN" reproduce --bogus -o "$T/x"
expect_fail "bad seed" 2 "--seed" -- "$BIN" reproduce --seed abc -o "$T/x"
expect_fail "unknown key" 2 "unknown parameter" -- "$BIN" reproduce --set nope=1 -o "$T/x"
expect_fail "extra argument" 2 "unexpected argument" -- "$BIN" reproduce --quick extra -o "$T/x"
[ ! -e "$T/x/report.md" ] && ok || bad "report left after a usage error"

# --- the quick chain ---------------------------------------------------------
start=$(date +%s)
if "$BIN" reproduce --quick -o "$T/q" >"$T/out" 2>"$T/err"; then
  ok
  secs=$(( $(date +%s) - start ))
  echo "reproduce --quick took ${secs} s"
  # The one-minute promise holds for a release build (a sanitizer build is slower).
  if grep -qa __asan_init "$BIN"; then ok
  else [ "$secs" -lt 60 ] && ok || bad "--quick took ${secs} s (limit 60)"; fi
  R="$T/q/report.md"
  [ -s "$R" ] && ok || bad "no report.md"
  grep -q '^| quantity | paper | mrsusp | difference | note |$' "$R" && ok || bad "report lacks the table header"
  for row in "force amplitude at the 12 Hz hold, constant 0.36 A" \
             "correlation coefficient, config 1" "max normalised cross-correlation, config 4" \
             "multiple coherence" "peak of \\|H\\|" "first resonance, identified" \
             "second resonance" "wheel-related minima" "exciter resonance" \
             "first resonance, model unloaded" "largest phase change" \
             "magnitude with passengers" "modulation: 5 Hz current band"; do
    grep -qF -- "| $row" "$R" && ok || bad "report lacks the row '$row'"
  done
  # The paper's values stand beside ours.
  grep -q '| 0.37 → 0.06 |' "$R" && grep -q '| 0.75 → 0.14 |' "$R" && ok || bad "paper correlations missing"
  # Every figure the report names exists, as PNG and SVG.
  figs=$(grep -o '](\([^)]*\)\.png)' "$R" | sed 's/^](//; s/\.png)$//')
  nfig=0
  for f in $figs; do
    nfig=$((nfig + 1))
    [ -s "$T/q/$f.png" ] && ok || bad "figure $f.png named in the report is missing"
    [ -s "$T/q/$f.svg" ] && ok || bad "figure $f.svg missing"
    head -c 8 "$T/q/$f.png" | od -An -c | grep -q 'P   N   G' && ok || bad "$f.png is not a PNG"
  done
  for need in figures/fig07_force figures/fig10_coherence figures/fig11_abs_h config2/ident/psd; do
    echo "$figs" | grep -qx "$need" && ok || bad "report does not show $need"
  done
  [ "$nfig" -ge 6 ] && ok || bad "only $nfig figures in the report"
  grep -q '^## Beyond the paper: the identified paths in closed loop' "$R" && ok \
    || bad "report lacks the Beyond the paper section"
  grep -q '^| fxlms | 300 |' "$R" && ok || bad "report lacks the FxLMS row"
  echo "$figs" | grep -qx control/psd && ok || bad "report does not show control/psd"
  # The HTML page names the same figures.
  grep -q '<img src="figures/fig07_force.png"' "$T/q/report.html" && ok || bad "report.html lacks Fig. 7"
  # Machine-readable numbers.
  if $PY - "$T/q/summary.json" <<'PYEOF'
import json, math, sys
d = json.load(open(sys.argv[1]))
assert d["quick"] is True
cases = d["cases"]
assert [c["name"] for c in cases] == ["constant", "config1", "config2", "config3", "config4"]
for c in cases[1:]:
    assert c["identified"], c["name"]
    r = c["correlation"]
    for k in ("coefficient_before", "coefficient_after",
              "max_normalised_xcorr_before", "max_normalised_xcorr_after"):
        assert r[k] is not None and -1.0 <= r[k] <= 1.0, (c["name"], k, r[k])
    # harmonic removal lowers the cross-correlation of the forces (SPEC §5.5)
    assert r["max_normalised_xcorr_after"] < r["max_normalised_xcorr_before"], c["name"]
    p = c["paths"]
    assert 1e-4 < p["peak_abs_h"][0] < 1e-1 and 1e-4 < p["peak_abs_h"][1] < 1e-1, p
f = cases[0]["force_F_sa_fl"]
assert 50 < f["hold_amplitude_n"] < 5000, f
assert len(d["table"]) >= 25, len(d["table"])
for row in d["table"]:
    for k in ("section", "quantity", "paper", "mrsusp", "difference", "note"):
        assert isinstance(row[k], str), (row, k)
nat = d["natural_frequencies_undamped_hz"]
assert abs(nat[1] - 1.35) < 0.05 and abs(nat[8] - 18.25) < 0.1, nat
# The extrema (mrs_find_extrema): interior ones of their bands, near the
# modes they belong to (the oscillator at 5.5 Hz, the front wheels at 15.3
# and 18.3 Hz), and the linearised paths' first resonance near the body modes.
for c in cases[1:]:
    p = c["paths"]
    for b in range(2):
        assert 4.0 < p["second_resonance_hz"][b] < 7.5, (c["name"], p)
        assert 13.0 < p["wheel_minimum_hz"][b] < 20.0, (c["name"], p)
        assert p["exciter_resonance_hz"][b] is None or 7.5 < p["exciter_resonance_hz"][b] < 10.0
lin = d["linear_first_resonance_hz"]
assert all(1.3 < x < 1.6 for x in lin), lin
# Beyond the paper: config 2's paths in closed loop
ctl = d["control"]
assert ctl["ran"] is True, ctl
cs = ctl["controllers"]
for k in ("passive_best", "skyhook", "fxlms", "fxlms_loaded", "fxlms_delayed"):
    assert k in cs and 0 < cs[k]["rms_a_sf_wk"] < cs[k]["rms_a_sf"], k
assert cs["passive_best"]["wk_vs_passive_db"] <= 0
assert cs["fxlms_loaded"]["m_s_kg"] == 460
assert any("delayed" in v and "does not converge" in v for v in ctl["verdict"]), ctl["verdict"]
assert any("unloaded" in v and " converges" in v for v in ctl["verdict"]), ctl["verdict"]
PYEOF
  then ok; else bad "summary.json content"; fi
  # Each step can be opened on its own.
  for f in params.cfg command.txt config2/recording.mat config2/ident/frf.csv \
           config2/ident/summary.json constant/recording.mat config4/ident/bode.png \
           control/summary.json control/spath/spath.json control/fxlms/recording.mat; do
    [ -s "$T/q/$f" ] && ok || bad "missing $f"
  done
  find "$T/q" -name '*.tmp' | grep -q . && bad "temporary files left" || ok
  # The kept recordings are plain MAT v5 by default (the first element a
  # miMATRIX, 14; read by mapping), zlib-compressed (miCOMPRESSED, 15) with
  # --compress, and both hold the same samples.
  if "$BIN" reproduce --quick --compress --no-fit --no-load-study --no-damper --no-control \
       --no-render -o "$T/qz" >/dev/null 2>"$T/err_qz"; then
    $PY - "$T/q/config2/recording.mat" "$T/qz/config2/recording.mat" <<'PYEOF' && ok || bad "recording.mat flavours"
import struct, sys, zlib
def first_tag(path):
    with open(path, "rb") as f:
        f.seek(128)
        return struct.unpack("<I", f.read(4))[0]
plain, packed = sys.argv[1:3]
assert first_tag(plain) == 14, first_tag(plain)
assert first_tag(packed) == 15, first_tag(packed)
try:
    import numpy as np, scipy.io
except ImportError:
    sys.exit(0)
a, b = scipy.io.loadmat(plain), scipy.io.loadmat(packed)
# the channels (the metadata records each run's own command line)
names = [k for k in a if not k.startswith("__") and a[k].dtype.kind == "f"]
assert len(names) > 10 and all(k in b for k in names), names
for k in names:
    assert np.array_equal(a[k], b[k]), k
PYEOF
    grep -q -- '^mrsusp simulate .* --compress -o recording.mat$' "$T/qz/config2/command.txt" \
      && ok || bad "command.txt's simulate lacks --compress"
    grep -q -- '--compress' "$T/q/config2/command.txt" && bad "command.txt: --compress by default" || ok
  else
    bad "reproduce --quick --compress failed: $(cat "$T/err_qz")"
  fi
  # The single commands in config2/command.txt repeat that step exactly.
  mkdir "$T/eq" && cp "$T/q/config2/params.cfg" "$T/eq/"
  grep -E '^mrsusp (simulate|identify) ' "$T/q/config2/command.txt" >"$T/eq/cmds"
  [ "$(wc -l <"$T/eq/cmds")" -eq 2 ] && ok || bad "config2/command.txt lacks the single commands"
  (cd "$T/eq" && while read -r prog args; do eval "\"$BIN\" $args" 2>/dev/null; done <cmds)
  cmp -s <(grep -v '^#' "$T/eq/ident/frf.csv") <(grep -v '^#' "$T/q/config2/ident/frf.csv") \
    && ok || bad "the single commands of config2/command.txt do not repeat its frf.csv"
else
  bad "reproduce --quick failed: $(cat "$T/err")"
fi

# --- determinism: the same seed gives the same numbers, fit included ---------
# (the fit runs its starts in parallel threads; the result must not depend on them)
for d in d1 d2; do
  "$BIN" reproduce --quick --seed 7 --no-load-study --no-damper --no-control --no-render \
    --no-recordings -o "$T/$d" >/dev/null 2>"$T/err_$d" || bad "determinism run $d: $(cat "$T/err_$d")"
done
if [ -s "$T/d1/summary.json" ] && [ -s "$T/d2/summary.json" ]; then
  $PY - "$T/d1/summary.json" "$T/d2/summary.json" <<'PYEOF' && ok || bad "same seed, different numbers"
import json, sys
def strip(x):
    if isinstance(x, dict):
        return {k: strip(v) for k, v in x.items() if not k.startswith("time") and k != "command"}
    if isinstance(x, list):
        return [strip(v) for v in x]
    return x
a, b = (strip(json.load(open(p))) for p in sys.argv[1:3])
assert a == b
assert a["fit"]["ran"] is True
PYEOF
  cmp -s <(grep -v '^#' "$T/d1/config2/ident/frf.csv") <(grep -v '^#' "$T/d2/config2/ident/frf.csv") \
    && ok || bad "frf.csv differs for the same seed"
  # The steps turned off are reported as absent: in the notes and in their rows.
  $PY - "$T/d1/summary.json" <<'PYEOF' && ok || bad "steps turned off not reported as absent"
import json, sys
d = json.load(open(sys.argv[1]))
assert d["load_study"]["ran"] is False and d["damper"]["loops_ran"] is False
assert any("load study" in n and "not run" in n for n in d["notes"]), d["notes"]
assert any("damper figures" in n and "not run" in n for n in d["notes"]), d["notes"]
rows = {r["quantity"]: r for r in d["table"]}
assert rows["magnitude with passengers"]["mrsusp"] == "not run"
assert rows["loops grow with frequency at 1.4 A (Fig. 4b)"]["mrsusp"] == "not run"
assert rows["model fit on config 2 (eq. 17), log-|H| error"]["mrsusp"] != "not run"
assert "available" not in d["fit"] and "available" not in d["load_study"]
PYEOF
fi

summary cli_reproduce
