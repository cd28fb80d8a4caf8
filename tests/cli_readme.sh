#!/usr/bin/env bash
# Every example of the README's "Using mrsusp" block, run as written (issue
# 15): each command is taken from README.md itself, `build/mrsusp` and
# `../shared/` pointed at this build and the shared data, and run in a fresh
# folder; each must exit 0. The lab files the examples name (lab.csv without
# a time column, lab.tsv with units in its header and a time column `Time`)
# are made from a simulation first. About 2–3 minutes (control and the full
# reproduce): ctest label `slow`, run by `scripts/test.sh -L slow`.
# Usage: cli_readme.sh MRSUSP
set -u
BIN=${1:?usage: cli_readme.sh MRSUSP}
BIN=$(cd "$(dirname "$BIN")" && pwd)/$(basename "$BIN")
ROOT=$(pwd)
. "$(dirname "$0")/cli_lib.sh"
cd "$T" || exit 1

# The lab files: 52 s of the config-2 hold at 10 kHz, dressed as lab exports.
"$BIN" simulate --protocol hold --hold 52 --config 2 --seed 5 -o base.csv 2>/dev/null ||
  { echo "simulate failed"; exit 1; }
awk -F, -v OFS=, '
  /^#/ { next }
  !h { h = 1; for (i = 1; i <= NF; i++) { n = $i; sub(/ \[.*/, "", n); c[n] = i }
       print "ForceRight", "ForceLeft", "LvdtRight", "LvdtLeft", "AccFront", "ExciterRight", "ExciterLeft"; next }
  { print $c["F_sa_fr"], $c["F_sa_fl"], $c["z_sa_fr"], $c["z_sa_fl"], $c["a_sf"], $c["f_exc_r"], $c["f_exc_l"] }
' base.csv >lab.csv
awk -F, -v OFS='\t' '
  /^#/ { next }
  !h { h = 1; for (i = 1; i <= NF; i++) { n = $i; sub(/ \[.*/, "", n); c[n] = i }
       print "Time [s]", "ForceRight [kN]", "ForceLeft [kN]", "LvdtRight [mm]", "LvdtLeft [mm]", "AccFront"; next }
  { printf "%.17g\t%.17g\t%.17g\t%.17g\t%.17g\t%.17g\n", $c["t"], $c["F_sa_fr"] / 1000, $c["F_sa_fl"] / 1000,
      $c["z_sa_fr"] * 1000, $c["z_sa_fl"] * 1000, $c["a_sf"] / 9.80665 }
' base.csv >lab.tsv

# The commands of the block, continuation lines joined, comments dropped.
awk '/^## Using mrsusp/ { f = 1 } f && /^```sh/ { g = 1; next } g && /^```/ { exit }
     g && !/^[[:space:]]*#/ && NF { line = line $0; if (line ~ /\\$/) { sub(/\\$/, " ", line); next }
                                     print line; line = "" }' "$ROOT/README.md" >cmds
n=$(wc -l <cmds)
check "the README's block has its examples ($n commands)" test "$n" -ge 15
k=0
while IFS= read -r cmd; do
  k=$((k + 1))
  run=${cmd//build\/mrsusp/\"$BIN\"}
  run=${run//..\/shared\//\"$ROOT\"/../shared/}
  if eval "$run" >"out.$k" 2>"err.$k"; then ok
  else bad "README example $k failed (exit $?): $cmd: $(tail -2 "err.$k")"; fi
done <cmds
check "identify on lab.csv wrote its FRF" test -s lab_ident/frf.csv
check "identify on lab.tsv converted the header's units" grep -q "converted" "err.5"
check "the fit wrote fitted.cfg for load-study" test -s fit/fitted.cfg
check "reproduce wrote its report" test -s out/paper/report.md
cd "$ROOT" || exit 1
summary cli_readme
