"""Base learners: the paper's ``c45``, ``nbc``, ``svm`` and any scikit-learn classifier.

``make(name, **params)`` builds one by name, ``available()`` lists the names. The
paper's learners are scikit-learn classifiers of their own
(``from ermtrace.learners import C45Classifier, LoessNaiveBayes, PaperSVM``), each
imported only when asked for.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ermtrace.learners.registry import (
    LearnerError,
    as_engine_learner,
    available,
    make,
    make_for_engine,
    parse_params,
    parse_value,
)

if TYPE_CHECKING:
    from ermtrace.learners.c45 import C45Classifier
    from ermtrace.learners.nbc import LoessNaiveBayes
    from ermtrace.learners.sklearn_adapter import SklearnAdapter
    from ermtrace.learners.svm import PaperSVM

__all__ = [
    "C45Classifier",
    "LearnerError",
    "LoessNaiveBayes",
    "PaperSVM",
    "SklearnAdapter",
    "as_engine_learner",
    "available",
    "make",
    "make_for_engine",
    "parse_params",
    "parse_value",
]

_LAZY = {
    "C45Classifier": "ermtrace.learners.c45",
    "LoessNaiveBayes": "ermtrace.learners.nbc",
    "PaperSVM": "ermtrace.learners.svm",
    "SklearnAdapter": "ermtrace.learners.sklearn_adapter",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        from importlib import import_module

        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'ermtrace.learners' has no attribute {name!r}")
