"""c45's scikit-learn-free core: what the engine fits for ``--learner c45``.

``make_for_engine("c45")`` is a :class:`C45ClassifierCore`, which has the
estimator's parameters and encoded path (the estimator inherits them), takes and
refuses the same parameters as ``make("c45")``, and keeps an analysis with c45 from
importing scikit-learn (and the scipy.stats it imports) at all
(`tests/learners/test_engine_learners.py` runs one to check).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings

from ermtrace.learners import LearnerError, make, make_for_engine
from ermtrace.learners.c45 import C45Classifier
from ermtrace.learners.c45.core import C45ClassifierCore

from .test_nbc_encoded import encoded_problems

_PARAMS = (
    {},
    {"confidence": 0.1, "min_objects": 1, "subtree_raising": False, "collapse": False},
    {"confidence": 0.5, "min_objects": 3},
)


def test_engine_learner_is_the_core_with_the_same_parameters() -> None:
    params = {"confidence": 0.1, "min_objects": 3, "subtree_raising": False, "collapse": False}
    core = make_for_engine("c45", **params)
    est = make("c45", **params)
    assert type(core) is C45ClassifierCore and isinstance(est, C45ClassifierCore)
    assert core.get_params() == est.get_params() == params
    assert C45ClassifierCore().get_params() == C45Classifier().get_params()
    assert C45ClassifierCore._get_param_names() == C45Classifier._get_param_names()


def test_engine_learner_refuses_what_make_refuses() -> None:
    messages = []
    for build in (make, make_for_engine):
        with pytest.raises(LearnerError) as info:
            build("c45", cf=0.2)
        messages.append(str(info.value))
    assert messages[0] == messages[1]
    assert "its parameters: collapse, confidence, min_objects, subtree_raising" in messages[0]


@settings(max_examples=40, deadline=None)
@given(encoded_problems())
def test_core_and_estimator_give_the_same_bits(problem) -> None:  # type: ignore[no-untyped-def]
    D, y, k, T = problem
    for params in _PARAMS:
        core = C45ClassifierCore(**params).fit_encoded(D, y, k)
        est = C45Classifier(**params).fit_encoded(D, y, k)
        assert np.array_equal(core.predict_proba_encoded(T), est.predict_proba_encoded(T))
        assert np.array_equal(core.predict_proba_encoded(D), est.predict_proba_encoded(D))
        assert np.array_equal(
            C45ClassifierCore(**params).loo_proba_encoded(D, y, k),
            C45Classifier(**params).loo_proba_encoded(D, y, k),
        )
