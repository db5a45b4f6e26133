#!/usr/bin/env bash
# Runs the test suite with a CPU hog on every core (issue 15 §5): the suite must pass on a
# machine that is busy with other work. The hogs are plain busy loops at normal priority,
# stopped when pytest ends (or after HOG_MAX_S seconds, whichever comes first).
#   scripts/test_under_load.sh                 the README's test command under load
#   scripts/test_under_load.sh -m integration  any pytest arguments
# HOGS (default: the number of cores) and HOG_MAX_S (default 3600) change the load; PYTHON
# (default .venv/bin/python) the interpreter that runs pytest, e.g. another checkout's venv.
set -euo pipefail
cd "$(dirname "$0")/.."
hogs=${HOGS:-$(nproc)}
max_s=${HOG_MAX_S:-3600}
python=${PYTHON:-.venv/bin/python}
pids=()
stop_hogs() { [ ${#pids[@]} -eq 0 ] || kill "${pids[@]}" 2>/dev/null || true; }
trap stop_hogs EXIT
for _ in $(seq "$hogs"); do
  timeout "$max_s" python3 -c 'while True: pass' &
  pids+=($!)
done
echo "test_under_load: $hogs CPU hog(s) running (pids ${pids[*]})" >&2
"$python" -m pytest "$@"
