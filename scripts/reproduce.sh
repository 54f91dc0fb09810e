#!/usr/bin/env bash
# The paper's section 6 experiments as one command (docs/reproduction.md), with the
# figures and the page regenerated from the run's data.
#
#   scripts/reproduce.sh [REPS] [C45_REPS] [SVM_REPS]        (or: make reproduce)
#
# REPS (default 100, the paper's) repetitions for every nbc sweep, C45_REPS (default
# REPS) for c45, SVM_REPS (default REPS) for svm. Environment: ACTIONS (default 100),
# SVM_ACTIONS (default ACTIONS), JOBS (default 2), OUT (default repro_out), CACHE
# (default $OUT/cache), SVM_GLOO_FOLDS (default 10: svm's GLOO by generalized 10-fold
# CV, `--gloo-folds`, since svm's exact leave-one-out is ~35x nbc's cost; 0 for
# leave-one-out through svm's own `loo` parameter), SVM_LOO (default exact; reuse_sv
# is svm's approximate fast leave-one-out; used when SVM_GLOO_FOLDS=0), EXTRAS (1:
# also the nbc window-0.5 and 6x-robot sweeps), DOCS (default docs: where the page
# reproduction.md and its folder reproduction/ are written; empty: not written),
# LABEL (a line the page shows under its title, e.g. to say a run is reduced), SWEEPS
# (space-separated sweep names: run only those, e.g. "2B-nbc 4B4C-nbc"; default all;
# "merge-rate" names scripts/merge_rate.py's two 2B tables),
# STRATEGIES (default "NoMerging MergeAll Oracle ERM Split": the paper's four plus
# Split, so one run feeds both docs/reproduction.md and docs/strategies.md).
#
# Repetition r of every sweep is simgen seed r (0..REPS-1), analysis seed 0. A sweep
# whose folder already holds a report with the same repetitions, actions and GLOO
# folds is skipped, and finished repetitions are cached, so an interrupted run picks
# up where it stopped. Writes $OUT/tables.md (scripts/reproduction_table.py),
# $OUT/figures/*.png (scripts/reproduction_figures.py), $OUT/timing.tsv (wall
# seconds per sweep and of the whole command) and, unless DOCS is empty, the page
# (scripts/reproduction_page.py).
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
EXTRAS=${EXTRAS:-0}
DOCS=${DOCS-docs}
LABEL=${LABEL:-}
SWEEPS=${SWEEPS:-}
STRATEGIES=${STRATEGIES:-NoMerging MergeAll Oracle ERM Split}
STRATEGY_ARGS=()
for s in $STRATEGIES; do STRATEGY_ARGS+=(-s "$s"); done
PY=${PY:-.venv/bin/python}
ERMTRACE=${ERMTRACE:-.venv/bin/ermtrace}

mkdir -p "$OUT"
"$ERMTRACE" version | tee "$OUT/version.txt"
T_START=$SECONDS
touch "$OUT/timing.tsv"

# sweep NAME REPS ACTIONS FOLDS ARGS...: one sweep into $OUT/NAME unless already done
# (same repetitions, actions, --gloo-folds and strategies; FOLDS "" for exact GLOO).
sweep() {
    local name=$1 reps=$2 actions=$3 folds=$4
    shift 4
    local dest="$OUT/$name"
    if [[ -n "$SWEEPS" && " $SWEEPS " != *" $name "* ]]; then
        return
    fi
    if [[ -f "$dest/report.json" ]] && "$PY" - "$dest/report.json" "$reps" "$actions" "$folds" "$STRATEGIES" <<'PYEOF'
import json, sys
p = json.load(open(sys.argv[1]))["parameters"]
have = (p["repetitions"], p["actions"], str(p.get("gloo_folds") or ""), sorted(p["strategies"]))
want = (int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], sorted(sys.argv[5].split()))
sys.exit(0 if have == want else 1)
PYEOF
    then
        echo "== $name: done already ($dest)"
        return
    fi
    echo "== $name: $reps repetitions x $actions actions"
    local t0=$SECONDS
    "$ERMTRACE" sweep "$@" "${STRATEGY_ARGS[@]}" -r "$reps" --actions "$actions" --seed 0 --jobs "$JOBS" \
        --cache "$CACHE" --out "$dest" --force --quiet
    local took=$((SECONDS - t0))
    echo "   $took s"
    # one line per sweep; a sweep resumed from its cache adds to the time its
    # earlier, interrupted or smaller, runs spent on the repetitions it reuses
    local before
    before=$(awk -F'\t' -v n="$name" '$1 == n {print $2}' "$OUT/timing.tsv")
    took=$((took + ${before:-0}))
    grep -v "^$name	" "$OUT/timing.tsv" > "$OUT/timing.tsv.tmp" || true
    printf '%s\t%s\n' "$name" "$took" >> "$OUT/timing.tsv.tmp"
    mv "$OUT/timing.tsv.tmp" "$OUT/timing.tsv"
}

