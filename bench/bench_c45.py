"""c45 (C4.5 as J48) fit and leave-one-out: compiled kernels vs the previous code vs refits.

For 50, 200 and 1200 examples (the sizes of 4B8R's merged sets) and three kinds of
set (a static object's rule with 5 % label noise; a merged set, half static and half
a moving object whose class is a coin flip; all moving), this prints, measured in
the same run:

- ``fit`` and ``loo_proba`` of this code through the public DataFrame API and
  through the engine's encoded path (``fit_encoded`` / ``loo_proba_encoded``);
- the same two public calls of the implementation at the git tag ``bench-baseline``
  (pure-Python tree and leave-one-out), run in a subprocess from a ``git worktree``
  of that tag kept under ``bench/results/``; ratios baseline / this code;
- n literal refits (clone, fit without row i, predict row i) of this code; at 1200
  rows a seeded sample of rows is refitted and the time scaled to n.

It asserts identical outputs: the baseline's printed tree, ``predict_proba`` and
``loo_proba`` equal this code's (max |diff| 0), and the refits equal ``loo_proba``
on the rows refitted. Times are the best of several runs of CPU time of the process
(``time.process_time``), so other work on the machine inflates them less; still read
the ratios, not the absolute numbers. The first call of each kernel loads it from
numba's on-disk cache (or compiles it once); that is done before timing.

Last, the leave-one-out on real inputs: every ``loo_proba`` call that ``ermtrace
analyze`` makes on the 4B8R log (100 actions, seed 5, four strategies; 40 actions with
``--quick``), captured in this process, timed with this c45 package and with the one
before the records of changed split choices (``bench/_c45_real.py``), outputs asserted
identical.

Run: ``.venv/bin/python -m bench c45 [--quick]`` (``--quick``: fewer refits, 2 runs);
``.venv/bin/python -m bench.bench_c45 --real [--quick] [--against=REV]``: the real
inputs only (``--against``: the c45 package at that git revision instead).
"""

from __future__ import annotations

import json
import pickle
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

from bench._robot_data import learning_set, refit_loo, repeated_poses, static_rule
from ermtrace.learners.c45 import C45Classifier, warm_up
from ermtrace.learners.encoded import EncodedData

SIZES = (50, 200, 1200)
KINDS = ("static", "merged", "moving")
BASELINE_TAG = "bench-baseline"
REPO = Path(__file__).resolve().parents[1]


