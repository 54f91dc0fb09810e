"""Leave-one-out and fit speed of the paper's nbc and svm, on robot-domain learning sets.

For 50, 200 and 1200 examples (the sizes of 4B8R's merged sets) this prints, per
learner, the fast ``loo_proba`` time against n literal refits (clone, fit without row
i, predict row i) and their ratio, plus the largest difference between the two on the
rows refitted (nbc's fast time is the best of 3 runs, as it is short enough for a load
spike to dominate; the rest are single runs). Where n refits would take long, a seeded sample of rows is refitted and
the mean time per refit multiplied by n (marked "extrapolated"). Fit time is printed
next to scikit-learn's GaussianNB (nbc) on the same data, one-hot encoded.

The svm's default ``loo="exact"`` literally refits (see docs/learners.md), so it is run
in full only up to 200 examples (50 with ``--quick``); beyond, only the refit time is
printed. Run: ``.venv/bin/python -m bench learners [--quick]`` (``--quick`` samples
fewer refits and skips the svm reuse_sv path at 1200 examples).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from sklearn.naive_bayes import GaussianNB

from bench._robot_data import learning_set, one_hot, refit_loo, repeated_poses, static_rule, timed
from ermtrace.learners.nbc import LoessNaiveBayes
from ermtrace.learners.svm import PaperSVM

SIZES = (50, 200, 1200)


def robot_set(n: int, seed: int = 0) -> tuple[pd.DataFrame, np.ndarray]:
    """A merged robot-domain learning set: repeated poses (ties), 5 % label noise."""
    rng = np.random.default_rng(seed)
    dist, ang, act = repeated_poses(rng, n, -179.9, 1)
    return learning_set(dist, ang, act, static_rule(rng, ang, act, 20.0, -20.0))


def _refit_baseline(
    est: object, X: pd.DataFrame, y: np.ndarray, sample: int
) -> tuple[float, np.ndarray, np.ndarray, str]:
    """(time of n refits, rows refitted, their predictions, note) - sampled if sample < n."""
    n = len(y)
    rows = np.arange(n)
    if sample < n:
        rows = np.sort(np.random.default_rng(1).choice(n, sample, replace=False))
    refit_t, ref = timed(lambda: refit_loo(est, X, y, rows))
    note = "" if len(rows) == n else f" (extrapolated from {len(rows)} refits)"
    return refit_t * n / len(rows), rows, np.asarray(ref), note


def _loo_line(
    name: str,
    est: object,
    X: pd.DataFrame,
    y: np.ndarray,
    baseline: tuple[float, np.ndarray, np.ndarray, str],
    repeat: int = 1,
) -> None:
    n = len(y)
    total, rows, ref, note = baseline
    fast_t, fast = timed(lambda: est.loo_proba(X, y), repeat=repeat)
    diff = float(np.abs(np.asarray(fast)[rows] - ref).max())
    print(
        f"   {name:<14} n={n:<5} fast {fast_t * 1e3:9.1f} ms   refit {total * 1e3:10.1f} ms"
        f"{note}   ratio {total / fast_t:7.1f}x   max |diff| {diff:.1e}"
    )


def main(quick: bool) -> None:
    LoessNaiveBayes().loo_proba(*robot_set(20))  # compile the numba kernels first
    print(" leave-one-out, fast loo_proba vs n literal refits (same run; timings follow load):")
    for n in SIZES:
        X, y = robot_set(n)
        sample = n if n <= 200 else (40 if quick else 150)
        est = LoessNaiveBayes()
        _loo_line("nbc", est, X, y, _refit_baseline(est, X, y, sample), repeat=3)
    for n in SIZES:
        X, y = robot_set(n)
        sample = n if n <= 50 else (10 if quick else 40) if n <= 200 else (4 if quick else 15)
        baseline = _refit_baseline(PaperSVM(), X, y, sample)
        if n <= (50 if quick else 200):
            _loo_line("svm exact", PaperSVM(), X, y, baseline)
        else:
            print(
                f"   {'svm exact':<14} n={n:<5} not run: it is n refits by construction; refit "
                f"{baseline[0] * 1e3:10.1f} ms{baseline[3]}   ratio     1.0x"
            )
        if quick and n > 200:
            print(f"   {'svm reuse_sv':<14} n={n:<5} skipped in --quick (about one SVC fit per SV)")
            continue
        _loo_line("svm reuse_sv", PaperSVM(loo="reuse_sv"), X, y, baseline)
    print(" fit time, nbc vs scikit-learn GaussianNB on the same data (one-hot action):")
    for n in SIZES:
        X, y = robot_set(n)
        Z = one_hot(X)
        nbc_t, _ = timed(lambda X=X, y=y: LoessNaiveBayes().fit(X, y), repeat=5)
        gnb_t, _ = timed(lambda Z=Z, y=y: GaussianNB().fit(Z, y), repeat=5)
        svm_t, _ = timed(lambda X=X, y=y: PaperSVM().fit(X, y), repeat=3)
        print(
            f"   n={n:<5} nbc {nbc_t * 1e3:7.2f} ms   GaussianNB {gnb_t * 1e3:7.2f} ms"
            f"   nbc/GaussianNB {nbc_t / gnb_t:6.1f}x   (svm fit {svm_t * 1e3:7.1f} ms)"
        )
