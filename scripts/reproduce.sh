#!/usr/bin/env bash
# The README's main command: installs what is missing, builds, and runs the
# paper's whole chain with built-in defaults (`mrsusp reproduce`). The report
# is out/paper/report.md. Extra arguments go to `mrsusp reproduce`.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$(nproc 2>/dev/null || echo 2)" --target mrsusp_cli
# --force: a second run replaces the first run's results (only a folder mrsusp wrote)
build/mrsusp reproduce -o out/paper --force "$@"
echo "report: out/paper/report.md" >&2
