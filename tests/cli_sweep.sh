#!/usr/bin/env bash
# mrsusp sweep end to end (issue 13): the same results.csv serially, with
# --jobs 2 and under mpirun --oversubscribe -np 3 (failing cases included);
# a sweep interrupted (SIGINT) or killed (SIGKILL) after some cases and run
# again finishes without running them again, with the same results; study
# files with an unknown key, an empty range or a figure of merit no case
# produces are refused before any case runs; the FRF band of a seed sweep
# against numpy. $1 is the mrsusp binary.
set -u
MRS=${1:?usage: cli_sweep.sh path/to/mrsusp}
T=$(mktemp -d /tmp/mrs_cli_sweep.XXXXXX)
trap 'rm -rf "$T"' EXIT
fails=0
fail() { echo "FAIL: $*" >&2; fails=$((fails + 1)); }
ok() { echo "ok: $*"; }

# OpenMPI refuses root unless told.
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
# In the ASan build the ranks run without LeakSanitizer: OpenMPI keeps what
# its plugins allocate at MPI_Init and unloads the plugins before the leak
# check, so their blocks cannot even be named for a suppression. The code
# the ranks run is the local mode's (checked for leaks below) plus the
# message loop, which allocates nothing.
MPI_ASAN="${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0"

# Cases of about 0.1 s: a 4 s hold identified over 3 s.
quick='kind = "identify";
seed = 3;
sim = { protocol = "hold"; t_hold = 4.0; settle_time = 1.0; };'

