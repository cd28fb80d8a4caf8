#!/usr/bin/env bash
# The man pages and the bash completion say what --help says (issue 12).
# Both are generated from the built CLI at build time; this checks the
# result independently of the generators: every option a command's (or a
# damper subcommand's) --help shows is in its rendered man page and in the
# completion's list for it, the completion offers nothing --help does not
# show, groff renders every page without a warning, and the generated files
# are not older than the binary. Usage: test_docs.sh BUILD_DIR
set -u
B=${1:?usage: test_docs.sh BUILD_DIR}
BIN=$B/mrsusp
. "$(dirname "$0")/cli_lib.sh"
COMP=$B/completion/mrsusp

check "man pages generated" test -f "$B/man/mrsusp.1"
check "completion generated" test -f "$COMP"
for f in "$B"/man/*.1 "$COMP"; do
  check "$(basename "$f") is not older than the binary" test ! "$f" -ot "$BIN"
done
if command -v groff >/dev/null; then
  for f in "$B"/man/*.1; do
    check "groff renders $(basename "$f") without warnings" \
      eval '[ -z "$(groff -man -Tutf8 -ww -z "$f" 2>&1)" ]'
  done
fi

# Options shown by a --help text: every --long or -x token on its option
# rows (indented lines starting with '-'), found here with grep, not with the
# generators' awk.
help_opts() { "$BIN" "$@" --help | grep -E '^ +-' | grep -oE '(^|[ ,])--?[A-Za-z][-A-Za-z0-9]*' | sed 's/^[ ,]*//' | sort -u; }
comp_opts() { # the completion's list for "$@"
  bash -c '. "$1"; shift; v=_mrsusp_opts_$(printf "%s" "$*" | sed "s/ /__/g; s/-/_/g"); printf "%s\n" ${!v}' _ "$COMP" "$@" | sort -u
}
man_text() { # the page of command $1, rendered on one long line per paragraph
  MANWIDTH=2000 man --nh --nj -l "$B/man/mrsusp-$1.1" 2>/dev/null | sed 's/\x1b\[[0-9;]*m//g; s/.\x08//g'
}
commands=$("$BIN" --help | awk '/^Commands:/ { on = 1; next } on && /^$/ { exit } on { print $1 }')
check "the top-level help lists commands" test -n "$commands"
for c in $commands; do
  subs=$("$BIN" "$c" --help | head -1 | awk '$4 ~ /^[a-z]+(\|[a-z]+)+$/ { gsub(/\|/, " ", $4); print $4 }')
  check "man page of $c" test -f "$B/man/mrsusp-$c.1"
  man_text "$c" >"$T/man_$c"
  # A command with subcommands (damper) has its options in theirs.
  keys=$c
  [ -n "$subs" ] && keys=$(for s in $subs; do printf '%s:%s ' "$c" "$s"; done)
  for key in $keys; do
    words=${key/:/ }
    help_opts $words >"$T/help"
    comp_opts $words >"$T/comp"
    check "$words: --help shows options" test -s "$T/help"
    missing=$(while read -r o; do grep -qF -- "$o" "$T/man_$c" || echo "$o"; done <"$T/help")
    check "$words: every option in the man page${missing:+ (missing: $missing)}" test -z "$missing"
    check "$words: completion = --help's options" eval 'diff "$T/help" "$T/comp" >&2'
  done
done
# The overview names every command's page.
man_overview() { MANWIDTH=2000 man --nh --nj -l "$B/man/mrsusp.1" 2>/dev/null | sed 's/.\x08//g'; }
man_overview >"$T/overview"
for c in $commands; do
  check "mrsusp(1) names mrsusp-$c(1)" grep -qF "mrsusp-$c(1)" "$T/overview"
done
summary test_docs
