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

``--whole`` instead fits nbc's two constants to what the refusal is about: whole
analyses with ``--jobs 2`` (``bench/_objects_run.py``, each in a fresh process, CPU of
the process and its workers; ``bench/_scale.py``'s logs of 100, 200 and 300 objects x
100 actions), the model's P and P x M summed over the slices. The start-up, the other
strategies, the workers' round trips and the report are then in the constants, as
they are in the runs the refusal guards against. It prints the ``PAIR_COSTS`` line,
each run's fit, and the estimate for more objects (what ``MAX_OBJECTS`` follows: the
most objects whose default analysis the model puts within a quarter hour of CPU).
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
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
#: (objects, actions) of the whole --jobs 2 analyses ``--whole`` fits on
WHOLE = [(100, 100), (200, 100), (300, 100)]
#: the CPU budget of a default analysis that ``MAX_OBJECTS`` follows
QUARTER_HOUR_S = 900.0
REPO = Path(__file__).resolve().parent.parent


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


def whole_terms(log: Path, n: int = 5) -> tuple[float, float]:
    """The model's (P, P x M) summed over a default analysis's slices of ``log``."""
    import pandas as pd

    from ermtrace.engine.loop import slice_points
    from ermtrace.learningsets import LearningSets

    sets = LearningSets.from_observations(pd.read_csv(log).drop(columns="behaviour"))
    terms = [
        model_terms(list(sets.upto(a).sizes().values()), n)
        for a in slice_points(sets.n_actions(), 5)
    ]
    return sum(t[0] for t in terms), sum(t[1] for t in terms)


def whole_run(objects: int, actions: int, jobs: int = 2) -> tuple[tuple[float, float], float]:
    """(the model's terms, measured CPU seconds of the process tree) of one whole
    ``--jobs`` analysis of ``bench/_scale.py``'s log of objects x actions."""
    with tempfile.TemporaryDirectory() as tmp:
        log = write_csv(Path(tmp) / "log.csv", objects, actions)
        env = dict(os.environ, PYTHONPATH=str(REPO))
        done = subprocess.run(
            [
                sys.executable,
                str(REPO / "bench" / "_objects_run.py"),
                str(log),
                str(Path(tmp) / "out"),
                str(jobs),
                str(objects),
            ],
            capture_output=True,
            text=True,
            env=env,
        )
        if done.returncode:
            raise RuntimeError(f"_objects_run.py failed:\n{done.stderr[-2000:]}")
        answer = json.loads(done.stdout.splitlines()[-1])
        return whole_terms(log), float(answer["tree_cpu_s"])


def whole(runs: list[tuple[int, int]] = WHOLE) -> tuple[float, float]:
    """Fit nbc's constants to whole ``--jobs 2`` analyses; print the fit and the limit."""
    from ermtrace.engine.cost import PAIR_COSTS

    rows, cpu = [], []
    for objects, actions in runs:
        terms, got = whole_run(objects, actions)
        rows.append(terms)
        cpu.append(got)
        print(f"  {objects} x {actions}, --jobs 2: {got:.0f} s CPU (process tree)", flush=True)
    fit, *_ = np.linalg.lstsq(np.array(rows), np.array(cpu), rcond=None)
    per_pair, per_example = (max(float(v), 0.0) for v in fit)
    old = PAIR_COSTS["nbc"]
    for (objects, actions), (p, pm), c in zip(runs, rows, cpu, strict=True):
        got = p * per_pair + pm * per_example
        was = p * old.per_pair + pm * old.per_example
        print(
            f"    {objects} x {actions}: fit {got:.0f} s vs {c:.0f} s ({100 * (got - c) / c:+.0f} %); "
            f"the constants in use said {was:.0f} s"
        )
    print(
        f'  "nbc": PairCost(per_pair={per_pair:.2e}, per_example={per_example:.2e}),  (in use: {old})'
    )
    with tempfile.TemporaryDirectory() as tmp:
        for objects in (300, 400, 450, 500, 600):
            p, pm = whole_terms(write_csv(Path(tmp) / f"s{objects}.csv", objects, 100))
            est = p * per_pair + pm * per_example
            mark = "within" if est <= QUARTER_HOUR_S else "over"
            print(f"    {objects} x 100: estimate {est:.0f} s CPU ({mark} a quarter hour)")
    return per_pair, per_example


def main(quick: bool = False) -> None:
    from ermtrace.engine.cost import PAIR_COSTS

    if "--whole" in sys.argv:
        print("3. nbc's constants from whole --jobs 2 analyses (CPU s = sum over slices)")
        whole()
        return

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
