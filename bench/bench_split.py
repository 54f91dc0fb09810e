"""Split's cost relative to ERM's, measured the way an analysis pays it, in one run.

Two measurements on the simgen 4B8R log of ``bench analyze`` (12 objects, seed 5,
100 actions; 40 with ``--quick``), for the paper's nbc and c45:

1. **The replay** (in this process): the LEARNING-LOOP over every slice (u = 5)
   with the four paper strategies and Split, exact GLOO, the shipped dense test
   grid, as ``ermtrace analyze`` runs it (``ermtrace.engine.loop.replay``). Per strategy the
   seconds summed over all slices (its grouping, its group models, its scoring), a
   few slices' rows (set size grows with the slice, and so does ERM's cost), and
   the ratio Split / ERM. Also the fits and fast leave-one-out calls of one slice's
   grouping (counted by wrapping the learner).
2. **The whole command** (``ermtrace analyze`` in its own process, start-up, ingest,
   report): the four strategies against the four plus Split, CPU seconds of each
   process, best of three after an untimed run of each. Split's cost is the
   difference.

Before timing, ``python -m ermtrace.warmup`` runs in a subprocess and its time is
printed: numba keys its on-disk cache on the kernels' source files' modification
times, so a checkout or merge that touched one makes the next process compile that
file's kernels (tens of seconds for c45) whatever strategies it runs; the warm-up
absorbs that here, as ``make venv`` does after such a change. Timings of a process
that compiled are not comparable with one that did not.

Noise: the machine is shared; read the ratios measured side by side.

Run: ``.venv/bin/python -m bench split [--quick]``.
"""

from __future__ import annotations

import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from sklearn.base import BaseEstimator, ClassifierMixin, clone

LEARNERS = ("nbc", "c45")
PAPER = ["NoMerging", "MergeAll", "Oracle", "ERM"]
REPEAT = 3


class CountingLearner(ClassifierMixin, BaseEstimator):
    """Wraps a learner and counts its fits and fast leave-one-out calls (same numbers)."""

    _ermtrace_native = True
    fits = 0
    loo_calls = 0

    def __init__(self, learner: Any = None) -> None:
        self.learner = learner

    def fit(self, X: Any, y: Any) -> CountingLearner:
        type(self).fits += 1
        self.model_ = clone(self.learner).fit(X, y)
        self.classes_ = self.model_.classes_
        return self

    def predict_proba(self, X: Any) -> Any:
        return self.model_.predict_proba(X)

    def loo_proba(self, X: Any, y: Any) -> Any:
        type(self).loo_calls += 1
        return self.learner.loo_proba(X, y)


def warm_up() -> float:
    """Seconds of ``python -m ermtrace.warmup`` in a fresh process (compiles if stale)."""
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "ermtrace.warmup"], check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def replay_costs(sets: Any, test: Any, learner: str) -> tuple[dict[str, float], list[Any]]:
    """Seconds per strategy summed over every slice, and the slice records."""
    from ermtrace.engine.loop import replay
    from ermtrace.learners import make

    res = replay(sets, make(learner), [*PAPER, "Split"], u=5, test=test, keep_models=False)
    total: dict[str, float] = {}
    for s in res.slices:
        total[s.strategy] = total.get(s.strategy, 0.0) + s.elapsed_s
    return total, res.slices


def counts(sets: Any, learner: str, actions: int) -> dict[str, tuple[int, int]]:
    """(fits, fast LOO calls) of ERM's and Split's grouping of one slice."""
    from ermtrace.engine.strategies import ERM, Split
    from ermtrace.learners import make

    out = {}
    for label, strat in (("ERM", ERM()), ("Split", Split())):
        CountingLearner.fits = CountingLearner.loo_calls = 0
        strat.group(sets.upto(actions), CountingLearner(make(learner)), 5)
        out[label] = (CountingLearner.fits, CountingLearner.loo_calls)
    return out


def command_cpu(log: Path, learner: str, strategies: list[str], out: Path) -> float:
    """CPU seconds of one ``ermtrace analyze`` process."""
    exe = Path(sys.executable).parent / "ermtrace"
    cmd = [str(exe), "analyze", str(log), "--learner", learner, "-o", str(out), "--force", "-q"]
    for s in strategies:
        cmd += ["--strategy", s]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main(quick: bool = False) -> None:
    from bench.bench_analyze import write_log
    from ermtrace.learningsets import LearningSets
    from simgen.run import simulate
    from simgen.scenarios import builtin

    actions = 40 if quick else 100
    w = warm_up()
    print(
        f"warm-up (python -m ermtrace.warmup, fresh process): {w:.1f} s"
        f"{' (kernels were compiled: the cache was stale)' if w > 10 else ' (cache loaded)'}",
        flush=True,
    )
    run = simulate(builtin("4B8R-s3"), actions=actions, seed=5)
    sets = LearningSets.from_observations(run.observations, behaviours=run.metadata["behaviours"])
    print(
        f"1. replay: simgen 4B8R seed 5, {actions} actions, {len(sets)} objects, every slice "
        "(u = 5), exact GLOO, dense test grid; seconds summed over the slices",
        flush=True,
    )
    rows = [a for a in (10, 50, 100) if a <= actions] if not quick else [10, 20, 40]
    for learner in LEARNERS:
        total, slices = replay_costs(sets, run.testgrid, learner)
        for a in rows:
            at = {s.strategy: s.elapsed_s for s in slices if s.actions == a}
            print(
                f"   {learner}, slice {a:3d}: ERM {at['ERM']:6.3f} s, Split {at['Split']:6.3f} s",
                flush=True,
            )
        c = counts(sets, learner, actions)
        others = sum(v for k, v in total.items() if k not in ("ERM", "Split"))
        print(
            f"   {learner}, all {len(slices) // 5} slices: ERM {total['ERM']:6.2f} s, Split "
            f"{total['Split']:6.2f} s, NoMerging+MergeAll+Oracle {others:5.2f} s; Split/ERM = "
            f"{total['Split'] / total['ERM']:4.2f}; grouping at {actions} actions: ERM "
            f"{c['ERM'][0]} fits + {c['ERM'][1]} fast LOOs, Split {c['Split'][0]} fits + "
            f"{c['Split'][1]} fast LOOs",
            flush=True,
        )
    with tempfile.TemporaryDirectory(prefix="bench-split-") as tmp:
        folder = Path(tmp)
        log = write_log(folder, actions)
        print(
            f"2. ermtrace analyze of that log ({log.stat().st_size / 1e6:.1f} MB MCAP), CPU s "
            f"per process, best of {REPEAT} after an untimed run",
            flush=True,
        )
        for learner in LEARNERS:
            cpu = {}
            for label, strategies in (("paper", PAPER), ("split", [*PAPER, "Split"])):
                command_cpu(log, learner, strategies, folder / f"{learner}-{label}")
                cpu[label] = min(
                    command_cpu(log, learner, strategies, folder / f"{learner}-{label}")
                    for _ in range(REPEAT)
                )
            print(
                f"   {learner}: four strategies {cpu['paper']:6.2f} s, with Split "
                f"{cpu['split']:6.2f} s (Split adds {cpu['split'] - cpu['paper']:+.2f} s, "
                f"{cpu['split'] / cpu['paper']:4.2f}x)",
                flush=True,
            )


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
