#!/usr/bin/env bash
# The whole test suite: set up, then pytest, its files shared out over the CPUs this
# process may use (pytest-xdist, at most 4 workers; a file's tests run in one worker, in
# order). Arguments go to pytest: `bash scripts/test.sh -m "not slow"` is the fast tier,
# and `-n 0` runs in this process alone.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
workers="$(.venv/bin/python -c 'import os; print(max(1, min(4, len(os.sched_getaffinity(0)))))')"
exec .venv/bin/python -m pytest -q -n "$workers" --dist loadfile "$@"
