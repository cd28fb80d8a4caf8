#!/usr/bin/env bash
# The installed mrsusp as a new user meets it (issue 12): `cmake --install`
# into a temporary prefix, then
#  - the layout the conventions say: headers (each one compiles on its own,
#    mrsusp.h includes them all), libmrsusp.a, libmrsusp.so -> .so.0 ->
#    .so.0.1.0 with soname libmrsusp.so.0, mrsusp.pc, the CMake package, the
#    CLI, the man pages and bash completion;
#  - a small consumer program (tests/install_consumer) built against it with
#    pkg-config and with find_package(mrsusp) (shared, and static), run: it
#    simulates a few seconds, identifies, and prints the largest |H| of the
#    first path, which must equal to the bit what the installed CLI writes
#    for the same run;
#  - the Python package and the Octave MEX functions, when they were built,
#    loaded from the prefix.
# Usage: test_install.sh BUILD_DIR [CMAKE]  (ctest runs it from the source root)
set -u
B=${1:?usage: test_install.sh BUILD_DIR [CMAKE]}
CMAKE=${2:-cmake}
SRC=$(pwd)
. "$(dirname "$0")/cli_lib.sh"
P=$T/prefix

if ! "$CMAKE" --install "$B" --prefix "$P" >"$T/install.log" 2>&1; then
  bad "cmake --install failed: $(tail -5 "$T/install.log")"
  summary test_install
  exit 1
