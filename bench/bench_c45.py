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

Wide sets (``--wide``): the cost of one ERM pair (``engine.pairs.PairEstimator``'s nine
error vectors of two groups, nothing cached; and again with each group's own vectors
and model cached, as the pair search has them after a group's first pair: the merged
set's GLOO and the two cross predictions) on multi-task tables of 100-1,000 merged
rows and 50-200 numeric and nominal attributes (``bench/_wide_data.py``), with
generalized 5-fold GLOO and with exact leave-one-out, for this c45 and for the c45
package at ``--against`` (default ``e73fe68``, main before issue 24; imported beside
this one as ``bench/_c45_real.py`` does), interleaved, best CPU time; every error
vector is asserted identical. Then a whole ``ERMClassifier`` fit (5-fold) on a
12-group table of 152 attributes with both, asserting the same groups and
``predict_proba``.

Run: ``.venv/bin/python -m bench c45 [--quick]`` (``--quick``: fewer refits, 2 runs);
``.venv/bin/python -m bench.bench_c45 --real [--quick] [--against=REV]``: the real
inputs only (``--against``: the c45 package at that git revision instead);
``.venv/bin/python -m bench.bench_c45 --wide [--quick] [--against=REV]``: the wide sets;
``.venv/bin/python -m bench.bench_c45 --wide-phases``: where the merged set's 5-fold
GLOO of each wide pair goes, by phase, and how much of it building the fold trees
jointly could share.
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
    wide(quick)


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
    best = _c45_real.compare(calls, before, loo, rounds=4 if quick else 5)
    print(
        f" real inputs: the {len(calls)} loo_proba calls of `ermtrace analyze` on the 4B8R-s3"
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


# (label, groups' rows, attributes, classes, attribute kinds): one pair of groups each
WIDE_PAIRS = (
    ("50 mixed, 2 cl.", 50, 50, 2, "mixed"),
    ("152 mixed, 2 cl.", 150, 152, 2, "mixed"),
    ("152 numeric, 3 cl.", 150, 152, 3, "numeric"),
    ("100 nominal, 2 cl.", 250, 100, 2, "nominal"),
    ("200 mixed, 3 cl.", 500, 200, 3, "mixed"),
)
WIDE_AGAINST = "e73fe68"


def _earlier_c45(rev: str) -> tuple[type, type]:
    """(C45ClassifierCore, C45Classifier) of the c45 package at ``rev``, marked as
    ermtrace's own so that the engine fits them as it fits this one."""
    import importlib

    from bench import _c45_real

    package = _c45_real.earlier_loo(rev).__name__.rsplit(".", 1)[0]
    core = importlib.import_module(f"{package}.core").C45ClassifierCore
    estimator = importlib.import_module(f"{package}.estimator").C45Classifier
    for cls in (core, estimator):
        cls._ermtrace_native = True
    return core, estimator


def _pair_vectors(learner: object, sets: object, cv: object) -> dict:
    """The nine error vectors of the pair ("0", "1"), from scratch."""
    from ermtrace.engine.pairs import PairEstimator

    pe = PairEstimator(sets, learner, n=5, cv=cv)
    vectors, _ = pe.vectors(pe.originals["0"], pe.originals["1"])
    return vectors


def _cached_pair(learner: object, sets: object, cv: object) -> tuple[float, dict]:
    """CPU seconds of the pair's vectors once each set's own vectors and model are
    cached (a first call fills the caches, as the pair search's earlier pairs do), and
    the vectors: the merged set's GLOO and the two cross predictions."""
    from ermtrace.engine.pairs import PairEstimator

    pe = PairEstimator(sets, learner, n=5, cv=cv)
    a, b = pe.originals["0"], pe.originals["1"]
    pe.vectors(a, b)
    start = time.process_time()
    vectors, _ = pe.vectors(a, b)
    return time.process_time() - start, vectors


def _interleaved(sides: dict[str, Callable[[], object]], rounds: int) -> dict[str, tuple]:
    """Per side (best CPU seconds over ``rounds`` interleaved calls, last result)."""
    best = dict.fromkeys(sides, float("inf"))
    out: dict[str, object] = {}
    for _ in range(rounds):
        for name, fn in sides.items():
            start = time.process_time()
            out[name] = fn()
            best[name] = min(best[name], time.process_time() - start)
    return {name: (best[name], out[name]) for name in sides}


def wide(quick: bool, against: str | None = None) -> None:
    """The ERM pair cost of c45 on wide sets, this code against ``against``."""
    from bench._wide_data import wide_table
    from ermtrace.engine.gloo import KFoldCV
    from ermtrace.learners.c45.core import C45ClassifierCore
    from ermtrace.learningsets import LearningSets

    rev = against or WIDE_AGAINST
    old_core, old_estimator = _earlier_c45(rev)
    rounds = 2 if quick else 3
    print(
        f" wide sets: one ERM pair (nine error vectors, nothing cached), c45 at {rev[:8]}"
        f" vs now, CPU, best of {rounds} interleaved; identical vectors asserted"
    )
    print(
        f"   {'set':<20}{'rows':>6}{'GLOO':>7}{'before':>10}{'now':>10}{'ratio':>8}"
        f"{'cached: before':>17}{'now':>8}{'ratio':>8}"
    )
    summary = []
    for label, rows, attributes, classes, kinds in WIDE_PAIRS:
        X, y, group = wide_table(2, rows, attributes, classes, kinds)
        sets = LearningSets.from_arrays(X, y, group, classes=list(range(classes)))
        for scheme, cv in (("5-fold", KFoldCV(5, 0)), ("exact", None)):
            if scheme == "exact" and quick and rows > 150:
                continue
            runs = 1 if scheme == "exact" and rows > 150 else rounds
            res = _interleaved(
                {
                    "before": lambda cv=cv, sets=sets: _pair_vectors(old_core(), sets, cv),
                    "now": lambda cv=cv, sets=sets: _pair_vectors(C45ClassifierCore(), sets, cv),
                },
                runs,
            )
            (t_old, v_old), (t_new, v_new) = res["before"], res["now"]
            for key, vec in v_new.items():
                assert np.array_equal(vec, v_old[key]), f"{label} {scheme}: e{key} differs"
            c_old = c_new = float("inf")
            for _ in range(runs):
                t, v_c_old = _cached_pair(old_core(), sets, cv)
                c_old = min(c_old, t)
                t, v_c_new = _cached_pair(C45ClassifierCore(), sets, cv)
                c_new = min(c_new, t)
                for key, vec in v_c_new.items():
                    assert np.array_equal(vec, v_c_old[key]), f"{label} {scheme} cached: e{key}"
                    assert np.array_equal(vec, v_new[key]), (
                        f"{label} {scheme}: cache changed e{key}"
                    )
            summary.append((label, 2 * rows, scheme, t_old, t_new, c_old, c_new))
            print(
                f"   {label:<20}{2 * rows:>6}{scheme:>7}{t_old * 1e3:8.1f}ms{t_new * 1e3:8.1f}ms"
                f"{t_old / t_new:7.1f}x{c_old * 1e3:9.1f}ms{c_new * 1e3:8.1f}ms{c_old / c_new:7.1f}x"
            )
    erm_t = _wide_erm(old_estimator, rounds)
    print(
        json.dumps(
            {
                "c45_wide_pairs": [
                    {
                        "set": s,
                        "rows": n,
                        "gloo": g,
                        "before": round(b, 5),
                        "now": round(a, 5),
                        "cached_before": round(cb, 5),
                        "cached_now": round(ca, 5),
                    }
                    for s, n, g, b, a, cb, ca in summary
                ],
                "c45_wide_erm": {"before": round(erm_t[0], 3), "now": round(erm_t[1], 3)},
            }
        )
    )


def _wide_erm(old_estimator: type, rounds: int) -> tuple[float, float]:
    """ERMClassifier (5-fold GLOO) on 12 groups x 40 rows x 152 attributes, both c45s:
    (seconds before, now), groups and predictions asserted identical."""
    from bench._wide_data import wide_table
    from ermtrace.classifier import ERMClassifier

    X, y, group = wide_table(12, 40, 152, 2, "mixed", seed=3)

    def erm(estimator: object) -> ERMClassifier:
        return ERMClassifier(estimator, gloo_folds=5).fit(X, y, groups=group)

    res = _interleaved(
        {"before": lambda: erm(old_estimator()), "now": lambda: erm(C45Classifier())},
        max(1, rounds - 1),
    )
    (t_old, m_old), (t_new, m_new) = res["before"], res["now"]
    assert m_new.groups_ == m_old.groups_, "ERM's groups differ"
    assert np.array_equal(
        m_new.predict_proba(X, groups=group), m_old.predict_proba(X, groups=group)
    ), "ERM's predictions differ"
    print(
        f"   ERMClassifier(C45Classifier(), gloo_folds=5), 12 groups x 40 rows x 152 attributes:"
        f" before {t_old:.2f} s  now {t_new:.2f} s  ratio {t_old / t_new:.1f}x"
        f" ({len(m_new.groups_)} groups, identical groups and predict_proba)"
    )
    return t_old, t_new


def _grown_folds(prob: object, folds: np.ndarray, n_folds: int) -> list[tuple[object, int]]:
    """Each fold's grown (unpruned) tree on its training rows, as ``kfold_kernel``
    grows it: (``Grown``, root) per fold."""
    from ermtrace.learners.c45 import kfold, tree

    data = prob.pack()  # type: ignore[attr-defined]
    out = []
    for k in range(n_folds):
        fold, _ = kfold.fold_data(data, folds != k)
        m = fold.order.shape[1]
        grown = tree.new_grown(fold, fold.order, 1 + m * fold.maxk, np.zeros(tree.M_LEN, np.int64))
        out.append((grown, tree.grow(fold, grown, 0, m)))
    return out


def _shared_share(prob: object, grown: list[tuple[object, int]]) -> float:
    """The share of the split choices' rows at nodes where two or more fold trees
    still share the path (the same tests above) and split: what building them
    jointly could share."""
    from ermtrace.learners.c45 import tree

    nominal = prob.nominal  # type: ignore[attr-defined]
    shared = total = 0
    stack = [[(g, root) for g, root in grown]]
    while stack:
        group = stack.pop()
        by_test: dict[tuple[int, float], list[tuple[object, int]]] = {}
        splits = [(g, node) for g, node in group if g.ints[node, tree.G_ATTR] >= 0]  # type: ignore[attr-defined]
        for g, node in splits:
            gi, gf = g.ints, g.floats  # type: ignore[attr-defined]
            a = int(gi[node, tree.G_ATTR])
            rows = int(gi[node, tree.G_E] - gi[node, tree.G_S])
            total += rows
            shared += rows if len(splits) > 1 else 0
            key = (a, 0.0 if nominal[a] else float(gf[node, tree.G_THR]))
            by_test.setdefault(key, []).append((g, node))
        for same in by_test.values():
            g0, n0 = same[0]
            for b in range(int(g0.ints[n0, tree.G_NK])):  # type: ignore[attr-defined]
                stack.append(
                    [(g, int(g.kids[g.ints[n, tree.G_KID0] + b])) for g, n in same]  # type: ignore[attr-defined]
                )
    return shared / max(total, 1)


def _phases(rows: int, attributes: int, classes: int, kinds: str, rounds: int) -> tuple:
    """CPU seconds (best of ``rounds``) of the merged set's ``Problem``, its K-fold
    kernel, the fold setup and the growing with it, and the shared share."""
    from bench._wide_data import wide_table
    from ermtrace.engine.gloo import KFoldCV
    from ermtrace.learners.c45 import kfold
    from ermtrace.learners.c45.core import C45ClassifierCore

    cv = KFoldCV(5, 0)
    X, y, _ = wide_table(2, rows, attributes, classes, kinds)
    folds = np.concatenate([cv.folds("0", rows), cv.folds("1", rows)])
    D = EncodedData.from_frame(X)
    core = C45ClassifierCore()
    prob = core._problem(D, y, classes)
    data = prob.pack()
    t_prob = cpu_timed(lambda: core._problem(D, y, classes), rounds)[0]
    t_kernel = cpu_timed(lambda: kfold.kfold_proba(prob, folds), rounds)[0]
    t_setup = cpu_timed(lambda: [kfold.fold_data(data, folds != k) for k in range(5)], rounds)[0]
    t_grow, grown = cpu_timed(lambda: _grown_folds(prob, folds, 5), rounds)
    return t_prob, t_kernel, t_setup, t_grow, _shared_share(prob, grown)  # type: ignore[arg-type]


def wide_phases(rounds: int = 20) -> None:
    """Where the merged set's 5-fold GLOO of each wide pair goes (this c45; CPU, best
    of ``rounds``): building its ``Problem``, the K-fold kernel, and in it the fold
    setup, the growing (each fold grown alone) and the rest (pruning, predicting);
    then the share of the split choices' rows at nodes shared by two or more fold
    trees (``docs/performance.md``, "Where a cached pair's time goes"). Growing is
    timed one call per fold, so it holds a few calls' overhead more than the kernel."""
    print(f" wide sets, the merged set's 5-fold GLOO by phase: CPU ms, best of {rounds}")
    print(
        f"   {'set':<20}{'rows':>6}{'Problem':>9}{'kernel':>9}{'setup':>8}{'growing':>9}"
        f"{'shared':>8}"
    )
    for label, rows, attributes, classes, kinds in WIDE_PAIRS:
        t_prob, t_kernel, t_setup, t_grow, share = _phases(rows, attributes, classes, kinds, rounds)
        print(
            f"   {label:<20}{2 * rows:>6}{t_prob * 1e3:9.2f}{t_kernel * 1e3:9.2f}"
            f"{t_setup * 1e3:8.2f}{(t_grow - t_setup) * 1e3:9.2f}{share:8.0%}"
        )


if __name__ == "__main__":  # ``python -m bench.bench_c45 --real|--wide [--quick]``: that part only
    revs = [a.split("=", 1)[1] for a in sys.argv if a.startswith("--against=")]
    if "--real" in sys.argv:
        warm_up()
        real_inputs("--quick" in sys.argv, revs[-1] if revs else None)
    elif "--wide-phases" in sys.argv:
        warm_up()
        wide_phases()
    elif "--wide" in sys.argv:
        warm_up()
        wide("--quick" in sys.argv, revs[-1] if revs else None)
    else:
        main("--quick" in sys.argv)
