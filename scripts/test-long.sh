#!/usr/bin/env bash
# make test-long: the tests marked `long`, which `make test` leaves out to stay near
# 2 minutes on 2 cores. CI (.ci/run) runs them after `make test`; pytest's exit code
# 5 (no test collected: the marks went missing) fails here too.
set -uo pipefail
cd "$(dirname "$0")/.."
.venv/bin/python -m pytest -n 2 -q -m long "$@"
