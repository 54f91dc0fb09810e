"""CSVC (scikit-learn's libsvm binding called directly) equals sklearn.svm.SVC bit for
bit: the fitted model, its decision values, and numpy's global generator afterwards;
and PaperSVM on CSVC equals PaperSVM on SVC, fits, probabilities and leave-one-out.
CSVC's iteration bound (libsvm's own, where SVC has none) stops where SVC's max_iter does."""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.base import clone
from sklearn.exceptions import ConvergenceWarning
from sklearn.svm import SVC

from ermtrace.learners._tabular import infer_schema
from ermtrace.learners.encoded import EncodedData
from ermtrace.learners.svm import PaperSVM
from ermtrace.learners.svm.libsvm import CSVC, libsvm_max_iter

from .test_svm import robot

PARAMS: dict[str, Any] = dict(
    C=100.0, kernel="poly", degree=3, coef0=1.0, tol=1e-3, shrinking=True, cache_size=200.0
)


def svc(gamma: float) -> SVC:
    return SVC(gamma=gamma, decision_function_shape="ovo", **PARAMS)


def assert_same_model(direct: CSVC, ref: SVC, test: np.ndarray) -> None:
    assert np.array_equal(direct.classes_, ref.classes_)
    assert np.array_equal(direct.support_, ref.support_)
    assert np.array_equal(direct.support_vectors_, ref.support_vectors_)
    assert np.array_equal(direct.n_support_, ref.n_support_)
    assert np.array_equal(direct.dual_coef_, ref.dual_coef_)
    assert np.array_equal(direct.intercept_, ref.intercept_)
    assert np.array_equal(direct.n_iter_, ref.n_iter_)
    got, want = direct.decision_function(test), ref.decision_function(test)
    assert got.shape == want.shape and np.array_equal(got, want)


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(4, 60),
    width=st.integers(1, 7),
    k=st.integers(2, 5),
    labels=st.sampled_from(["codes", "signs", "strings"]),
    seed=st.integers(0, 2**31 - 1),
    grid=st.booleans(),
    shrinking=st.booleans(),
)
def test_csvc_equals_svc(
    n: int, width: int, k: int, labels: str, seed: int, grid: bool, shrinking: bool
) -> None:
    rng = np.random.default_rng(seed)
    # values on a coarse grid repeat rows, as merged learning sets do
    Z = rng.integers(0, 4, (n, width)) / 3.0 if grid else rng.random((n, width))
    codes = rng.integers(0, k, n)
    codes[:2] = [0, 1]  # at least two classes, as PaperSVM guarantees
    if labels == "signs":
        codes = np.where(codes % 2 == 0, 1, -1)
    y: np.ndarray = (
        np.array([f"c{c}" for c in codes], dtype=object) if labels == "strings" else codes
    )
    test = rng.random((7, width)) * 1.4 - 0.2  # outside the training range too
    params = dict(PARAMS, shrinking=shrinking)
    np.random.seed(seed % 1000)
    ref = SVC(gamma=1 / width, decision_function_shape="ovo", **params).fit(Z, y)
    after_ref = np.random.get_state()[1].copy()
    np.random.seed(seed % 1000)
    direct = CSVC(gamma=1 / width, **params).fit(Z, y)
    assert np.array_equal(np.random.get_state()[1], after_ref)
    assert_same_model(direct, ref, test)


def test_csvc_on_a_fancy_indexed_and_a_non_contiguous_input() -> None:
    rng = np.random.default_rng(5)
    Z = rng.random((40, 6))
    y = rng.integers(0, 3, 40)
    rows = rng.permutation(40)[:30]
    ref = svc(1 / 3).fit(Z[rows][:, ::2], y[rows])
    direct = CSVC(gamma=1 / 3, **PARAMS).fit(Z[rows][:, ::2], y[rows])
    assert_same_model(direct, ref, Z[:, ::2])


def _on_svc(monkeypatch: pytest.MonkeyPatch) -> None:
    """PaperSVM trained through scikit-learn's SVC, as before CSVC."""

    def through_svc(self: PaperSVM) -> SVC:
        return SVC(decision_function_shape="ovo", **self._svc_params())

    monkeypatch.setattr(PaperSVM, "_svc", through_svc)


