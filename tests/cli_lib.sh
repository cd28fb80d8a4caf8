# Shared harness of the CLI end-to-end tests (sourced: . "$(dirname "$0")/cli_lib.sh").
# Gives $T, a temporary folder removed on exit, the pass/fail counters and
#   ok                 count a passed check
#   bad MESSAGE        count a failed check, MESSAGE on stderr
#   check NAME CMD...  run CMD (a command or a shell function): status 0 passes,
#                      anything else fails the check NAME (CMD may say why on
#                      stderr), so a failure names the behaviour
#   expect_fail NAME EXPECTED_EXIT STDERR_FRAGMENT -- command...
#                      the command exits EXPECTED_EXIT with exactly one line on
#                      stderr that contains STDERR_FRAGMENT (left in $T/err)
#   expect_absent NAME PATH
#                      PATH does not exist (a failed run left nothing behind)
#   no_tmp NAME DIR    no temporary file or folder (*.tmp) under DIR
#   summary NAME       the closing line "NAME: N passed, M failed"; status 0
#                      when nothing failed (end the script with it)
T=$(mktemp -d "${TMPDIR:-/tmp}/mrs_$(basename "$0" .sh).XXXXXX")
trap 'rm -rf "$T"' EXIT
fails=0
pass=0

ok() { pass=$((pass + 1)); }
bad() { echo "FAIL: $*" >&2; fails=$((fails + 1)); }

check() {
  local name=$1; shift
  if "$@"; then ok; else bad "$name"; fi
}

expect_fail() {
  local name=$1 code=$2 frag=$3; shift 4
  "$@" >"$T/out" 2>"$T/err"
  local rc=$?
  local lines; lines=$(wc -l <"$T/err")
  if [ "$rc" -ne "$code" ]; then bad "$name: exit $rc, expected $code ($(cat "$T/err"))"; return; fi
  if [ "$lines" -ne 1 ]; then bad "$name: $lines lines on stderr, expected 1: $(cat "$T/err")"; return; fi
  if ! grep -qF -- "$frag" "$T/err"; then bad "$name: stderr lacks '$frag': $(cat "$T/err")"; return; fi
  ok
}

expect_absent() {
  if [ -e "$2" ]; then bad "$1: $2 was created"; else ok; fi
}

no_tmp() {
  local left; left=$(find "$2" -name '*.tmp' 2>/dev/null)
  if [ -n "$left" ]; then bad "$1: temporary files left: $left"; else ok; fi
}

summary() {
  echo "$1: $pass passed, $fails failed"
  [ "$fails" -eq 0 ]
}
