#!/usr/bin/env bash
# The whole test suite: set up, then pytest, its files shared out over the machine's cores
# (pytest-xdist, at most 4 workers; a file's tests run in one worker, in order).
# Arguments go to pytest: `bash scripts/test.sh -m "not slow"` is the fast tier, and
# `-n 0` runs in this process alone.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
exec .venv/bin/python -m pytest -q -n auto --maxprocesses 4 --dist loadfile "$@"
