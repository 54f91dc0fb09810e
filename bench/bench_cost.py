"""The pair search's cost model (``ermtrace/engine/cost.py``): its constants, then its
estimate against whole analyses.

1. Constants: for each learner, ERM's pair search (``erm.merge`` as an analysis runs
   it: no error vectors, no models) on slices of ``bench/_scale.py``'s logs (k objects
   x a actions, seed 0), each timed in CPU seconds; ``per_pair`` and ``per_example``
   are the least-squares fit of ``CPU = P x per_pair + P x M x per_example`` with the
   model's P = (k-1)^2 pairs and M = twice the mean examples per searched object, so
   that the model's own approximations are in the constants. Printed as the
   ``PAIR_COSTS`` entries to paste, with each slice's error.
2. Check: whole analyses (``python -m bench._scale analysis``: every slice of u = 5, the
   paper's four strategies, report written; each in a fresh process) of k = 50, 100,
   150 objects; the estimate with the constants in ``PAIR_COSTS`` against the CPU
   time measured, and the error.

CPU time, not wall time: the machine is shared. Run: ``.venv/bin/python -m bench cost
[--quick]`` (``--quick``: nbc only, smaller slices, one check of 50 objects x 30 actions).
"""

from __future__ import annotations

import resource
import tempfile
from pathlib import Path

import numpy as np

from bench._scale import in_child, observations, write_csv

#: (objects, actions of the slice) timed for each learner's constants
SLICES = {
    "nbc": [(30, 10), (30, 40), (60, 10), (60, 40), (60, 80), (90, 20)],
    "c45": [(20, 10), (20, 40), (40, 10), (40, 40)],
    "svm": [(16, 10), (16, 40), (24, 20)],
}
QUICK_SLICES = {"nbc": [(30, 10), (30, 40), (60, 10)]}
CHECKS = [(50, 100), (100, 100), (150, 60)]
QUICK_CHECKS = [(50, 30)]


def _cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def model_terms(sizes: list[int], n: int = 5) -> tuple[float, float]:
    """The model's (P, P x M) of one slice."""
    searched = [s for s in sizes if s >= n]
    k = len(searched)
    pairs = (k - 1) ** 2 if k else 0
    return float(pairs), pairs * (2.0 * sum(searched) / k if k else 0.0)


def constants(learner: str, slices: list[tuple[int, int]]) -> tuple[float, float]:
    """Fit ``per_pair`` and ``per_example`` for ``learner`` on the given slices."""
    from ermtrace.engine import erm
    from ermtrace.learners import make
    from ermtrace.learningsets import LearningSets

    est = make(learner)
    rows, cpu = [], []
    for k, a in slices:
        sets = LearningSets.from_observations(observations(k, a).drop(columns="behaviour"))
        sets.encode()
        erm.merge(sets.upto(5).subset(list(sets.ids)[:4]), est)  # compiled kernels, caches
        cut = sets.upto(a)
        start = _cpu_s()
        record = erm.merge(cut, est, fit_models=False, vectors=False).record
        cpu.append(_cpu_s() - start)
        rows.append(model_terms(list(cut.sizes().values())))
        print(
            f"  {learner}: k = {k}, {a} actions: {len(record.evaluations):,} pairs "
            f"(model {rows[-1][0]:,.0f}), {cpu[-1]:.2f} s CPU",
            flush=True,
        )
    fit, *_ = np.linalg.lstsq(np.array(rows), np.array(cpu), rcond=None)
    per_pair, per_example = (max(float(v), 0.0) for v in fit)
    for (p, pm), c in zip(rows, cpu, strict=True):
        got = p * per_pair + pm * per_example
        print(f"    fit {got:.2f} s vs {c:.2f} s ({100 * (got - c) / c:+.0f} %)")
    return per_pair, per_example


def check(objects: int, actions: int) -> tuple[float, float]:
    """(estimated, measured) CPU seconds of a whole nbc analysis of objects x actions."""
    import pandas as pd

    from ermtrace.analysis import search_estimate
    from ermtrace.engine.loop import slice_points
    from ermtrace.learningsets import LearningSets

    with tempfile.TemporaryDirectory() as tmp:
        log = write_csv(Path(tmp) / "log.csv", objects, actions)
        sets = LearningSets.from_observations(pd.read_csv(log).drop(columns="behaviour"))
        est = search_estimate(sets, 5, slice_points(sets.n_actions(), 5), "nbc")
        got = in_child("analysis", str(log), str(Path(tmp) / "out"))
    return est.seconds, float(got["cpu_s"])


def main(quick: bool = False) -> None:
    from ermtrace.engine.cost import PAIR_COSTS

    print(
        "1. constants (CPU s = P x per_pair + P x M x per_example; P = (k-1)^2, M = 2 x mean size)"
    )
    for learner, slices in (QUICK_SLICES if quick else SLICES).items():
        per_pair, per_example = constants(learner, slices)
        print(
            f'  "{learner}": PairCost(per_pair={per_pair:.2e}, per_example={per_example:.2e}),'
            f"  (in use: {PAIR_COSTS.get(learner, 'none: costed as nbc')})",
            flush=True,
        )
    print("2. whole nbc analyses (u = 5, paper's four strategies): estimate vs measured CPU")
    for objects, actions in QUICK_CHECKS if quick else CHECKS:
        est, got = check(objects, actions)
        print(
            f"  {objects} objects x {actions} actions: estimate {est:.0f} s, "
            f"measured {got:.0f} s ({100 * (est - got) / got:+.0f} %)",
            flush=True,
        )
