"""ermtrace: Error Reduction Merging for robot logs.

The pipeline as functions (``docs/api.md``): ``ermtrace.load(log)``,
``ermtrace.analyze(log, learner="c45")``, ``ermtrace.compare(log)`` and
``ermtrace.sweep(scenario="4B8R")``, each giving an :class:`Analysis`;
``ERMClassifier`` is ERM as a scikit-learn meta-estimator.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version
from typing import TYPE_CHECKING, Any

try:
    __version__ = version("ermtrace")
except PackageNotFoundError:  # running from a source tree without install
    __version__ = "0.0.0"

if TYPE_CHECKING:
    from ermtrace.classifier import ERMClassifier
    from ermtrace.pipeline import Analysis, analyze, compare, load, sweep

__all__ = ["Analysis", "ERMClassifier", "__version__", "analyze", "compare", "load", "sweep"]

_LAZY = {
    "ERMClassifier": "ermtrace.classifier",
    "Analysis": "ermtrace.pipeline",
    "analyze": "ermtrace.pipeline",
    "compare": "ermtrace.pipeline",
    "load": "ermtrace.pipeline",
    "sweep": "ermtrace.pipeline",
}


def __getattr__(name: str) -> Any:
    # keep `import ermtrace` light: pandas, scikit-learn and the engine load on first use
    if name in _LAZY:
        from importlib import import_module

        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'ermtrace' has no attribute {name!r}")
