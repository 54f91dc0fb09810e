"""The paper's SVM ("svm"): libsvm C-SVC with Orange 2's preprocessing and Platt scaling.

Laid out as c45 and nbc are: ``core`` (Orange's preprocessing and libsvm's ``-b 1``
probability procedure on arrays, without scikit-learn), ``libsvm`` (``CSVC``:
scikit-learn's libsvm binding called as ``sklearn.svm.SVC`` calls it, without its
per-call validation) and ``estimator`` (``PaperSVM``, the scikit-learn estimator).
It has no compiled kernels of its own: libsvm is the kernel. Names are imported on
first access.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ermtrace.learners.svm.core import (
        MIN_PROB,
        multiclass_probability,
        sigmoid_predict,
        sigmoid_train,
    )
    from ermtrace.learners.svm.estimator import PaperSVM

__all__ = ["MIN_PROB", "PaperSVM", "multiclass_probability", "sigmoid_predict", "sigmoid_train"]

_LAZY = {
    "MIN_PROB": "ermtrace.learners.svm.core",
    "PaperSVM": "ermtrace.learners.svm.estimator",
    "multiclass_probability": "ermtrace.learners.svm.core",
    "sigmoid_predict": "ermtrace.learners.svm.core",
    "sigmoid_train": "ermtrace.learners.svm.core",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        from importlib import import_module

        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'ermtrace.learners.svm' has no attribute {name!r}")
