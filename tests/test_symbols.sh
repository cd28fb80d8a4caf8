#!/usr/bin/env bash
# libmrsusp.so exports exactly what the public headers declare (issue 12):
# the functions the compiler lists for include/mrsusp.h (gcc -aux-info: every
# prototype with its file, static inline ones marked as definitions) and the
# extern variables of include/mrsusp/*.h — no more (the modules' private
# functions, global in libmrsusp.a, stay inside), no less (a declaration
# without a definition would fail here). Independent of the version script's
# own pattern (cmake/mrs_symbols.cmake). Usage: test_symbols.sh BUILD_DIR
set -u
B=${1:?usage: test_symbols.sh BUILD_DIR}
. "$(dirname "$0")/cli_lib.sh"
SO=$(ls "$B"/libmrsusp.so.*.*.* | head -1)

printf '#include <mrsusp.h>\n' >"$T/all.c"
gcc -std=c11 -fsyntax-only -aux-info "$T/aux" -Iinclude "$T/all.c" || bad "gcc -aux-info"
# "/* include/mrsusp/x.h:12:NC */ extern T name (args);" — NC a declaration.
awk '$2 ~ /^include\/mrsusp\/.*:NC$/ { s = $0; sub(/ *\(.*/, "", s); n = split(s, w, /[ *]+/); print w[n] }' "$T/aux" >"$T/declared"
sed -n 's/^extern [^();]*[ *]\(mrs_[A-Za-z0-9_]*\);$/\1/p' include/mrsusp/*.h >>"$T/declared"
sort -u -o "$T/declared" "$T/declared"
nm -D --defined-only "$SO" | awk '$2 ~ /^[TDBRVW]$/ { print $3 }' | sort -u >"$T/exported"
nm -g --defined-only "$B/libmrsusp.a" | awk 'NF == 3 && $2 ~ /^[TDBR]$/ { print $3 }' | sort -u >"$T/archive"
comm -23 "$T/archive" "$T/declared" >"$T/private"

check "the headers declare functions ($(wc -l <"$T/declared"))" test "$(wc -l <"$T/declared")" -gt 300
check "exported = declared" eval 'diff "$T/declared" "$T/exported" >"$T/diff" || { echo "declared (<) vs exported (>):" >&2; head -20 "$T/diff" >&2; false; }'
check "libmrsusp.a has private functions to hide ($(wc -l <"$T/private"))" test -s "$T/private"
check "none of them exported" eval '[ -z "$(comm -12 "$T/private" "$T/exported")" ]'
check "the example: mrs_welch_auto_bin is private" eval 'grep -qx mrs_welch_auto_bin "$T/private" && ! grep -qx mrs_welch_auto_bin "$T/exported"'
summary test_symbols
