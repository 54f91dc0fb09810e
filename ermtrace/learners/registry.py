"""Learners by name: ``make(name, **params)`` and ``available()``.

Names: ``c45``, ``nbc``, ``svm`` (the paper's learners, imported only when asked
for) and ``sklearn:<module>.<Class>`` for any scikit-learn classifier, e.g.
``sklearn:sklearn.naive_bayes.GaussianNB``; the latter is wrapped in
:class:`~ermtrace.learners.sklearn_adapter.SklearnAdapter` (nominal columns one-hot)
and its parameters go to the wrapped estimator.
"""

from __future__ import annotations

import ast
import importlib
import inspect
from collections.abc import Iterable
from typing import Any

from ermtrace.errors import LearnerError

PAPER_LEARNERS: dict[str, tuple[str, str, str]] = {
    "c45": (
        "ermtrace.learners.c45",
        "C45Classifier",
        "C4.5 release 8 decision tree (J48 defaults: CF 0.25, min 2 per branch)",
    ),
    "nbc": (
        "ermtrace.learners.nbc",
        "LoessNaiveBayes",
        "naive Bayes, LOESS (window 0.1) for continuous attributes",
    ),
    "svm": (
        "ermtrace.learners.svm",
        "PaperSVM",
        "C-SVC, C=100, polynomial kernel degree 3, coef0=1",
    ),
}

SKLEARN_PREFIX = "sklearn:"

#: What the engine fits for a paper learner when it is not the estimator ``make``
#: returns: a class with the same parameters, encoded path and numbers that does not
#: import scikit-learn (importing it costs most of a second of start-up).
ENGINE_LEARNERS: dict[str, tuple[str, str]] = {
    "c45": ("ermtrace.learners.c45.core", "C45ClassifierCore"),
    "nbc": ("ermtrace.learners.nbc.core", "LoessNaiveBayesCore"),
}


def parse_value(text: str) -> Any:
    """A ``KEY=VALUE`` value: Python literal where possible (ints, floats, bools,
    None, tuples...), also ``true``/``false``/``none`` in any case; else the string."""
    low = text.strip().lower()
    if low in ("true", "false"):
        return low == "true"
    if low in ("none", "null"):
        return None
    try:
        return ast.literal_eval(text.strip())
    except (ValueError, SyntaxError):
        return text


def parse_params(items: Iterable[str]) -> dict[str, Any]:
    """``["max_depth=3", "criterion=entropy"]`` -> ``{"max_depth": 3, "criterion": "entropy"}``."""
    params: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise LearnerError(f"learner parameter {item!r} is not KEY=VALUE")
        params[key] = parse_value(value)
    return params


def _import_class(dotted: str) -> type:
    module_name, _, cls_name = dotted.rpartition(".")
    if not module_name:
        raise LearnerError(f"learner 'sklearn:{dotted}' must name <module>.<Class>")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise LearnerError(
            f"cannot import module {module_name!r} for learner 'sklearn:{dotted}': {exc}"
        ) from exc
    try:
        cls = getattr(module, cls_name)
    except AttributeError:
        raise LearnerError(f"module {module_name!r} has no class {cls_name!r}") from None
    if not inspect.isclass(cls):
        raise LearnerError(f"'sklearn:{dotted}' is not a class")
    return cls


def _check_params(cls: type, params: dict[str, Any], name: str) -> None:
    try:
        valid = set(cls._get_param_names()) if hasattr(cls, "_get_param_names") else None
    except Exception:
        valid = None
    if valid is None:
        return
    unknown = sorted(set(params) - valid)
    if unknown:
        raise LearnerError(
            f"learner {name!r} has no parameter(s) {', '.join(unknown)}; "
            f"its parameters: {', '.join(sorted(valid)) or '(none)'}"
        )


def make(name: str, **params: Any) -> Any:
    """A fresh (unfitted) learner by name, with the given parameters."""
    return _build(name, params, engine=False)


def make_for_engine(name: str, **params: Any) -> Any:
    """What the engine fits for ``name``: :func:`make`'s learner, or for a paper learner
    in :data:`ENGINE_LEARNERS` its scikit-learn-free form (the same parameters, checked
    the same way, and the same numbers on the encoded path)."""
    return _build(name, params, engine=True)


def _build(name: str, params: dict[str, Any], engine: bool) -> Any:
    if name.startswith(SKLEARN_PREFIX):
        from ermtrace.learners.sklearn_adapter import SklearnAdapter

        dotted = name[len(SKLEARN_PREFIX) :]
        cls = _import_class(dotted)
        if not (hasattr(cls, "fit") and hasattr(cls, "predict_proba")):
            raise LearnerError(f"{dotted!r} is not a classifier with fit and predict_proba")
        _check_params(cls, params, name)
        try:
            est = cls(**params)
        except TypeError as exc:
            raise LearnerError(f"cannot build {dotted!r} with {params}: {exc}") from exc
        return SklearnAdapter(est)
    if name not in PAPER_LEARNERS:
        raise LearnerError(
            f"unknown learner {name!r}; choose one of {', '.join(PAPER_LEARNERS)} "
            f"or sklearn:<module>.<Class>"
        )
    module_name, cls_name, _ = PAPER_LEARNERS[name]
    if engine and name in ENGINE_LEARNERS:
        module_name, cls_name = ENGINE_LEARNERS[name]
    try:
        cls = getattr(importlib.import_module(module_name), cls_name)
    except (ImportError, AttributeError) as exc:
        raise LearnerError(f"learner {name!r} is not available: {exc}") from exc
    _check_params(cls, params, name)
    return cls(**params)


def available() -> list[tuple[str, str]]:
    """``[(name, one-line description)]`` for every learner name ``make`` accepts."""
    out = [(name, desc) for name, (_, _, desc) in PAPER_LEARNERS.items()]
    out.append(
        (
            "sklearn:<module>.<Class>",
            "any scikit-learn classifier with predict_proba, nominal columns one-hot "
            "(e.g. sklearn:sklearn.naive_bayes.GaussianNB)",
        )
    )
    return out


def as_engine_learner(estimator: Any) -> Any:
    """Return ``estimator`` in a form the engine can fit on attribute DataFrames.

    ermtrace's own learners (and adapters) are returned as they are; any other
    estimator is wrapped in :class:`SklearnAdapter` so nominal columns are one-hot.
    """
    from ermtrace.learners.sklearn_adapter import SklearnAdapter

    if isinstance(estimator, SklearnAdapter):
        return estimator
    if getattr(estimator, "_ermtrace_native", False) or type(estimator).__module__.startswith(
        "ermtrace."
    ):
        return estimator
    return SklearnAdapter(estimator)
