"""nbc's scikit-learn-free core: what the engine fits for ``--learner nbc``.

``make_for_engine("nbc")`` is a :class:`LoessNaiveBayesCore`, which has the
estimator's parameters and encoded path (the estimator inherits them), takes and
refuses the same parameters as ``make("nbc")``, and keeps an analysis with nbc from
importing scikit-learn (and the scipy.stats it imports) at all
(`tests/learners/test_engine_learners.py` runs one to check).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings

from ermtrace.learners import LearnerError, make, make_for_engine
from ermtrace.learners.nbc import LoessNaiveBayes
from ermtrace.learners.nbc.core import LoessNaiveBayesCore

from .test_nbc_encoded import encoded_problems


def test_engine_learner_is_the_core_with_the_same_parameters() -> None:
    core = make_for_engine("nbc", window_proportion=0.25, n_points=7)
    est = make("nbc", window_proportion=0.25, n_points=7)
    assert type(core) is LoessNaiveBayesCore and isinstance(est, LoessNaiveBayesCore)
    assert core.get_params() == est.get_params()
    assert LoessNaiveBayesCore._get_param_names() == LoessNaiveBayes._get_param_names()
    assert type(make_for_engine("svm")) is type(make("svm"))


def test_engine_learner_refuses_what_make_refuses() -> None:
    messages = []
    for build in (make, make_for_engine):
        with pytest.raises(LearnerError) as info:
            build("nbc", window=0.2)
        messages.append(str(info.value))
    assert messages[0] == messages[1]
    assert "its parameters: n_points, window_proportion" in messages[0]


@settings(max_examples=40, deadline=None)
@given(encoded_problems())
def test_core_and_estimator_give_the_same_bits(problem) -> None:  # type: ignore[no-untyped-def]
    D, y, k, T = problem
    for params in ({}, {"window_proportion": 0.5, "n_points": 5}):
        core = LoessNaiveBayesCore(**params).fit_encoded(D, y, k)
        est = LoessNaiveBayes(**params).fit_encoded(D, y, k)
        assert np.array_equal(core.predict_proba_encoded(T), est.predict_proba_encoded(T))
        assert np.array_equal(
            LoessNaiveBayesCore(**params).loo_proba_encoded(D, y, k),
            LoessNaiveBayes(**params).loo_proba_encoded(D, y, k),
        )
