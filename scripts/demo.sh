#!/usr/bin/env bash
# make demo: simulate a run with simgen, analyze a shipped sample log with ermtrace,
# and say where the report is. Everything goes to demo_out/ (safe to delete).
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=.venv/bin
OUT=demo_out
mkdir -p "$OUT"

echo "== simgen: the paper's 4B4R arena (4 boxes, 4 faster robots), 40 actions, seed 1"
$BIN/simgen --scenario 4B4R --actions 40 --seed 1 -o "$OUT/run.mcap" >/dev/null
echo "   wrote $OUT/run.mcap ($(du -h "$OUT/run.mcap" | cut -f1))"

echo
echo "== ermtrace analyze: the shipped sample log sample_logs/4b4r-cdr.mcap, learner c45"
$BIN/ermtrace analyze sample_logs/4b4r-cdr.mcap --learner c45 --out "$OUT/report" --force

echo
echo "== ermtrace analyze: the run simgen just wrote, learner nbc"
$BIN/ermtrace analyze "$OUT/run.mcap" --learner nbc --out "$OUT/run-report" --force --quiet
echo
echo "Reports (open in any browser, no network needed):"
echo "   $(pwd)/$OUT/report/report.html"
echo "   $(pwd)/$OUT/run-report/report.html"
