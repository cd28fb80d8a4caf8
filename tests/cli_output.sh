#!/usr/bin/env bash
# The command line's contract for options and result folders (issue 9):
#  - options are matched exactly (no prefix abbreviations) and every help is
#    under 80 columns;
#  - a result folder appears all at once: refused when it holds results
#    (unless --force, which replaces them) or files mrsusp did not write,
#    removed after any failure or interrupt, never a *.tmp left;
#  - figures are drawn after the numbers, in parallel; a missing or failing
#    gnuplot is one warning naming --no-render and exit 0, with the numbers,
#    data and scripts kept; SIGINT while drawing kills gnuplot, removes the
#    folder, exit 130; data and scripts are the same bytes with or without
#    drawing.
# $1 is the mrsusp binary.
set -u
BIN=${1:?usage: cli_output.sh path/to/mrsusp}
BIN=$(cd "$(dirname "$BIN")" && pwd)/$(basename "$BIN")
. "$(dirname "$0")/cli_lib.sh"

# --- options ----------------------------------------------------------------------
help_width() { # COMMAND: every line of its --help under 80 columns
  "$BIN" "$1" --help >"$T/help" &&
    /usr/bin/python3 -c "
import sys
bad = [l for l in open('$T/help', encoding='utf-8').read().split('\n') if len(l) >= 80]
for l in bad: print('too wide (%d): %s' % (len(l), l), file=sys.stderr)
sys.exit(1 if bad else 0)"
}
for c in simulate identify params fit load-study; do
  check "$c --help is under 80 columns" help_width "$c"
done
check "--help shows --force" eval '"$BIN" identify --help | grep -q -- "--force"'

SIM=(simulate --protocol hold --hold 12 --settle 2 --fs 2000 --seed 3)
"$BIN" "${SIM[@]}" -o "$T/rec.csv" 2>/dev/null || { bad "simulate"; summary cli_output; exit 1; }
ID=(identify "$T/rec.csv" --window-length 10)

expect_fail "a prefix of --output is not --output" 2 "unknown option '--out'" -- "$BIN" "${ID[@]}" --out a_sf -o "$T/x"
expect_fail "a prefix with = is not the option" 2 "unknown option '--window-len'" -- "$BIN" "${ID[@]}" --window-len=10 -o "$T/x"
expect_fail "an ambiguous prefix is unknown" 2 "unknown option '--hol'" -- "$BIN" simulate --hol 3 -o "$T/r.csv"
expect_fail "a unique prefix is unknown too" 2 "unknown option '--fs-t'" -- "$BIN" "${ID[@]}" --fs-t 500 -o "$T/x"
expect_fail "a value is required" 2 "needs a value" -- "$BIN" "${ID[@]}" -o "$T/x" --nperseg
expect_absent "nothing after refused options" "$T/x"
expect_fail "--compress with a CSV output" 2 "--compress is for MAT files" -- "$BIN" simulate --compress -o "$T/c.csv"
expect_fail "--mat73 with a CSV output" 2 "--mat73 is for MAT files" -- "$BIN" simulate --mat73 -o "$T/c.csv"
expect_fail "--digits with a MAT output" 2 "--digits is for CSV files" -- "$BIN" simulate --digits 6 -o "$T/c.mat"
expect_absent "nothing after options for the other format" "$T/c.csv"
# a refused setting names the option given, not the library's field
expect_fail "--cond-max named, not h1.cond_max" 2 "--cond-max 0.5: condition-number limit" -- "$BIN" "${ID[@]}" --cond-max 0.5 -o "$T/x"
expect_fail "--band named, not band_lo, band_hi" 2 "--band 30,20: bad peak-search band" -- "$BIN" "${ID[@]}" --band 30,20 -o "$T/x"
expect_fail "help of an unknown command" 2 "unknown command 'foo'" -- "$BIN" help foo
check "help of a command is its --help" eval '"$BIN" help identify | grep -q -- "--window-length"'
check "the whole name with = works" "$BIN" "${ID[@]}" --window-length=10 --no-figures -o "$T/eq"

