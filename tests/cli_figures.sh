#!/usr/bin/env bash
# Figures drawn by `identify -o DIR` when gnuplot goes wrong: the run still
# succeeds with the numbers, the figures' data (.csv) and scripts (.gp) kept
# and one warning naming --no-render, and no partial image is ever kept —
#  - a gnuplot that writes half an image and exits 1 leaves no image of that
#    figure (neither what it wrote into its outputs nor under NAME.png);
#  - a gnuplot that exits 0 with an image cut short (no PNG IEND chunk, no
#    closing </svg>) is caught: that figure has no image, the others do;
#  - a full disk while drawing (a small tmpfs, when run as root): every image
#    left is complete, and each figure has both images or none;
#  - a gnuplot that never returns is killed at the time limit (--render-timeout), with
#    what it started, and identify finishes.
# $1 is the mrsusp binary.
set -u
BIN=${1:?usage: cli_figures.sh path/to/mrsusp}
BIN=$(cd "$(dirname "$BIN")" && pwd)/$(basename "$BIN")
. "$(dirname "$0")/cli_lib.sh"
FS=$T/fs # the small file system, if mounted
# On exit: unmount it, and end a hanging fake gnuplot that a failure left
# running (only ours: its command line names sleep 1000 or our fake).
cleanup() {
  local p
  for p in $(cat "$T/pids" 2>/dev/null); do
    tr '\0' ' ' 2>/dev/null <"/proc/$p/cmdline" | grep -q "sleep 1000\|$T/hang" && kill "$p"
  done
  mountpoint -q "$FS" 2>/dev/null && umount "$FS"
  rm -rf "$T"
}
trap cleanup EXIT
REAL_PATH=$PATH

"$BIN" simulate --protocol hold --hold 12 --settle 2 --fs 2000 --seed 3 -o "$T/rec.csv" 2>/dev/null ||
  { bad "simulate"; summary cli_figures; exit 1; }
ID=(identify "$T/rec.csv" --window-length 10)
FIGS=(bode coherence psd)

# fake NAME BODY: $T/NAME/gnuplot, a shell script run as
# `gnuplot -e "out_png='..'; out_svg='..'" NAME.gp` inside the folder, so
# `eval "$2"` sets out_png and out_svg, $3 is the script, and `real "$@"`
# runs the real gnuplot.
fake() {
  mkdir -p "$T/$1"
  printf '#!/bin/sh\nreal() { PATH=%q gnuplot "$@"; }\n%s\n' "$REAL_PATH" "$2" >"$T/$1/gnuplot"
  chmod +x "$T/$1/gnuplot"
}

# complete FILE...: each is a whole image — a PNG whose chunks run from the
# signature to IEND at the very end with every CRC right, or an SVG that
# parses as XML with an <svg> root.
complete() {
  /usr/bin/python3 - "$@" <<'EOF'
import struct, sys, zlib
import xml.etree.ElementTree as E
bad = 0
for p in sys.argv[1:]:
    b = open(p, 'rb').read()
    if p.endswith('.png'):
        ok, at, end = b[:8] == b'\x89PNG\r\n\x1a\n', 8, False
        while ok and not end:
            if len(b) - at < 12: ok = False; break
            n, t = struct.unpack('>I4s', b[at:at + 8])
            if at + 12 + n > len(b) or zlib.crc32(b[at + 4:at + 8 + n]) != struct.unpack('>I', b[at + 8 + n:at + 12 + n])[0]:
                ok = False; break
            at += 12 + n
            end = t == b'IEND'
        ok = ok and end and at == len(b)
    else:
        try: ok = E.fromstring(b).tag in ('svg', '{http://www.w3.org/2000/svg}svg')
        except E.ParseError: ok = False
    if not ok: print('not a complete image: ' + p, file=sys.stderr); bad = 1
sys.exit(bad)
EOF
}

# no_image DIR: no .png or .svg at all
no_image() { ! ls "$1" | grep -q '\.\(png\|svg\)$'; }
# absent DIR FIG: neither image of FIG
absent() { test ! -e "$1/$2.png" && test ! -e "$1/$2.svg"; }
# drawn DIR FIG: both images of FIG, complete
drawn() { test -e "$1/$2.png" && test -e "$1/$2.svg" && complete "$1/$2.png" "$1/$2.svg"; }

# one_warning NAME DIR: exit 0 (in $rc), one stderr line: a warning naming
# --no-render; the numbers, every figure's data and script kept, nothing
# temporary left.
one_warning() {
  local name=$1 dir=$2
  check "$name: exit 0" test "$rc" -eq 0
  check "$name: one line on stderr" test "$(wc -l <"$T/err")" -eq 1
  check "$name: a warning naming --no-render" grep -q "warning: .*--no-render" "$T/err"
  for f in frf.csv summary.json command.txt; do
    check "$name: $f kept" test -s "$dir/$f"
  done
  for f in "${FIGS[@]}"; do
    check "$name: $f.csv and $f.gp kept" eval 'test -s "$dir/$f.csv" && test -s "$dir/$f.gp"'
  done
  no_tmp "$name: no temporary file" "$T"
}

# --- the real gnuplot draws complete images ---------------------------------------
check "identify with figures" "$BIN" "${ID[@]}" -o "$T/drawn"
for f in "${FIGS[@]}"; do
  check "$f.png and $f.svg complete" drawn "$T/drawn" "$f"
done

