#!/usr/bin/env bash
# The whole test suite, as `make test` and CI run it.
set -uo pipefail
cd "$(dirname "$0")/.."
BIN=.venv/bin
# The report tests open report.html in headless Chromium. Install Debian's package
# when it is missing and we may (root); best effort: without it those tests skip.
if ! command -v chromium >/dev/null 2>&1 && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "installing chromium for the report tests (apt-get, quiet)..." >&2
    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium) \
        >/dev/null 2>&1 || echo "chromium could not be installed; its tests will skip" >&2
fi
$BIN/ruff check ermtrace simgen tests bench || exit 1
$BIN/ruff format --check ermtrace simgen tests bench scripts || exit 1
$BIN/mypy || exit 1  # [tool.mypy] in pyproject.toml
# Tests marked `long` run in `make test-long` (scripts/test-long.sh) and in CI (.ci/run).
$BIN/python -m pytest -n 2 -q -m "not long" "$@"
rc=$?
# pytest exits 5 when it collected no test: that is a failure here, not a pass.
exit $rc
