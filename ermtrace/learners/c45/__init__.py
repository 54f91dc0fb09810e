"""C4.5 Release 8 exactly as Weka's J48, with an exact fast leave-one-out.

``C45Classifier`` is the estimator over ``core.C45ClassifierCore`` (the parameters and
the encoded path, without scikit-learn: what the engine fits); ``tree``
grows/collapses/prunes and applies the tree in compiled kernels over flat arrays,
``split`` scores candidate tests, ``loo`` is the leave-one-out, ``render`` prints
J48's text format, ``warm_up`` compiles the kernels into numba's on-disk cache.
``C45Classifier`` and ``warm_up`` are imported on first access, so importing the
core does not import scikit-learn.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ermtrace.learners.c45.estimator import C45Classifier
    from ermtrace.learners.c45.warm import warm_up

__all__ = ["C45Classifier", "warm_up"]

_LAZY = {
    "C45Classifier": "ermtrace.learners.c45.estimator",
    "warm_up": "ermtrace.learners.c45.warm",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        from importlib import import_module

        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'ermtrace.learners.c45' has no attribute {name!r}")
