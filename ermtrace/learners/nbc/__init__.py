"""The paper's naive Bayes with LOESS for continuous attributes ("nbc"), as Orange 2 ran it.

Laid out as c45 is: ``core`` (``LoessNaiveBayesCore``: the parameters, the encoded
path and its compiled kernels, without scikit-learn; what the engine fits),
``estimator`` (``LoessNaiveBayes``, the core plus scikit-learn's estimator API),
``loess`` (the LOESS curve and its window kernels), ``warm`` (``warm_up()``, every
kernel compiled into numba's on-disk cache). ``LoessNaiveBayes``, ``present_codes``
and ``warm_up`` are imported on first access, so importing the core does not import
scikit-learn.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ermtrace.learners.nbc.core import present_codes
    from ermtrace.learners.nbc.estimator import LoessNaiveBayes
    from ermtrace.learners.nbc.warm import warm_up

__all__ = ["LoessNaiveBayes", "present_codes", "warm_up"]

_LAZY = {
    "LoessNaiveBayes": "ermtrace.learners.nbc.estimator",
    "present_codes": "ermtrace.learners.nbc.core",
    "warm_up": "ermtrace.learners.nbc.warm",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        from importlib import import_module

        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'ermtrace.learners.nbc' has no attribute {name!r}")