# ---- help and listings --------------------------------------------------------
"$MRS" sweep --help > "$T/help" 2>&1 || fail "--help exit status"
grep -q -- "--jobs N" "$T/help" && grep -q "results.csv" "$T/help" || fail "--help text"
"$MRS" help sweep > /dev/null 2>&1 || fail "mrsusp help sweep"
"$MRS" --help | grep -q "sweep" || fail "the top-level help lists sweep"
"$MRS" sweep --outputs identify | grep -qx "coherence.mean" || fail "--outputs identify"
"$MRS" sweep --outputs control | grep -qx "metrics.rms_a_sf" || fail "--outputs control"
"$MRS" sweep --outputs nothing > /dev/null 2>&1
[ $? -eq 2 ] || fail "--outputs of an unknown kind is a usage error"
"$MRS" sweep -o "$T/x" > /dev/null 2>&1
[ $? -eq 2 ] || fail "a missing study file is a usage error"
for f in examples/sweep/*.cfg; do
  "$MRS" sweep "$f" --list > /dev/null 2> "$T/example.err" || fail "$f: $(cat "$T/example.err")"
done
ok "help and listings; the examples are valid studies"

# ---- the same results.csv however the sweep runs ------------------------------
# Two of the four cases fail (a 100 s window in a 4 s recording): their
# errors are part of the bytes compared.
cat > "$T/grid.cfg" <<EOF
$quick
grid = { params = { m_s = [300.0, 460.0]; };
         ident = { window_length = [3.0, 100.0]; }; };
collect = ["coherence.mean", "f1 = peaks.F_mr_fr[0].f_hz", "max_abs_h.F_mr_fl.abs_h"];
EOF
"$MRS" sweep "$T/grid.cfg" --list > "$T/list.csv" || fail "--list"
[ "$(wc -l < "$T/list.csv")" -eq 5 ] && head -1 "$T/list.csv" | grep -qx "id,seed,m_s,window_length" \
  || fail "--list: $(cat "$T/list.csv")"
"$MRS" sweep "$T/grid.cfg" -o "$T/serial" --jobs 1 --no-figures > "$T/serial.out" 2> "$T/serial.err" \
  || fail "serial run: $(cat "$T/serial.err")"
grep -q "2 failed" "$T/serial.out" || fail "serial run: $(cat "$T/serial.out")"
grep -q "warning: 2 of 4 cases failed" "$T/serial.err" || fail "the failed cases' warning"
[ "$(grep -c ',ok,$' "$T/serial/results.csv")" -eq 2 ] || fail "two cases ok: $(cat "$T/serial/results.csv")"
[ "$(grep -c ',failed,' "$T/serial/results.csv")" -eq 2 ] || fail "two cases failed"
grep -q "window" "$T/serial/results.csv" || fail "the failed cases' error is recorded"
grep -q "$T" "$T/serial/results.csv" && fail "results.csv names the folder"
[ -d "$T/serial/cases/0001" ] && fail "a failed case left a folder"
"$MRS" sweep "$T/grid.cfg" -o "$T/jobs2" --jobs 2 --no-figures > /dev/null 2>&1
cmp -s "$T/serial/results.csv" "$T/jobs2/results.csv" || fail "--jobs 2 differs from serial"
ok "serial and --jobs 2: the same results.csv"
if [ "${MRS_SWEEP_MPI:-0}" = 1 ]; then
  MPIRUN=${MRS_SWEEP_MPIRUN:-mpirun}
  ASAN_OPTIONS=$MPI_ASAN "$MPIRUN" --oversubscribe -np 3 "$MRS" sweep "$T/grid.cfg" -o "$T/mpi" --no-figures \
    > "$T/mpi.out" 2> "$T/mpi.err" || fail "mpirun -np 3: $(cat "$T/mpi.err")"
  cmp -s "$T/serial/results.csv" "$T/mpi/results.csv" || fail "mpirun -np 3 differs from serial"
  grep -q "3 processes" "$T/mpi.out" || fail "mpirun: $(cat "$T/mpi.out")"
  # several ranks ran cases (the workers' pids in times.csv)
  [ "$(cut -d, -f4 "$T/mpi/times.csv" | grep -v worker | grep -v '^$' | cut -d/ -f1 | sort -u | wc -l)" -ge 2 ] \
    || fail "mpirun: one rank ran every case: $(cat "$T/mpi/times.csv")"
  ok "mpirun --oversubscribe -np 3: the same results.csv"
else
  echo "skip: this build has no MPI (the MPI mode is not built)"
fi

# ---- interrupted, killed, and run again -----------------------------------------
cat > "$T/long.cfg" <<EOF
kind = "identify";
seed = 3;
sim = { protocol = "hold"; t_hold = 16.0; settle_time = 1.0; };
grid = { params = { m_s = { from = 300.0; to = 400.0; count = 12; }; }; };
collect = ["coherence.mean"];
EOF
# 12 cases of about 0.3 s: enough left after the second for the signal to land
# mid-sweep on a fast or a loaded machine.
"$MRS" sweep "$T/long.cfg" -o "$T/ref" --no-figures > /dev/null 2>&1 || fail "the reference run"
complete() { ls "$1/cases" 2>/dev/null | grep -vc '\.'; }
wait_for() { # folder, count: until that many cases are complete (at most 60 s)
  for _ in $(seq 600); do [ "$(complete "$1")" -ge "$2" ] && return 0; sleep 0.1; done
  return 1
}
"$MRS" sweep "$T/long.cfg" -o "$T/int" --jobs 1 --no-figures > /dev/null 2> "$T/int.err" &
pid=$!
wait_for "$T/int" 2 || fail "no case completed"
kill -INT $pid
wait $pid
rc=$?
[ $rc -eq 130 ] || fail "SIGINT: exit $rc, not 130"
grep -q "run the same command again" "$T/int.err" || fail "SIGINT message: $(cat "$T/int.err")"
ls "$T/int/cases" | grep -q '\.tmp$' && fail "SIGINT left a temporary folder"
grep -q ",pending," "$T/int/results.csv" || fail "SIGINT: results.csv without pending cases"
before=$(complete "$T/int")
[ "$before" -ge 2 ] && [ "$before" -lt 12 ] || fail "SIGINT: $before cases complete"
"$MRS" sweep "$T/long.cfg" -o "$T/int" --jobs 2 --no-figures > "$T/int2.out" 2>&1 || fail "rerun"
grep -q "($before complete from an earlier run)" "$T/int2.out" || fail "rerun: $(cat "$T/int2.out")"
[ "$(grep -c ',earlier$' "$T/int/times.csv")" -eq "$before" ] || fail "rerun ran complete cases again"
cmp -s "$T/ref/results.csv" "$T/int/results.csv" || fail "interrupted + rerun differs from one run"
ok "SIGINT after $before cases, rerun: the same results.csv"

"$MRS" sweep "$T/long.cfg" -o "$T/kill" --jobs 2 --no-figures > /dev/null 2>&1 &
pid=$!
wait_for "$T/kill" 2 || fail "no case completed"
kill -KILL $pid
wait $pid 2> /dev/null
before=$(complete "$T/kill")
"$MRS" sweep "$T/long.cfg" -o "$T/kill" --no-figures > "$T/kill.out" 2>&1 || fail "rerun after SIGKILL"
ls "$T/kill/cases" | grep -q '\.' && fail "the killed run's temporary folders stay"
cmp -s "$T/ref/results.csv" "$T/kill/results.csv" || fail "killed + rerun differs from one run"
grep -q "($before complete from an earlier run)" "$T/kill.out" || fail "after SIGKILL: $(cat "$T/kill.out")"
ok "SIGKILL after $before cases, rerun: the same results.csv"

# ---- refused before any case runs ---------------------------------------------
refuse() { # name, line, text of the error, study lines...
  local name=$1 line=$2 what=$3
  shift 3
  printf '%s\n' "$@" > "$T/$name.cfg"
  "$MRS" sweep "$T/$name.cfg" -o "$T/$name.out" > /dev/null 2> "$T/$name.err"
  local rc=$?
  [ $rc -eq 1 ] || fail "$name: exit $rc"
  [ "$(wc -l < "$T/$name.err")" -eq 1 ] || fail "$name: not one line: $(cat "$T/$name.err")"
  grep -q "^mrsusp sweep: $T/$name.cfg:$line: .*$what" "$T/$name.err" \
    || fail "$name: $(cat "$T/$name.err")"
  [ -e "$T/$name.out" ] && fail "$name: the folder was made"
}
refuse unknown_key 3 "unknown key sim.t_holt" 'kind = "identify";' 'collect = ["coherence.mean"];' \
  'sim = { t_holt = 4.0; };'
refuse empty_range 4 "range of m_s is empty" 'kind = "identify";' 'collect = ["coherence.mean"];' \
  'grid = { params = {' '  m_s = { from = 500.0; to = 300.0; step = 10.0; }; }; };'
refuse empty_list 2 "empty list" 'kind = "identify";' 'grid = { sim = { current_mean = []; }; };' \
  'collect = ["coherence.mean"];'
refuse no_merit 3 "no identify case produces 'coherence.average'" 'kind = "identify";' '' \
  'collect = ["coherence.average"];'
refuse bad_case 2 "grid sim.current_std = -0.1 (case 0001)" 'kind = "identify";' \
  'grid = { sim = { current_std = [0.1, -0.1]; }; };' 'collect = ["coherence.mean"];'
mkdir -p "$T/users" && echo mine > "$T/users/notes.txt"
"$MRS" sweep "$T/grid.cfg" -o "$T/users" > /dev/null 2> "$T/users.err"
[ $? -eq 1 ] && grep -q "no sweep wrote" "$T/users.err" && [ "$(cat "$T/users/notes.txt")" = mine ] \
  || fail "a user's folder: $(cat "$T/users.err")"
ok "refused: unknown key, empty range, empty list, figure of merit, a case's setting, a user's folder"

# ---- a seed sweep: the band of |H| against numpy ----------------------------------
cat > "$T/seeds.cfg" <<EOF
$quick
replicates = 5;
collect = ["coherence.mean"];
EOF
"$MRS" sweep "$T/seeds.cfg" -o "$T/seeds" --jobs 2 > "$T/seeds.out" 2> "$T/seeds.err" \
  || fail "seed sweep: $(cat "$T/seeds.err")"
[ -f "$T/seeds/frf_band.csv" ] && [ -f "$T/seeds/figures/frf_band.gp" ] || fail "no frf_band.csv"
if command -v gnuplot > /dev/null; then
  [ -f "$T/seeds/figures/frf_band.png" ] || fail "the band's figure was not drawn: $(cat "$T/seeds.err")"
fi
/usr/bin/python3 - "$T/seeds" <<'EOF' || fail "frf_band.csv against numpy"
import sys, glob, numpy as np
d = sys.argv[1]
def table(p):
    lines = [l for l in open(p) if not l.startswith('#')]
    head = lines[0].strip().split(',')
    return head, np.array([[float(x) if x else np.nan for x in l.strip().split(',')] for l in lines[1:]])
hb, band = table(d + '/frf_band.csv')
cases = sorted(glob.glob(d + '/cases/*/frf.csv'))
assert len(cases) == 5, cases
worst = 0.0
for name in ('F_mr_fr', 'F_mr_fl'):
    mags, phs = [], []
    for c in cases:
        h, t = table(c)
        mags.append(t[:, h.index('absH_' + name)])
        H = t[:, h.index('reH_' + name)] + 1j * t[:, h.index('imH_' + name)]
        phs.append(H)
    mags = np.array(mags); H = np.array(phs)
    for col, ref in (('mean', mags.mean(0)), ('p05', np.quantile(mags, 0.05, axis=0)),
                     ('p95', np.quantile(mags, 0.95, axis=0))):
        got = band[:, hb.index('absH_%s_%s' % (name, col))]
        worst = max(worst, np.max(np.abs(got - ref) / np.maximum(np.abs(ref), 1e-300)))
    # the phase: circular mean, then the mean deviation about it
    u = H / np.abs(H)
    centre = np.angle(u.sum(0), deg=True)
    dev = (np.angle(u, deg=True) - centre + 180.0) % 360.0 - 180.0
    ref = (centre + dev.mean(0) + 180.0) % 360.0 - 180.0
    got = band[:, hb.index('argH_%s_deg_mean' % name)]
    diff = (got - ref + 180.0) % 360.0 - 180.0
    worst_ph = np.max(np.abs(diff[1:]))
    assert worst_ph < 1e-9, ('phase', name, worst_ph)
