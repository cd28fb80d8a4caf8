#!/usr/bin/env bash
# End-to-end tests of the command line as a new user runs it: help, params,
# simulate and identify, and the error contract (one line on stderr, non-zero
# exit, no output file left behind). $1 is the mrsusp binary.
set -u
BIN=${1:?usage: cli_basic.sh path/to/mrsusp}
. "$(dirname "$0")/cli_lib.sh"

# --- help and version ------------------------------------------------------
top_help() { "$BIN" --help >"$T/h" 2>&1 && grep -q simulate "$T/h" && grep -q identify "$T/h"; }
check "--help lists the commands" top_help
check "--version" eval '"$BIN" --version | grep -q "^mrsusp [0-9]"'
cmd_help() { "$BIN" "$1" --help >"$T/h" 2>&1 && grep -q "usage: mrsusp $1" "$T/h"; }
for c in simulate identify params damper fit load-study reproduce; do
  check "$c --help" cmd_help "$c"
done
expect_fail "unknown command" 2 "unknown command 'bogus'" -- "$BIN" bogus

# --- params ----------------------------------------------------------------
check "params prints the defaults" eval '"$BIN" params >"$T/p.cfg" && grep -q "^k_t_fl = 110000" "$T/p.cfg"'
check "params -o" "$BIN" params --set c_us=450 --set k_t_fr=80000 -o "$T/p2.cfg"
expect_fail "params --keys with -o" 2 "give one of them" -- "$BIN" params --keys -o "$T/keys.cfg"
expect_absent "params --keys with -o: no file" "$T/keys.cfg"
params_load_back() {
  "$BIN" params --params "$T/p2.cfg" >"$T/p3.cfg" && grep -q '^c_us_rl = 450' "$T/p3.cfg" &&
    grep -q '^k_t_fr = 80000' "$T/p3.cfg"
}
check "params --params loads back what -o wrote" params_load_back
expect_fail "unknown key" 2 "unknown parameter 'bogus'" -- "$BIN" params --set bogus=1
expect_fail "negative mass: a bad --set value, usage (2)" 2 "--set m_s=-3" -- "$BIN" params --set m_s=-3
expect_fail "bad value" 2 "k_t" -- "$BIN" params --set k_t=abc
printf 'm_s = 300.0;\nk_t_fr = ;\n' >"$T/bad.cfg"
expect_fail "cfg syntax" 1 "bad.cfg:2" -- "$BIN" params --params "$T/bad.cfg"

# --- simulate: bad options leave no file ------------------------------------
expect_fail "mean out of range" 2 "--current-mean 3: " -- "$BIN" simulate --current-mean 3 -o "$T/r.csv"
expect_absent "no file after a bad mean" "$T/r.csv"
expect_fail "negative std" 2 "--current-std -1: " -- "$BIN" simulate --current-std -1 -o "$T/r.csv"
expect_fail "bad fs" 2 "--fs" -- "$BIN" simulate --fs abc -o "$T/r.csv"
expect_fail "bad protocol" 2 "protocol" -- "$BIN" simulate --protocol sideways -o "$T/r.csv"
expect_fail "bad integrator" 2 "integrator" -- "$BIN" simulate --integrator euler -o "$T/r.csv"
expect_fail "bad extension" 2 ".csv or .mat" -- "$BIN" simulate -o "$T/r.txt"
expect_fail "unwritable" 1 "/nonexistent-dir" -- "$BIN" simulate --protocol hold --hold 1 -o /nonexistent-dir/r.csv
expect_fail "unknown key in simulate" 2 "unknown parameter" -- "$BIN" simulate --set nope=1 -o "$T/r.csv"
expect_fail "negative mass in simulate: usage (2)" 2 "--set m_u_rl=-1" -- "$BIN" simulate --set m_u_rl=-1 -o "$T/r.csv"
# a setting that clashes with another one (here its default) is named
expect_fail "a dip longer than its period" 2 "--sync-duration 5: " -- "$BIN" simulate --sync-duration 5 -o "$T/r.csv"
no_tmp "no temporary files after refused simulations" "$T"

# --- simulate + identify, a short hold run ---------------------------------
SIM=(simulate --protocol hold --hold 12 --settle 2 --fs 2000 --seed 3)
if ! "$BIN" "${SIM[@]}" -o "$T/rec.csv" 2>"$T/err"; then
  bad "simulate failed: $(cat "$T/err")"
  summary "cli_basic"
  exit 1
fi
ok
check "simulate metadata" eval 'grep -q "^# seed = 3" "$T/rec.csv" && grep -q "^# param.k_t_fl = " "$T/rec.csv"'
check "simulate channels" eval 'head -c 20000 "$T/rec.csv" | grep -q F_sa_fr'
# Determinism: the same command line (it is recorded in the file) gives the same bytes.
same_seed_same_bytes() {
  mv "$T/rec.csv" "$T/rec_first.csv" && "$BIN" "${SIM[@]}" -o "$T/rec.csv" 2>/dev/null &&
    cmp -s "$T/rec.csv" "$T/rec_first.csv"
}
check "same seed gives the same file" same_seed_same_bytes

check "identify runs" "$BIN" identify "$T/rec.csv" --window-length 10 --no-render -o "$T/id"
for f in frf.csv summary.json params.cfg command.txt bode.csv bode.gp coherence.gp psd.gp; do
  check "identify writes $f" test -s "$T/id/$f"
