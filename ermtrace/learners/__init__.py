"""Base learners: the paper's ``c45``, ``nbc``, ``svm`` and any scikit-learn classifier.

``make(name, **params)`` builds one by name, ``available()`` lists the names. The
paper's learners live in their own modules and are imported only when asked for.
"""

from __future__ import annotations

from ermtrace.learners.registry import (
    LearnerError,
    as_engine_learner,
    available,
    make,
    parse_params,
    parse_value,
)

__all__ = ["LearnerError", "as_engine_learner", "available", "make", "parse_params", "parse_value"]