# --- result folders ---------------------------------------------------------------
check "identify into a new folder" "$BIN" "${ID[@]}" --no-render -o "$T/id"
cp "$T/id/command.txt" "$T/command_first.txt"
expect_fail "results are not replaced without --force" 1 "--force" -- "$BIN" "${ID[@]}" --no-render -o "$T/id"
check "the refused run left the old results" cmp -s "$T/id/command.txt" "$T/command_first.txt"
check "--force replaces them" "$BIN" "${ID[@]}" --window-length 8 --no-render --force -o "$T/id"
check "the new results are in place" grep -q -- "--window-length 8" "$T/id/command.txt"
check "the replaced folder holds only the new run" eval '! ls "$T" | grep -q "^id\."'
mkdir -p "$T/mine" && echo "my notes" >"$T/mine/notes.txt"
expect_fail "a folder of other files is refused" 1 "did not write" -- "$BIN" "${ID[@]}" -o "$T/mine"
expect_fail "... also with --force" 1 "did not write" -- "$BIN" "${ID[@]}" --force -o "$T/mine"
check "the user's files are untouched" eval 'test "$(ls "$T/mine")" = notes.txt && grep -q "my notes" "$T/mine/notes.txt"'
# --force replaces only what mrsusp wrote: a command.txt of the user's own is
# no licence, nor is a result folder the user added files to
mkdir -p "$T/proj/data" && echo "user" >"$T/proj/command.txt" && echo "thesis" >"$T/proj/thesis.tex" &&
  echo "1,2" >"$T/proj/data/measure.csv"
expect_fail "a user's folder with a command.txt is refused with --force" 1 "no list of the files" -- \
  "$BIN" "${ID[@]}" --no-figures --force -o "$T/proj"
check "... and left as it was" eval 'test "$(cd "$T/proj" && find . | sort | tr "\n" " ")" = ". ./command.txt ./data ./data/measure.csv ./thesis.tex "'
check "results into a new folder" "$BIN" "${ID[@]}" --no-figures -o "$T/added"
check "... list what the folder holds" grep -qx "f frf.csv" "$T/added/.mrsusp-files"
echo "my notes" >"$T/added/notes.txt"
expect_fail "a result folder with the user's notes is refused with --force" 1 "holds 'notes.txt', which mrsusp did not write" -- \
  "$BIN" "${ID[@]}" --no-figures --force -o "$T/added"
check "... the notes and the results kept" eval 'test -s "$T/added/notes.txt" && test -s "$T/added/frf.csv"'
rm "$T/added/notes.txt" && mkdir "$T/added/sub"
expect_fail "... a folder of the user's too" 1 "holds 'sub'" -- "$BIN" "${ID[@]}" --no-figures --force -o "$T/added"
rmdir "$T/added/sub"
check "without them --force replaces the results" "$BIN" "${ID[@]}" --no-figures --force -o "$T/added"
# an input inside the folder --force would replace (spath of identify's own
# frf.csv into the same folder): refused before anything runs, kept
expect_fail "an input in the folder --force replaces is refused" 1 "lies in the output folder" -- \
  "$BIN" spath "$T/added/frf.csv" --force -o "$T/added"
expect_fail "... given as --opt=value too" 1 "lies in the output folder" -- \
  "$BIN" load-study --params="$T/added/params.cfg" --linear-only --force -o "$T/added"
check "... and the input kept" test -s "$T/added/frf.csv"
mkdir -p "$T/empty"
check "an empty folder is fine" "$BIN" "${ID[@]}" --no-figures -o "$T/empty"
check "... and holds the results" test -s "$T/empty/frf.csv"
# a value the pipeline refuses only when it runs, after the folder was started
expect_fail "a bad value found late" 2 "band half-width 7 Hz" -- "$BIN" "${ID[@]}" --band-halfwidth 7 -o "$T/late"
expect_absent "nothing after a value found late" "$T/late"
expect_fail "load-study refuses results without --force" 1 "--force" -- "$BIN" load-study --linear-only -o "$T/id"
expect_fail "fit refuses results without --force" 1 "--force" -- "$BIN" fit "$T/rec.csv" -o "$T/id"
no_tmp "no temporary folder after the refusals" "$T"