# --- gnuplot fails half way: no image of any figure -------------------------------
fake half 'eval "$2"
printf "\211PNG\r\n\032\n\0\0\0\rIHDR" >"$out_png"; printf "<svg><g>" >"$out_svg"
printf "partial" >"${3%.gp}.png"; printf "<svg>" >"${3%.gp}.svg"
echo "fake gnuplot: write error" >&2; exit 1'
PATH="$T/half:$PATH" "$BIN" "${ID[@]}" -o "$T/half_out" 2>"$T/err"
rc=$?
one_warning "gnuplot failing half way" "$T/half_out"
check "gnuplot failing half way: the warning quotes it" grep -q "fake gnuplot: write error" "$T/err"
check "gnuplot failing half way: 3 of 3 figures not drawn" grep -q "3 of 3 figures not drawn" "$T/err"
check "gnuplot failing half way: no image at all" no_image "$T/half_out"

# --- gnuplot exits 0 with bode.png cut short --------------------------------------
fake cutpng 'eval "$2"; real "$@" || exit
case "$3" in bode.gp) truncate -s 32768 "$out_png";; esac'
PATH="$T/cutpng:$PATH" "$BIN" "${ID[@]}" -o "$T/cutpng_out" 2>"$T/err"
rc=$?
one_warning "PNG cut short, exit 0" "$T/cutpng_out"
check "PNG cut short: the warning names bode.gp and IEND" \
  eval 'grep -q "1 of 3 figures not drawn (bode.gp: .*unfinished.*IEND" "$T/err"'
check "PNG cut short: no image of bode" absent "$T/cutpng_out" bode
check "PNG cut short: coherence drawn" drawn "$T/cutpng_out" coherence
check "PNG cut short: psd drawn" drawn "$T/cutpng_out" psd

# --- gnuplot exits 0 with psd.svg cut short ---------------------------------------
fake cutsvg 'eval "$2"; real "$@" || exit
case "$3" in psd.gp) truncate -s 4096 "$out_svg";; esac'
PATH="$T/cutsvg:$PATH" "$BIN" "${ID[@]}" -o "$T/cutsvg_out" 2>"$T/err"
rc=$?
one_warning "SVG cut short, exit 0" "$T/cutsvg_out"
check "SVG cut short: the warning names psd.gp and </svg>" \
  eval 'grep -q "1 of 3 figures not drawn (psd.gp: .*unfinished.*</svg>" "$T/err"'
check "SVG cut short: no image of psd" absent "$T/cutsvg_out" psd
check "SVG cut short: bode drawn" drawn "$T/cutsvg_out" bode
check "SVG cut short: coherence drawn" drawn "$T/cutsvg_out" coherence

# --- the disk fills while gnuplot draws -------------------------------------------
# A tmpfs with room for the numbers, data and scripts (measured) and 150 KiB
# more, about half of what the images take.
check "identify without drawing" "$BIN" "${ID[@]}" --no-render -o "$T/nodraw"
need=$(du -sk "$T/nodraw" | cut -f1)
mkdir -p "$FS"
if [ "$(id -u)" -eq 0 ] && mount -t tmpfs -o size=$((need + 150))k tmpfs "$FS" 2>/dev/null; then
  "$BIN" "${ID[@]}" -o "$FS/out" 2>"$T/err"
  rc=$?
  one_warning "disk full" "$FS/out"
  check "disk full: at least one figure not drawn" grep -q "figures not drawn" "$T/err"
  for f in "${FIGS[@]}"; do
    check "disk full: $f has both images, complete, or none" \
      eval 'absent "$FS/out" "$f" || drawn "$FS/out" "$f"'
  done
  no_tmp "disk full: no temporary file" "$FS"
  umount "$FS"
else
  echo "cli_figures: disk-full case skipped (needs root to mount a tmpfs)"
fi

# --- gnuplot never returns: killed at the time limit ------------------------------
# bode.gp hangs in a fake that starts a child of its own (the whole process
# group must go) after writing the start of an image; the others are drawn.
fake hang "case \"\$3\" in bode.gp) ;; *) real \"\$@\"; exit;; esac
eval \"\$2\"; printf '\\211PNG' >\"\$out_png\"; printf x >bode.png
echo \$\$ >>'$T/pids'; sleep 1000 & echo \$! >>'$T/pids'; wait"
start=$(date +%s)
# (--render-timeout 3: the default 60 s is checked in --help and test_plot)
PATH="$T/hang:$PATH" timeout 150 "$BIN" "${ID[@]}" --render-timeout 3 -o "$T/hang_out" 2>"$T/err"
rc=$?
took=$(($(date +%s) - start))
check "gnuplot hanging: identify returns after the 3 s limit (took ${took} s)" \
  test "$took" -ge 2 -a "$took" -lt 40
one_warning "gnuplot hanging" "$T/hang_out"
check "gnuplot hanging: the warning says bode.gp timed out after 3 s" \
  grep -q "1 of 3 figures not drawn (bode.gp: gnuplot timed out after 3 s" "$T/err"
check "--help states the default time limit" eval '"$BIN" identify --help | tr -s " \n" " " | grep -q "(default 60; 0: no limit)"'
check "gnuplot hanging: no image of bode" absent "$T/hang_out" bode
check "gnuplot hanging: coherence drawn" drawn "$T/hang_out" coherence
check "gnuplot hanging: psd drawn" drawn "$T/hang_out" psd
check "gnuplot hanging: the fake and its child were started" test "$(wc -l <"$T/pids")" -eq 2
gone() { # every fake gnuplot and its child is gone (or a zombie left to init)
  local p s
  for p in $(cat "$T/pids"); do
    s=$(awk '{ sub(/.*\) /, ""); print $1 }' "/proc/$p/stat" 2>/dev/null)
    [ -z "$s" ] || [ "$s" = Z ] || { echo "process $p still runs ($s)" >&2; return 1; }
  done
}
check "gnuplot hanging: every fake gnuplot and its child is gone" gone

summary "cli_figures"