done
check "frf.csv header" eval 'head -20 "$T/id/frf.csv" | grep -q "^f_Hz,absH_F_mr_fr,argH_F_mr_fr_deg,reH_F_mr_fr,imH_F_mr_fr,absH_F_mr_fl"'
check "summary.json content" /usr/bin/python3 -c "import json; d=json.load(open('$T/id/summary.json')); \
assert 'correlation' in d and 'before' in d['correlation']; assert d['welch']['nsegments']==8"
expect_fail "missing channel" 1 "missing channel 'a_zz'" -- "$BIN" identify "$T/rec.csv" --output a_zz -o "$T/id2"
expect_absent "nothing left after a missing channel" "$T/id2"
expect_fail "window too long" 1 "window" -- "$BIN" identify "$T/rec.csv" -o "$T/id3"
expect_fail "same input twice" 2 "twice" -- "$BIN" identify "$T/rec.csv" --inputs F_mr_fr,F_mr_fr -o "$T/id4"
expect_fail "identify no -o" 2 "-o DIR" -- "$BIN" identify "$T/rec.csv"
expect_fail "identify bad file" 1 "nothere.csv" -- "$BIN" identify "$T/nothere.csv" -o "$T/id5"
# Channel mapping: rename a_sf and map it back.
sed '0,/a_sf \[/s/a_sf \[/Accel [/' "$T/rec.csv" >"$T/renamed.csv"
check "identify --map" "$BIN" identify "$T/renamed.csv" --map a_sf=Accel --window-length 10 --no-figures -o "$T/id6"
# MAT round trip through simulate.
mat_round_trip() {
  "$BIN" "${SIM[@]}" -o "$T/rec.mat" 2>/dev/null &&
    "$BIN" identify "$T/rec.mat" --window-length 10 --no-figures -o "$T/id7" 2>"$T/err"
}
check "MAT simulate + identify" mat_round_trip
# matio is loaded only for the files that need it (src/io/matio_lazy.h): the
# binary does not link it, a compressed file still reads through it.
check "the binary does not link matio" eval '! ldd "$BIN" | grep -q libmatio'
compressed_mat() {
  "$BIN" "${SIM[@]}" --compress -o "$T/recz.mat" 2>/dev/null &&
    "$BIN" identify "$T/recz.mat" --window-length 10 --no-figures -o "$T/id8" 2>"$T/err" &&
    cmp -s <(grep -v '^#' "$T/id7/frf.csv") <(grep -v '^#' "$T/id8/frf.csv")
}
check "compressed MAT (through matio) identifies as the plain one" compressed_mat
copied_mat() {
  MRSUSP_NO_MMAP=1 MRSUSP_MALLOC=system "$BIN" identify "$T/rec.mat" --window-length 10 \
    --no-figures -o "$T/id9" 2>"$T/err" &&
    cmp -s <(grep -v '^#' "$T/id7/frf.csv") <(grep -v '^#' "$T/id9/frf.csv")
}
check "MAT read into memory (MRSUSP_NO_MMAP=1), glibc's allocator: the same result" copied_mat
# FFTW's plans remembered between runs (src/cli/wisdom.c): the cache file is
# made, used, replaced when corrupt, skipped when switched off or unwritable,
# silently, and the results are the same to the bit in every case.
same_frf() { cmp -s <(grep -v '^#' "$T/id7/frf.csv") <(grep -v '^#' "$1/frf.csv"); }
idw() { "$BIN" identify "$T/rec.mat" --window-length 10 --no-figures -o "$1" 2>"$T/err" && [ ! -s "$T/err" ]; }
wisdom_made() {
  MRSUSP_CACHE_DIR="$T/cache/new" idw "$T/w1" && same_frf "$T/w1" &&
    head -c 6 "$T"/cache/new/fftw-wisdom-* | grep -q '^(fftw-'
}
check "the first run keeps FFTW's wisdom in MRSUSP_CACHE_DIR, same result" wisdom_made
wisdom_used() {
  local before; before=$(stat -c %i "$T"/cache/new/fftw-wisdom-*)
  MRSUSP_CACHE_DIR="$T/cache/new" idw "$T/w2" && same_frf "$T/w2" &&
    [ "$before" = "$(stat -c %i "$T"/cache/new/fftw-wisdom-*)" ] &&
    [ "$(ls "$T/cache/new" | wc -l)" -eq 1 ]
}
check "a second run plans from the wisdom (file unchanged), same result" wisdom_used
wisdom_corrupt() {
  local f; f=$(ls "$T"/cache/new/fftw-wisdom-*)
  head -c 300 "$f" >"$f.cut" && mv "$f.cut" "$f" &&
    MRSUSP_CACHE_DIR="$T/cache/new" idw "$T/w3" && same_frf "$T/w3" &&
    tail -c 3 "$f" | grep -q ')' && [ "$(wc -c <"$f")" -gt 300 ]
}
check "truncated wisdom is planned around and replaced, same result" wisdom_corrupt
wisdom_off() {
  MRSUSP_FFTW_WISDOM=0 MRSUSP_CACHE_DIR="$T/cache/off" idw "$T/w4" && same_frf "$T/w4" &&
    [ ! -e "$T/cache/off" ]
}
check "MRSUSP_FFTW_WISDOM=0: no cache, same result" wisdom_off
wisdom_unwritable() {
  : >"$T/cache/file" && MRSUSP_CACHE_DIR="$T/cache/file/sub" idw "$T/w5" && same_frf "$T/w5"
}
check "an unwritable cache is skipped without a word, same result" wisdom_unwritable
no_tmp "no temporary files after the runs" "$T"

summary "cli_basic"
