#!/usr/bin/env bash
# make demo: simulate a run, analyze a shipped sample log, say where the report is.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=.venv/bin
echo "demo: not wired yet"
exit 1