def robot_set(n: int, kind: str, seed: int = 0) -> tuple[pd.DataFrame, np.ndarray]:
    """Robot-domain examples: dist (m, 3 decimals), ang (deg, 2 decimals), action.

    ``static``: '+' iff |ang| beyond 90 degrees shifted by the turn, 5 % flipped;
    ``moving``: a fair coin; ``merged``: the first half static, the rest moving.
    About a fifth of the rows repeat an earlier pose (a robot sees the same view).
    """
    rng = np.random.default_rng(seed)
    dist, ang, act = repeated_poses(rng, n, -179.99, 2)
    plus = static_rule(rng, ang, act, 17.8, -19.5)
    coin = rng.random(n) < 0.5
    if kind == "moving":
        plus = coin
    elif kind == "merged":
        plus = np.where(np.arange(n) < n // 2, plus, coin)
    return learning_set(dist, ang, act, plus)


def cpu_timed(fn: Callable[[], object], repeat: int) -> tuple[float, object]:
    """(best CPU time of ``repeat`` calls, the last result)."""
    best = float("inf")
    result: object = None
    for _ in range(repeat):
        start = time.process_time()
        result = fn()
        best = min(best, time.process_time() - start)
    return best, result


# The baseline's side: load the sets, time fit and loo_proba, save outputs.
_BASELINE_SCRIPT = """
import pickle, sys, time
import numpy as np
from ermtrace.learners.c45 import C45Classifier
sets, repeat = pickle.load(open(sys.argv[1], "rb"))
C45Classifier().loo_proba(*sets[0][1])  # load the numba kernels first
out = []
for key, (X, y) in sets:
    best_fit = best_loo = float("inf")
    for _ in range(repeat):
        t = time.process_time(); model = C45Classifier().fit(X, y)
        best_fit = min(best_fit, time.process_time() - t)
        t = time.process_time(); loo = C45Classifier().loo_proba(X, y)
        best_loo = min(best_loo, time.process_time() - t)
    out.append((key, best_fit, best_loo, str(model), model.predict_proba(X), loo))
pickle.dump(out, open(sys.argv[2], "wb"))
"""


def baseline_checkout() -> Path:
    """A worktree of the baseline tag under bench/results/ (made once, then reused)."""
    path = REPO / "bench" / "results" / f"baseline-{BASELINE_TAG}"
    if not (path / "ermtrace").is_dir():
        path.parent.mkdir(parents=True, exist_ok=True)
        subprocess.run(
            ["git", "-C", str(REPO), "worktree", "add", "--detach", str(path), BASELINE_TAG],
            check=True,
            capture_output=True,
        )
    return path


def run_baseline(sets: list, repeat: int) -> dict:
    """Time and run the baseline's c45 on ``sets`` in a subprocess importing its code."""
    root = baseline_checkout()
    with tempfile.TemporaryDirectory() as tmp:
        src, dst = Path(tmp) / "sets.pkl", Path(tmp) / "out.pkl"
        src.write_bytes(pickle.dumps((sets, repeat)))
        env = {"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"}
        subprocess.run(
            [sys.executable, "-c", _BASELINE_SCRIPT, str(src), str(dst)],
            check=True,
            env=env,
            cwd=tmp,
        )
        rows = pickle.loads(dst.read_bytes())
    return {key: rest for key, *rest in rows}


def main(quick: bool) -> None:
    warm_up()
    repeat = 2 if quick else 3
    sets = [((kind, n), robot_set(n, kind)) for kind in KINDS for n in SIZES]
    print(f" baseline: git tag {BASELINE_TAG} (subprocess); CPU times, best of {repeat}")
    base = run_baseline(sets, repeat)
    print(
        f"   {'set':<14}{'fit':>9}{'base':>9}{'ratio':>7}{'enc':>8}"
        f"{'loo':>10}{'base':>10}{'ratio':>7}{'enc':>10}{'refits':>11}{'ratio':>8}"
    )
    summary = []
    for (kind, n), (X, y) in sets:
        fit_t, model = cpu_timed(lambda X=X, y=y: C45Classifier().fit(X, y), repeat * 3)
        loo_t, loo = cpu_timed(lambda X=X, y=y: C45Classifier().loo_proba(X, y), repeat)
        D = EncodedData.from_frame(X)
        codes = np.unique(y, return_inverse=True)[1]
        enc_fit_t, _ = cpu_timed(
            lambda D=D, c=codes: C45Classifier().fit_encoded(D, c, 2), repeat * 3
        )
        enc_loo_t, enc_loo = cpu_timed(
            lambda D=D, c=codes: C45Classifier().loo_proba_encoded(D, c, 2), repeat
        )
        b_fit, b_loo, b_text, b_proba, b_loo_out = base[(kind, n)]
        assert str(model) == b_text, f"{kind} {n}: tree differs from the baseline's"
        assert np.array_equal(model.predict_proba(X), b_proba), f"{kind} {n}: predict_proba"
        assert np.abs(np.asarray(loo) - b_loo_out).max() == 0.0, f"{kind} {n}: loo_proba"
        assert np.array_equal(np.asarray(enc_loo), np.asarray(loo)), f"{kind} {n}: encoded"
        rows = np.arange(n)
        sample = n if n <= 200 else (20 if quick else 60)
        if sample < n:
            rows = np.sort(np.random.default_rng(1).choice(n, sample, replace=False))
        refit_t, ref = cpu_timed(
            lambda X=X, y=y, rows=rows: refit_loo(C45Classifier(), X, y, rows), 1
        )
        refit_t *= n / len(rows)
        diff = float(np.abs(np.asarray(loo)[rows] - np.asarray(ref)).max())
        assert diff <= 1e-12, f"{kind} {n}: loo_proba differs from refits by {diff}"
        summary.append((kind, n, b_fit / fit_t, b_loo / loo_t, b_loo / enc_loo_t))
        print(
            f"   {kind + ' ' + str(n):<14}{fit_t * 1e3:7.2f}ms{b_fit * 1e3:7.2f}ms"
            f"{b_fit / fit_t:6.1f}x{enc_fit_t * 1e3:6.2f}ms"
            f"{loo_t * 1e3:8.1f}ms{b_loo * 1e3:8.1f}ms{b_loo / loo_t:6.1f}x"
            f"{enc_loo_t * 1e3:8.1f}ms{refit_t * 1e3:9.0f}ms{refit_t / loo_t:7.0f}x"
        )
    note = "(refits at 1200 rows: scaled from a sample)"
    print(f"   fit/loo: public DataFrame API; enc: encoded path; ratio: baseline / this {note}")
    print(
        "   identical outputs: tree, predict_proba, loo_proba vs baseline; loo vs refits <= 1e-12"
    )
    print(
        json.dumps(
            {
                "c45_speedups": [
                    {
                        "set": k,
                        "n": n,
                        "fit": round(f, 2),
                        "loo": round(lo, 2),
                        "loo_encoded": round(e, 2),
                    }
                    for k, n, f, lo, e in summary
                ]
            }
        )
    )
    real_inputs(quick)


def real_inputs(quick: bool, against: str | None = None) -> None:
    """This leave-one-out against the one before its records of changed choices (or the
    c45 package at git revision ``against``), on the calls a real analysis makes
    (``bench/_c45_real.py``)."""
    from bench import _c45_real
    from ermtrace.learners.c45 import loo

    actions = 40 if quick else 100
    calls = _c45_real.capture(actions=actions)
    rows = np.array([c[0].n_rows for c in calls])
    rev = against or _c45_real.BEFORE_RECORDS
    before = _c45_real.earlier_loo(rev)
    best = _c45_real.compare(calls, before, loo, rounds=2 if quick else 3)
    print(
        f" real inputs: the {len(calls)} loo_proba calls of `ermtrace analyze` on the 4B8R"
        f" log ({actions} actions, seed 5, four strategies; {rows.min()}-{rows.max()} rows,"
        f" mean {rows.mean():.0f}); c45 at {rev[:8]} vs now,"
        " CPU, best of interleaved rounds"
    )
    ratio = best["before"] / best["after"]
    print(
        f"   before {best['before']:.3f} s  now {best['after']:.3f} s  ratio {ratio:.2f}x"
        "  (every output identical to the recorded one)"
    )
    print(json.dumps({"c45_loo_real": {"before": best["before"], "now": best["after"]}}))


if __name__ == "__main__":  # ``python -m bench.bench_c45 --real [--quick]``: that part only
    if "--real" in sys.argv:
        warm_up()
        revs = [a.split("=", 1)[1] for a in sys.argv if a.startswith("--against=")]
        real_inputs("--quick" in sys.argv, revs[-1] if revs else None)
    else:
        main("--quick" in sys.argv)
