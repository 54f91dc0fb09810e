#!/usr/bin/env bash
# The paper's section 6 experiments as one command (docs/reproduction.md).
#
#   scripts/reproduce.sh [REPS] [C45_REPS] [SVM_REPS]
#
# REPS (default 100, the paper's) repetitions for every nbc sweep, C45_REPS (default
# REPS) for c45, SVM_REPS (default REPS) for svm. Environment: ACTIONS (default 100),
# SVM_ACTIONS (default ACTIONS), JOBS (default 2), OUT (default repro_out),
# CACHE (default $OUT/cache), SVM_GLOO_FOLDS (default 10: svm's GLOO by generalized
# 10-fold CV, `--gloo-folds`, since svm's exact leave-one-out is ~35x nbc's cost;
# 0 for leave-one-out through svm's own `loo` parameter), SVM_LOO (default exact;
# reuse_sv is svm's approximate fast leave-one-out; used when SVM_GLOO_FOLDS=0). Repetition r of every sweep is simgen seed r (0..REPS-1),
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
SVM_GLOO_FOLDS=${SVM_GLOO_FOLDS:-10}
SVM_LOO=${SVM_LOO:-exact}
PY=${PY:-.venv/bin/python}
ERMTRACE=${ERMTRACE:-.venv/bin/ermtrace}

mkdir -p "$OUT"
"$ERMTRACE" version | tee "$OUT/version.txt"

# sweep NAME REPS ACTIONS FOLDS ARGS...: one sweep into $OUT/NAME unless already done
# (same repetitions, actions and --gloo-folds; FOLDS "" for exact GLOO).
sweep() {
    local name=$1 reps=$2 actions=$3 folds=$4
    shift 4
    local dest="$OUT/$name"
    if [[ -f "$dest/report.json" ]] && "$PY" - "$dest/report.json" "$reps" "$actions" "$folds" <<'PYEOF'
import json, sys
p = json.load(open(sys.argv[1]))["parameters"]
have = (p["repetitions"], p["actions"], str(p.get("gloo_folds") or ""))
sys.exit(0 if have == (int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]) else 1)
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
    sweep "$sc-nbc" "$REPS" "$ACTIONS" "" --scenario "$sc" -l nbc
done
for sc in 4B4R 4B8R; do
    sweep "$sc-nbc-w05" "$REPS" "$ACTIONS" "" --scenario "$sc" -l nbc -p window_proportion=0.5
done
sweep 4B8R-c45 "$C45_REPS" "$ACTIONS" "" --scenario 4B8R -l c45
sweep 4B8R-fast6-nbc "$REPS" "$ACTIONS" "" --scenario-file scripts/reproduce_4B8R_fast6.toml -l nbc
if [[ "$SVM_GLOO_FOLDS" != 0 ]]; then
    sweep 4B8R-svm "$SVM_REPS" "$SVM_ACTIONS" "$SVM_GLOO_FOLDS" --scenario 4B8R -l svm --gloo-folds "$SVM_GLOO_FOLDS"
else
    sweep "4B8R-svm-$SVM_LOO" "$SVM_REPS" "$SVM_ACTIONS" "" --scenario 4B8R -l svm -p "loo=$SVM_LOO"
fi

"$PY" scripts/reproduction_table.py --paired "$OUT" > "$OUT/tables.md"
echo "tables: $OUT/tables.md"