fi
ok
VERSION=$("$P/bin/mrsusp" --version | awk '{print $2}')
MAJOR=${VERSION%%.*}
LIBDIR=$(cd "$P" && dirname "$(find . -name "libmrsusp.so.$VERSION" | head -1)")
LIBDIR=${LIBDIR#./}

# --- layout --------------------------------------------------------------------------
check "the CLI runs from the prefix" test -n "$VERSION"
for f in include/mrsusp.h include/mrsusp/ident.h include/mrsusp/version.h "$LIBDIR/libmrsusp.a" \
  "$LIBDIR/pkgconfig/mrsusp.pc" "$LIBDIR/pkgconfig/mrsusp-static.pc" "$LIBDIR/cmake/mrsusp/mrsusp-config.cmake" \
  "$LIBDIR/cmake/mrsusp/mrsusp-config-version.cmake" share/man/man1/mrsusp.1 \
  share/man/man1/mrsusp-identify.1 share/bash-completion/completions/mrsusp; do
  check "installed: $f" test -f "$P/$f"
done
check "libmrsusp.so -> libmrsusp.so.$MAJOR" test "$(readlink "$P/$LIBDIR/libmrsusp.so")" = "libmrsusp.so.$MAJOR"
check "libmrsusp.so.$MAJOR -> libmrsusp.so.$VERSION" \
  test "$(readlink "$P/$LIBDIR/libmrsusp.so.$MAJOR")" = "libmrsusp.so.$VERSION"
check "soname libmrsusp.so.$MAJOR" \
  eval 'readelf -d "$P/$LIBDIR/libmrsusp.so.$VERSION" | grep -q "SONAME.*\[libmrsusp.so.$MAJOR\]"'
# A man page for every command the CLI lists.
for c in $("$P/bin/mrsusp" --help | awk '/^Commands:/ { on = 1; next } on && /^$/ { exit } on { print $1 }'); do
  check "man page mrsusp-$c(1)" test -f "$P/share/man/man1/mrsusp-$c.1"
done
man_finds() { MANPATH="$P/share/man" man -w mrsusp-identify 2>/dev/null | grep -q "$P/share/man/man1/mrsusp-identify.1"; }
if command -v man >/dev/null; then check "man finds the pages under the prefix" man_finds; fi
completes() {
  bash -c '. "$1"; COMP_WORDS=(mrsusp identify --out); COMP_CWORD=2; _mrsusp; [ "${COMPREPLY[*]}" = "--output --outputs" ]' \
    _ "$P/share/bash-completion/completions/mrsusp"
}
check "the installed completion completes" completes

# Every public header compiles on its own, strictly; mrsusp.h includes every one.
for h in "$P"/include/mrsusp/*.h; do
  n=$(basename "$h")
  check "header $n on its own" eval 'printf "#include <mrsusp/%s>\nint mrs_header_check;\n" "$n" |
    cc -std=c11 -Wall -Wextra -Wpedantic -Wstrict-prototypes -Werror -fsyntax-only -I"$P/include" -x c -'
  check "mrsusp.h includes $n" grep -q "#include \"mrsusp/$n\"" "$P/include/mrsusp.h"
done
# version.h alone gives both run-time functions it documents (an undeclared
# mrs_version() was taken as int and the pointer cut in half)
version_only() {
  printf '#include <stdio.h>\n#include <string.h>\n#include <mrsusp/version.h>\nint main(void) { printf("%%s %%ld\\n", mrs_version(), mrs_version_number()); return strcmp(mrs_version(), MRS_VERSION_STRING) != 0 || mrs_version_number() != MRS_VERSION_NUMBER; }\n' |
    cc -std=c11 -Wall -Wextra -Wpedantic -Werror -I"$P/include" -x c - -o "$T/c_version" \
      -L"$P/$LIBDIR" -lmrsusp -Wl,-rpath,"$P/$LIBDIR" && "$T/c_version"
}
check "version.h alone: mrs_version() and mrs_version_number()" version_only
# C++: the headers declare their complex values as mrs_complex
# (std::complex<double> there); a program calls a function that takes them
cxx_consumer() {
  command -v c++ >/dev/null || return 0
  printf '#include <mrsusp.h>\n#include <cstdio>\nint main() { mrs_complex a(1.0, 1.0), b(1.0, -1.0); std::printf("%%g\\n", mrs_load_phase_change_deg(a, b)); return 0; }\n' |
    c++ -std=c++17 -Wall -Wextra -Wpedantic -Werror -I"$P/include" -x c++ - -o "$T/cxx" \
      -L"$P/$LIBDIR" -lmrsusp -Wl,-rpath,"$P/$LIBDIR" && "$T/cxx" >"$T/cxx.out" &&
    awk '{ exit !($1 + 0 > 89.999 && $1 + 0 < 90.001 || $1 + 0 < -89.999 && $1 + 0 > -90.001) }' "$T/cxx.out" ||
    { echo "C++ consumer printed: $(cat "$T/cxx.out" 2>/dev/null)" >&2; return 1; }
}
check "a C++ program includes <mrsusp.h> and passes std::complex values" cxx_consumer

# --- the reference: the installed CLI on the same run ------------------------------------
if "$P/bin/mrsusp" simulate --protocol hold --hold 12 --settle 2 --fs 2000 --seed 3 -o "$T/rec.mat" 2>"$T/err" &&
  "$P/bin/mrsusp" identify "$T/rec.mat" --window-length 10 --no-figures -o "$T/id" 2>"$T/err"; then
  ok
else
  bad "the installed CLI failed: $(cat "$T/err")"
fi
REF=$(/usr/bin/python3 -c 'import json, sys; m = json.load(open(sys.argv[1]))["max_abs_h"]["F_mr_fr"]; print("F_mr_fr %r %r" % (m["abs_h"], m["f_hz"]))' "$T/id/summary.json" 2>/dev/null)
same_as_cli() { # the consumer's line: input, |H|, f — the same doubles
  [ -n "$REF" ] && awk -v a="$1" -v b="$REF" 'BEGIN { split(a, x, " "); split(b, y, " "); exit !(x[1] == y[1] && x[2] + 0 == y[2] + 0 && x[3] + 0 == y[3] + 0) }'
}

# --- consumer 1: pkg-config ------------------------------------------------------------------
export PKG_CONFIG_PATH="$P/$LIBDIR/pkgconfig"
check "pkg-config --modversion" test "$(pkg-config --modversion mrsusp)" = "$VERSION"
pc_build() {
  cc -std=c11 -Wall -Wextra -Wpedantic -Werror "$SRC/tests/install_consumer/consumer.c" -o "$T/c_pc" \
    $(pkg-config --cflags --libs mrsusp) -Wl,-rpath,"$(pkg-config --variable=libdir mrsusp)" 2>"$T/err" ||
    { cat "$T/err" >&2; return 1; }
}
check "consumer built with pkg-config" pc_build
run_consumer() { # NAME BINARY
  local out
  out=$("$2" 2>"$T/err") || { echo "$1 failed: $(cat "$T/err")" >&2; return 1; }
  echo "$1: $out (CLI: $REF)"
  same_as_cli "$out" || { echo "$1 printed '$out', the CLI '$REF'" >&2; return 1; }
}
check "pkg-config consumer: the CLI's numbers" run_consumer pkg-config "$T/c_pc"
check "pkg-config consumer uses the installed libmrsusp.so.$MAJOR" \
  eval 'ldd "$T/c_pc" | grep -q "libmrsusp.so.$MAJOR => $P/$LIBDIR/"'
pc_static_build() {
  cc -std=c11 -Wall -Wextra -Wpedantic -Werror "$SRC/tests/install_consumer/consumer.c" -o "$T/c_pc_static" \
    $(pkg-config --cflags --libs mrsusp-static) 2>"$T/err" || { cat "$T/err" >&2; return 1; }
}
check "consumer built with pkg-config mrsusp-static" pc_static_build
check "pkg-config static consumer: the CLI's numbers" run_consumer pkg-config-static "$T/c_pc_static"
check "pkg-config static consumer needs no libmrsusp.so" eval '! ldd "$T/c_pc_static" | grep -q libmrsusp'

# --- consumers 2 and 3: find_package(mrsusp), shared and static ------------------------------------
cmake_build() { # DIR [cmake options]
  local d=$1; shift
  "$CMAKE" -S "$SRC/tests/install_consumer" -B "$d" -DCMAKE_PREFIX_PATH="$P" "$@" >"$T/cmake.log" 2>&1 &&
    "$CMAKE" --build "$d" >>"$T/cmake.log" 2>&1 || { tail -20 "$T/cmake.log" >&2; return 1; }
}
check "consumer built with find_package(mrsusp) -> mrsusp::mrsusp" cmake_build "$T/c_cmake"
check "find_package consumer: the CLI's numbers" run_consumer find_package "$T/c_cmake/consumer"
check "find_package consumer links the shared library" eval 'ldd "$T/c_cmake/consumer" | grep -q libmrsusp.so'
check "consumer built with mrsusp::mrsusp_static" cmake_build "$T/c_static" -DMRS_CONSUMER_STATIC=ON
check "static consumer: the CLI's numbers" run_consumer static "$T/c_static/consumer"
check "static consumer needs no libmrsusp.so" eval '! ldd "$T/c_static/consumer" | grep -q libmrsusp'
# 0.x: another minor version is another API (the package's SameMinorVersion).
wants() { # VERSION: configure a project that asks for it
  mkdir -p "$T/v$1" && printf 'cmake_minimum_required(VERSION 3.20)\nproject(v C)\nfind_package(mrsusp %s REQUIRED)\n' "$1" >"$T/v$1/CMakeLists.txt" &&
    "$CMAKE" -S "$T/v$1" -B "$T/v$1/b" -DCMAKE_PREFIX_PATH="$P" >/dev/null 2>&1
}
check "find_package(mrsusp ${VERSION%.*}) is found" wants "${VERSION%.*}"
check "find_package(mrsusp 0.99) is refused" eval '! wants 0.99'

# --- the interfaces, from the prefix ----------------------------------------------------------------
if [ -n "${MRS_PYTHON_DIR:-}" ]; then
  py_import() {
    (cd "$T" && PYTHONPATH="$P/$MRS_PYTHON_DIR" /usr/bin/python3 -c '
import sys, mrsusp
assert mrsusp.__file__.startswith(sys.argv[1]), mrsusp.__file__
assert mrsusp.__version__ == sys.argv[2], mrsusp.__version__
r = mrsusp.read_recording(sys.argv[3])
assert r.fs == 2000.0 and len(r["a_sf"]) == 24000, (r.fs, len(r["a_sf"]))
' "$P" "$VERSION" "$T/rec.mat")
  }
  check "python: import mrsusp from the prefix" py_import
  py_example() { # the README's: a simulation to a plot
    (cd "$T" && PYTHONPATH="$P/$MRS_PYTHON_DIR" /usr/bin/python3 "$P/share/doc/mrsusp/examples/plot_paths.py" >"$T/py_ex.log" 2>&1) &&
      test -s "$T/paths_python/bode.png" -o -s "$T/paths_python/bode.csv" && grep -q "peak of |H|" "$T/py_ex.log" ||
      { cat "$T/py_ex.log" >&2; return 1; }
  }
  check "python: the README's example, from the prefix, to a plot" py_example
fi
if [ -n "${MRS_OCTAVE_DIR:-}" ] && command -v octave-cli >/dev/null; then
  oct_read() {
    (cd "$T" && octave-cli --norc --no-gui --eval "addpath('$P/$MRS_OCTAVE_DIR'); r = mrsusp_read('$T/rec.mat'); assert(r.fs == 2000); assert(numel(r.a_sf) == 24000);" >"$T/oct.log" 2>&1) ||
      { cat "$T/oct.log" >&2; return 1; }
  }
  check "octave: mrsusp_read from the prefix" oct_read
  oct_help() { # help reads the .m beside the MEX file
    (cd "$T" && octave-cli --norc --no-gui --eval "addpath('$P/$MRS_OCTAVE_DIR'); s = evalc('help mrsusp_identify'); assert(~isempty(strfind(s, 'mrsusp_identify(')))" >"$T/oct_help.log" 2>&1) ||
      { cat "$T/oct_help.log" >&2; return 1; }
  }
  check "octave: help mrsusp_identify from the prefix" oct_help
  oct_example() {
    (cd "$T" && octave-cli --norc --no-gui --eval "addpath('$P/$MRS_OCTAVE_DIR'); addpath('$P/share/doc/mrsusp/examples'); plot_paths" >"$T/oct_ex.log" 2>&1)
    test -s "$T/paths_octave.png" && grep -q "peak of |H|" "$T/oct_ex.log" || { cat "$T/oct_ex.log" >&2; return 1; }
  }
  check "octave: the README's example, from the prefix, to a plot" oct_example
fi
summary test_install