# --- figures ----------------------------------------------------------------------
check "identify with figures" "$BIN" "${ID[@]}" -o "$T/drawn"
check "identify without drawing" "$BIN" "${ID[@]}" --no-render -o "$T/nodraw"
for f in bode coherence psd; do
  check "$f.png and $f.svg drawn" eval 'test -s "$T/drawn/$f.png" && test -s "$T/drawn/$f.svg"'
  check "--no-render draws no $f.png" test ! -e "$T/nodraw/$f.png"
  for e in csv gp; do
    check "$f.$e: the same bytes drawn or not" cmp -s "$T/drawn/$f.$e" "$T/nodraw/$f.$e"
  done
done

# one_warning NAME DIR: the run succeeded with one stderr line, a warning
# naming --no-render; the numbers, the data and scripts are there, no image.
one_warning() {
  local name=$1 dir=$2
  check "$name: one line on stderr" test "$(wc -l <"$T/err")" -eq 1
  check "$name: a warning naming --no-render" eval 'grep -q "warning: .*--no-render" "$T/err"'
  for f in frf.csv summary.json command.txt bode.csv bode.gp psd.gp; do
    check "$name: $f kept" test -s "$dir/$f"
  done
  check "$name: no image" eval '! ls "$dir" | grep -q "\.png$"'
  no_tmp "$name: no temporary file" "$T"
}
mkdir -p "$T/nobin"
PATH="$T/nobin" "$BIN" "${ID[@]}" -o "$T/nognuplot" 2>"$T/err"
check "without gnuplot: exit 0" test $? -eq 0
check "without gnuplot: the warning says it is not found" grep -q "not found" "$T/err"
one_warning "without gnuplot" "$T/nognuplot"

mkdir -p "$T/failbin"
printf '#!/bin/sh\necho "fake gnuplot: cannot draw" >&2\nexit 1\n' >"$T/failbin/gnuplot"
chmod +x "$T/failbin/gnuplot"
PATH="$T/failbin:$PATH" "$BIN" "${ID[@]}" -o "$T/failing" 2>"$T/err"
check "failing gnuplot: exit 0" test $? -eq 0
check "failing gnuplot: the warning quotes it" grep -q "fake gnuplot: cannot draw" "$T/err"
one_warning "failing gnuplot" "$T/failing"
PATH="$T/failbin:$PATH" "$BIN" load-study --linear-only -o "$T/ls_failing" 2>"$T/err"
check "failing gnuplot, load-study: exit 0" test $? -eq 0
check "failing gnuplot, load-study: one warning" eval 'test "$(wc -l <"$T/err")" -eq 1 && grep -q -- "--no-render" "$T/err"'
check "failing gnuplot, load-study: results kept" test -s "$T/ls_failing/summary.json"

# SIGINT while gnuplot draws: every gnuplot killed, nothing left, exit 130.
mkdir -p "$T/slowbin"
printf '#!/bin/sh\necho $$ >>"%s/pids"\nexec sleep 60\n' "$T" >"$T/slowbin/gnuplot"
chmod +x "$T/slowbin/gnuplot"
PATH="$T/slowbin:$PATH" "$BIN" "${ID[@]}" -o "$T/int" 2>"$T/err" &
pid=$!
for _ in $(seq 200); do [ -s "$T/pids" ] && break; sleep 0.1; done
check "SIGINT while drawing: gnuplot was started" test -s "$T/pids"
kill -INT "$pid"
wait "$pid"
rc=$?
check "SIGINT while drawing: exit 130" test "$rc" -eq 130
check "SIGINT while drawing: one line naming the interrupt" eval 'test "$(wc -l <"$T/err")" -eq 1 && grep -qi interrupt "$T/err"'
expect_absent "SIGINT while drawing: no output folder" "$T/int"
no_tmp "SIGINT while drawing: no temporary folder" "$T"
gone() { for p in $(cat "$T/pids"); do ! kill -0 "$p" 2>/dev/null || return 1; done; }
check "SIGINT while drawing: every gnuplot is gone" gone

summary "cli_output"
