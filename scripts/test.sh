#!/usr/bin/env bash
# The whole test suite, as `make test` and CI run it.
set -uo pipefail
cd "$(dirname "$0")/.."
BIN=.venv/bin
$BIN/ruff check ermtrace simgen tests bench || exit 1
$BIN/python -m pytest -n 2 -q "$@"
rc=$?
# pytest exits 5 when it collected no test: that is a failure here, not a pass.
exit $rc
