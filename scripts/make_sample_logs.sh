#!/usr/bin/env bash
# Regenerate sample_logs/: one small simgen run (4B4R-s3: the paper's 4B4R with the
# mobile robots at 3x the learner's speeds, simgen's default before issue 25, so the
# logs' numbers and every report and fixture made from them stay as they were; seed 7,
# 30 actions, poses at 30 Hz, simgen's default) written in every format simgen writes
# and ermtrace reads. The shipped files name their world 4B4R, as simgen did when it
# wrote them (sample_logs/README.md).
# Usage: scripts/make_sample_logs.sh [OUTDIR]   (default: sample_logs)
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-sample_logs}
SIMGEN=.venv/bin/simgen
ARGS=(--scenario 4B4R-s3 --seed 7 --actions 30)
mkdir -p "$OUT"
rm -rf "$OUT"/4b4r-* "$OUT"/4b4r.* # only our own files
$SIMGEN "${ARGS[@]}" -o "$OUT/4b4r-cdr.mcap"                                    # MCAP, ROS 2 cdr messages
$SIMGEN "${ARGS[@]}" -o "$OUT/4b4r-json.mcap"     --format mcap-json             # MCAP, json messages
$SIMGEN "${ARGS[@]}" -o "$OUT/4b4r.bag"           --format rosbag1               # ROS 1 bag
$SIMGEN "${ARGS[@]}" -o "$OUT/4b4r-ros2-sqlite3"  --format rosbag2-sqlite3       # ROS 2 bag, sqlite3 storage
$SIMGEN "${ARGS[@]}" -o "$OUT/4b4r-ros2-mcap"     --format rosbag2-mcap          # ROS 2 bag, MCAP storage
$SIMGEN "${ARGS[@]}" -o "$OUT/4b4r-csv.csv"       --format csv                   # CSV poses (+ sidecars)
$SIMGEN "${ARGS[@]}" -o "$OUT/4b4r-parquet.parquet" --format parquet             # Parquet (+ sidecars)
du -sh "$OUT"/4b4r*