assert worst < 1e-12, worst
print('frf band vs numpy: worst relative |H| difference %.2e' % worst)
EOF
ok "seed sweep: frf_band.csv agrees with numpy"

# ---- a rerun without figures takes the old ones away --------------------------------
"$MRS" sweep "$T/seeds.cfg" -o "$T/seeds" --jobs 2 --force --no-figures > /dev/null 2> "$T/seeds.err" \
  || fail "seed sweep rerun: $(cat "$T/seeds.err")"
[ ! -e "$T/seeds/figures" ] || fail "--no-figures left the earlier figures: $(ls "$T/seeds/figures")"
[ -f "$T/seeds/frf_band.csv" ] || fail "the rerun lost frf_band.csv"
ok "a rerun with --no-figures leaves no figures of the earlier run"

# ---- a folder a sweep locked but never wrote study.cfg into (a full disk) -----------
mkdir -p "$T/half/cases" && : > "$T/half/.lock"
"$MRS" sweep "$T/grid.cfg" -o "$T/half" --jobs 2 --no-figures > /dev/null 2> "$T/half.err" \
  || fail "a sweep's half-made folder refused: $(cat "$T/half.err")"
[ -f "$T/half/results.csv" ] || fail "the half-made folder: no results.csv"
ok "a folder a failed sweep left (.lock, cases/) runs again"

exit $fails