for sc in 1B 2B 4B 4B4R 4B8R 4B4C; do
    sweep "$sc-nbc" "$REPS" "$ACTIONS" "" --scenario "$sc" -l nbc
done
# The learner without collision foresight, as simgen's was for the 20-repetition page.
sweep 2B-nofs-nbc "$REPS" "$ACTIONS" "" --scenario 2B-nofs -l nbc
for sc in 4B8R 4B4C; do
    sweep "$sc-c45" "$C45_REPS" "$ACTIONS" "" --scenario "$sc" -l c45
done
# The mobile robots as they were before issue 25 (3x the learner's speeds, now 12x:
# docs/robot-study.md), same seeds, so the page can say what the speed changed.
for sc in 4B4R-s3 4B8R-s3; do
    sweep "$sc-nbc" "$REPS" "$ACTIONS" "" --scenario "$sc" -l nbc
done
sweep 4B8R-s3-c45 "$C45_REPS" "$ACTIONS" "" --scenario 4B8R-s3 -l c45
if [[ "$SVM_GLOO_FOLDS" != 0 ]]; then
    sweep 4B8R-svm "$SVM_REPS" "$SVM_ACTIONS" "$SVM_GLOO_FOLDS" --scenario 4B8R -l svm --gloo-folds "$SVM_GLOO_FOLDS"
else
    sweep "4B8R-svm-$SVM_LOO" "$SVM_REPS" "$SVM_ACTIONS" "" --scenario 4B8R -l svm -p "loo=$SVM_LOO"
fi
if [[ "$EXTRAS" == 1 ]]; then
    for sc in 4B4R 4B8R; do
        sweep "$sc-nbc-w05" "$REPS" "$ACTIONS" "" --scenario "$sc" -l nbc -p window_proportion=0.5
    done
    sweep 4B8R-fast6-nbc "$REPS" "$ACTIONS" "" --scenario-file scripts/reproduce_4B8R_fast6.toml -l nbc
fi

# How often ERM ends a slice with Oracle's grouping in 2B (docs/reproduction.md's 2B check),
# with today's learner and with the old one minus its interrupted steps.
if [[ -z "$SWEEPS" || " $SWEEPS " == *" merge-rate "* ]]; then
    for variant in 2B "2B-nofs --exclude-interrupted"; do
        table="$OUT/merge-rate-${variant%% *}.md"
        if [[ ! -f "$table" ]]; then
            # shellcheck disable=SC2086  # the variant's words are separate arguments
            "$PY" scripts/merge_rate.py --scenario $variant --runs "$REPS" --jobs "$JOBS" \
                --out "$table.tmp" >/dev/null
            mv "$table.tmp" "$table"
        fi
    done
fi

# TOTAL: the sum over sweeps, so a run resumed in several invocations counts them all
grep -v "^TOTAL	" "$OUT/timing.tsv" > "$OUT/timing.tsv.tmp" || true
printf 'TOTAL\t%s\n' "$(awk -F'\t' '{s += $2} END {print s + 0}' "$OUT/timing.tsv.tmp")" >> "$OUT/timing.tsv.tmp"
echo "this invocation: $((SECONDS - T_START)) s"
mv "$OUT/timing.tsv.tmp" "$OUT/timing.tsv"

"$PY" scripts/reproduction_table.py --paired "$OUT" > "$OUT/tables.md"
echo "tables: $OUT/tables.md"
"$PY" scripts/reproduction_figures.py "$OUT" "$OUT/figures"
if [[ -n "$DOCS" ]]; then
    "$PY" scripts/reproduction_page.py "$OUT" "$DOCS" --label "$LABEL"
fi
