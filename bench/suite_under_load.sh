#!/usr/bin/env bash
# Run the default test suite while a CPU hog keeps every core busy; the suite must pass all the same.
# No test may assert a speed or wait on a wall-clock deadline that a slow machine misses, and this is
# the check. The hog is bounded (it ends by itself after HOG_MAX_S) and is always killed on exit.
# Usage: bench/suite_under_load.sh [PYTEST ARGS]   (env: HOGS=N processes, default one per core)
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-.venv/bin/python}
[ -x "$PY" ] || PY=python3
HOGS=${HOGS:-$(nproc)}
HOG_MAX_S=${HOG_MAX_S:-1200}
hogs=()
stop_hogs() {
  for pid in "${hogs[@]}"; do kill "$pid" 2>/dev/null || true; done
  for pid in "${hogs[@]}"; do wait "$pid" 2>/dev/null || true; done
}
trap stop_hogs EXIT INT TERM
for _ in $(seq "$HOGS"); do
  timeout "$HOG_MAX_S" "$PY" -c 'while True: pass' &
  hogs+=("$!")
done
echo "suite_under_load: $HOGS CPU hog(s) on $(nproc) core(s), load $(cut -d' ' -f1 /proc/loadavg)" >&2
start=$(date +%s)
rc=0
"$PY" -m pytest -q -p no:randomly "$@" || rc=$?
echo "suite_under_load: pytest exit $rc after $(( $(date +%s) - start )) s under load" >&2
exit "$rc"
