"""svm: PaperSVM trained through CSVC (scikit-learn's libsvm binding, called directly)
against the same PaperSVM trained through ``sklearn.svm.SVC``, in one process.

On robot-domain learning sets of the sizes ERM's GLOO folds see (12 to 200 examples;
ties from repeated poses, 5 % label noise) this times, per size, the encoded fit
(``fit_encoded``, what every GLOO fold calls: one C-SVC for the model and five per
class pair for the Platt sigmoids) and the exact leave-one-out (``loo_proba_encoded``),
once on each path, and prints the ratio. The outputs of the two paths are asserted
identical, bit for bit. Times are CPU seconds of this process (best of several runs).

With ``--whole`` it also runs one whole analysis both ways, in this process, one after
the other: ``ermtrace.analyze`` of a simgen 4B8R log (12x robots, seed 5; 60 actions,
30 with ``--quick``) with svm, GLOO by 10-fold CV as the reproduction runs it, every
strategy, ``jobs=1``; it prints both CPU times and their ratio and asserts identical
slice records (every CA, error and p-value) and groups.
Run: ``.venv/bin/python -m bench svm [--quick] [--whole]``.
"""

from __future__ import annotations

import contextlib
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pandas as pd
from sklearn.base import clone
from sklearn.svm import SVC

from bench._robot_data import learning_set, repeated_poses, static_rule
from bench.bench_learners import cpu_timed
from ermtrace.learners._tabular import infer_schema
from ermtrace.learners.encoded import EncodedData
from ermtrace.learners.svm import PaperSVM

SIZES = (12, 24, 50, 100, 200)


@contextlib.contextmanager
def through_svc() -> Iterator[None]:
    """PaperSVM's C-SVCs made by ``sklearn.svm.SVC`` for the duration (the baseline)."""
    fast = PaperSVM._svc

    def svc(self: PaperSVM) -> SVC:
        return SVC(decision_function_shape="ovo", **self._svc_params())

    PaperSVM._svc = svc  # type: ignore[method-assign]
    try:
        yield
    finally:
        PaperSVM._svc = fast  # type: ignore[method-assign]


def _problem(n: int, seed: int) -> tuple[EncodedData, np.ndarray, int]:
    rng = np.random.default_rng(seed)
    dist, ang, act = repeated_poses(rng, n, -179.9, 1)
    X, y = learning_set(dist, ang, act, static_rule(rng, ang, act, 20.0, -20.0))
    classes, codes = np.unique(y, return_inverse=True)
    return EncodedData.from_frame(X, infer_schema(X)), codes, len(classes)


def _legs(data: EncodedData, y: np.ndarray, k: int, repeat: int, loo: bool) -> dict:
    est = PaperSVM()
    out: dict = {}
    out["fit"], model = cpu_timed(lambda: clone(est).fit_encoded(data, y, k), repeat)
    out["proba"] = model.predict_proba_encoded(data)  # type: ignore[attr-defined]
    if loo:
        out["loo"], out["loo_proba"] = cpu_timed(lambda: est.loo_proba_encoded(data, y, k), 1)
    return out


def whole(quick: bool) -> None:
    """One svm analysis of a 12x 4B8R log through SVC, then through CSVC."""
    import ermtrace
    from simgen.run import simulate
    from simgen.scenarios import builtin
    from simgen.writers import write

    actions = 30 if quick else 60
    with tempfile.TemporaryDirectory(prefix="bench-svm-") as tmp:
        log = write(
            simulate(builtin("4B8R"), actions=actions, seed=5), Path(tmp) / "l.mcap", "mcap"
        )
        runs = {}
        for path in ("SVC", "CSVC"):
            context = through_svc() if path == "SVC" else contextlib.nullcontext()
            with context:
                start = time.process_time()
                result = ermtrace.analyze(log, "svm", gloo_folds=10, jobs=1)
                runs[path] = (time.process_time() - start, result)
    (old, a), (new, b) = runs["SVC"], runs["CSVC"]
    pd.testing.assert_frame_equal(a.slices, b.slices, check_exact=True)
    pd.testing.assert_frame_equal(a.groups, b.groups, check_exact=True)
    assert a.report["slices"] == b.report["slices"], "slice records differ"
    print(
        f" whole analysis, 4B8R (12x) seed 5, {actions} actions, svm, --gloo-folds 10,"
        f" jobs=1: SVC {old:.1f} s CPU, CSVC {new:.1f} s, {old / new:.2f}x;"
        " slice records and groups identical"
    )


def main(quick: bool) -> None:
    print(" PaperSVM through CSVC vs through sklearn.svm.SVC (CPU s, best of runs):")
    print(f" {'n':>5} {'leg':>4} {'SVC':>9} {'CSVC':>9} {'ratio':>6}")
    totals = {"SVC": 0.0, "CSVC": 0.0}
    for n in SIZES:
        data, y, k = _problem(n, seed=n)
        repeat = (3 if quick else 10) if n <= 50 else (1 if quick else 3)
        loo = n <= (24 if quick else 50)
        with through_svc():
            old = _legs(data, y, k, repeat, loo)
        new = _legs(data, y, k, repeat, loo)
        assert np.array_equal(new["proba"], old["proba"]), f"fit differs at n={n}"
        legs = ["fit"]
        if loo:
            assert np.array_equal(new["loo_proba"], old["loo_proba"]), f"loo differs at n={n}"
            legs.append("loo")
        for leg in legs:
            totals["SVC"] += old[leg]
            totals["CSVC"] += new[leg]
            ratio = old[leg] / new[leg]
            print(f" {n:>5} {leg:>4} {old[leg]:9.4f} {new[leg]:9.4f} {ratio:5.2f}x")
    print(
        f" all legs: SVC {totals['SVC']:.3f} s, CSVC {totals['CSVC']:.3f} s,"
        f" {totals['SVC'] / totals['CSVC']:.2f}x; outputs identical"
    )
    if "--whole" in sys.argv:
        whole(quick)
