#!/usr/bin/env bash
# The paper's section 6 experiments as one command (docs/reproduction.md).
#
#   scripts/reproduce.sh [REPS] [C45_REPS] [SVM_REPS]
#
# REPS (default 100, the paper's) repetitions for every nbc sweep, C45_REPS (default
# REPS) for c45, SVM_REPS (default REPS) for svm. Environment: ACTIONS (default 100),
# SVM_ACTIONS (default ACTIONS), JOBS (default 2), OUT (default repro_out),
# CACHE (default $OUT/cache), SVM_LOO (default reuse_sv; "exact" is ~35x slower
# than nbc per repetition). Repetition r of every sweep is simgen seed r (0..REPS-1),
# analysis seed 0. A sweep whose folder already holds a report with the same
# repetitions and actions is skipped, and finished repetitions are cached, so an
# interrupted run picks up where it stopped. Ends with the markdown tables
# (scripts/reproduction_table.py) in $OUT/tables.md.
set -euo pipefail

cd "$(dirname "$0")/.."
REPS=${1:-100}
C45_REPS=${2:-$REPS}
SVM_REPS=${3:-$REPS}
ACTIONS=${ACTIONS:-100}
SVM_ACTIONS=${SVM_ACTIONS:-$ACTIONS}
JOBS=${JOBS:-2}
OUT=${OUT:-repro_out}
CACHE=${CACHE:-$OUT/cache}
SVM_LOO=${SVM_LOO:-reuse_sv}
PY=${PY:-.venv/bin/python}
ERMTRACE=${ERMTRACE:-.venv/bin/ermtrace}

mkdir -p "$OUT"
"$ERMTRACE" version | tee "$OUT/version.txt"

# sweep NAME REPS ACTIONS ARGS...: one sweep into $OUT/NAME unless already done.
sweep() {
    local name=$1 reps=$2 actions=$3
    shift 3
    local dest="$OUT/$name"
    if [[ -f "$dest/report.json" ]] && "$PY" - "$dest/report.json" "$reps" "$actions" <<'PYEOF'
import json, sys
p = json.load(open(sys.argv[1]))["parameters"]
sys.exit(0 if (p["repetitions"], p["actions"]) == (int(sys.argv[2]), int(sys.argv[3])) else 1)
PYEOF
    then
        echo "== $name: done already ($dest)"
        return
    fi
    echo "== $name: $reps repetitions x $actions actions"
    local t0=$SECONDS
    "$ERMTRACE" sweep "$@" -r "$reps" --actions "$actions" --seed 0 --jobs "$JOBS" \
        --cache "$CACHE" --out "$dest" --force --quiet
    echo "   $((SECONDS - t0)) s"
}

for sc in 1B 2B 4B 4B4R 4B8R; do
    sweep "$sc-nbc" "$REPS" "$ACTIONS" --scenario "$sc" -l nbc
done
for sc in 4B4R 4B8R; do
    sweep "$sc-nbc-w05" "$REPS" "$ACTIONS" --scenario "$sc" -l nbc -p window_proportion=0.5
done
sweep 4B8R-c45 "$C45_REPS" "$ACTIONS" --scenario 4B8R -l c45
sweep 4B8R-fast6-nbc "$REPS" "$ACTIONS" --scenario-file scripts/reproduce_4B8R_fast6.toml -l nbc
sweep 4B8R-svm "$SVM_REPS" "$SVM_ACTIONS" --scenario 4B8R -l svm -p "loo=$SVM_LOO"

"$PY" scripts/reproduction_table.py --paired "$OUT" > "$OUT/tables.md"
echo "tables: $OUT/tables.md"
