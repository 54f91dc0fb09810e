"""C45Classifier against scikit-learn's estimator checks.

No check is an expected failure: input validation, ``n_features_in_`` /
``feature_names_in_``, NotFittedError before ``fit`` and parameter validation
(``_parameter_constraints``) follow scikit-learn's conventions. One exception on
scikit-learn before 1.7.1 only, where a check itself is broken for estimators with
categorical input (see ``EXPECTED_FAILED``).
"""

from __future__ import annotations

from typing import Any

import pytest
import sklearn
from sklearn.utils._param_validation import InvalidParameterError
from sklearn.utils.estimator_checks import parametrize_with_checks
from sklearn.utils.fixes import parse_version

from ermtrace.learners.c45 import C45Classifier

EXPECTED_FAILED: dict[str, str] = {}
if parse_version(sklearn.__version__) < parse_version("1.7.1"):
    EXPECTED_FAILED["check_positive_only_tag_during_fit"] = (
        "the check subtracts a float mean in place from the int32 data it builds for "
        "categorical estimators, which numpy refuses before fit runs (fixed in 1.7.1)"
    )


def _expected_failed(estimator: Any) -> dict[str, str]:
    return EXPECTED_FAILED


@parametrize_with_checks([C45Classifier()], expected_failed_checks=_expected_failed)
def test_sklearn_contract(estimator: Any, check: Any) -> None:
    check(estimator)


@pytest.mark.parametrize(
    "params",
    [{"confidence": 1.0}, {"confidence": "0.25"}, {"min_objects": 2.0}, {"collapse": "yes"}],
)
def test_parameters_are_validated_by_their_constraints(params: dict) -> None:
    with pytest.raises(InvalidParameterError, match=next(iter(params))):
        C45Classifier(**params).fit([[0.0], [1.0]], [0, 1])