@pytest.mark.parametrize("loo", ["exact", "reuse_sv"])
@pytest.mark.parametrize("three_classes", [False, True])
def test_paper_svm_on_csvc_equals_paper_svm_on_svc(
    monkeypatch: pytest.MonkeyPatch, loo: str, three_classes: bool
) -> None:
    X, y = robot(26, 8)
    if three_classes:
        y = np.where(X["dist"].to_numpy() > 2.0, "0", y).astype(object)
    test, _ = robot(15, 9)
    est = PaperSVM(loo=loo, random_state=4)
    fitted = PaperSVM(random_state=4).fit(X, y)
    got = (fitted.predict_proba(test), fitted.pairwise_decision_function(test), est.loo_proba(X, y))
    with monkeypatch.context() as m:
        _on_svc(m)
        ref = PaperSVM(random_state=4).fit(X, y)
        assert isinstance(ref.svc_, SVC)
        want = (ref.predict_proba(test), ref.pairwise_decision_function(test), est.loo_proba(X, y))
    assert isinstance(fitted.svc_, CSVC)
    assert len(fitted.classes_) == (3 if three_classes else 2)
    for a, b in zip(got, want, strict=True):
        assert a.shape == b.shape and np.array_equal(a, b)
    assert np.array_equal(fitted.prob_a_, ref.prob_a_)
    assert np.array_equal(fitted.prob_b_, ref.prob_b_)


def test_paper_svm_with_unsorted_codes_and_an_absent_class(monkeypatch: pytest.MonkeyPatch) -> None:
    X, y = robot(20, 3)
    codes = np.where(y == "+", 2, 0)  # class 1 absent
    data = EncodedData.from_frame(X, infer_schema(X))
    got = PaperSVM().fit_encoded(data, codes, 3).predict_proba_encoded(data)
    with monkeypatch.context() as m:
        _on_svc(m)
        want = PaperSVM().fit_encoded(data, codes, 3).predict_proba_encoded(data)
    assert np.array_equal(got, want) and np.all(got[:, 1] == 0.0)


def test_libsvm_max_iter_is_the_reference_libsvms_bound() -> None:
    assert libsvm_max_iter(0) == libsvm_max_iter(243) == 10_000_000
    assert libsvm_max_iter(100_000) == 10_000_000
    assert libsvm_max_iter(100_001) == 10_000_100
    assert libsvm_max_iter(2**31 // 100 + 1) == 2**31 - 1


@pytest.mark.parametrize("max_iter", [1, 3, 20])
def test_a_bound_reached_warns_and_stops_where_svc_stops(max_iter: int) -> None:
    rng = np.random.default_rng(11)
    Z, y = rng.random((50, 4)), rng.integers(0, 2, 50)
    test = rng.random((9, 4))
    with pytest.warns(ConvergenceWarning):
        ref = svc(0.25).set_params(max_iter=max_iter).fit(Z, y)
    with pytest.warns(ConvergenceWarning, match=f"bound of {max_iter} iterations on 50 rows"):
        direct = CSVC(gamma=0.25, max_iter=max_iter, **PARAMS).fit(Z, y)
    assert_same_model(direct, ref, test)


def test_the_default_bound_changes_nothing_that_converges_and_minus_one_is_unbounded() -> None:
    rng = np.random.default_rng(12)
    Z, y = rng.random((60, 5)), rng.integers(0, 3, 60)
    ref = svc(0.2).fit(Z, y)  # SVC: max_iter=-1
    with warnings.catch_warnings():
        warnings.simplefilter("error", ConvergenceWarning)
        for max_iter in (None, -1, 10_000):
            assert_same_model(CSVC(gamma=0.2, max_iter=max_iter, **PARAMS).fit(Z, y), ref, Z)


def test_paper_svm_passes_max_iter_to_every_training() -> None:
    X, y = robot(30, 6)
    assert PaperSVM().get_params()["max_iter"] is None
    assert clone(PaperSVM(max_iter=5)).max_iter == 5
    with pytest.warns(ConvergenceWarning, match="bound of 1 iterations"):
        fitted = PaperSVM(max_iter=1).fit(X, y)
    assert fitted.svc_.max_iter == 1 and np.array_equal(fitted.n_iter_, [1])
    with pytest.raises(ValueError, match="max_iter"):
        PaperSVM(max_iter=-2).fit(X, y)


CYCLING = Path(__file__).resolve().parents[1] / "fixtures" / "svm" / "cycling_243x5.npz"


def _cycling() -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    data = np.load(CYCLING)
    return data["X"], data["y"], dict(PARAMS, gamma=0.2)


def test_the_cycling_problem_does_not_converge_where_others_do() -> None:
    # every other training of the sweep it came from converged in under 40,000 iterations
    X, y, params = _cycling()
    with pytest.warns(ConvergenceWarning, match="bound of 1000000 iterations on 243 rows"):
        model = CSVC(max_iter=1_000_000, **params).fit(X, y)
    assert np.array_equal(model.n_iter_, [1_000_000])


@pytest.mark.long  # about 5 s of CPU: libsvm's ten million iterations
def test_the_default_bound_ends_a_training_that_cycles_for_ever() -> None:
    X, y, params = _cycling()
    with pytest.warns(ConvergenceWarning, match="bound of 10000000 iterations"):
        model = CSVC(**params).fit(X, y)
    assert np.array_equal(model.n_iter_, [libsvm_max_iter(len(X))])
    assert np.isfinite(model.decision_function(X)).all()
