"""ermtrace: Error Reduction Merging for robot logs."""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("ermtrace")
except PackageNotFoundError:  # running from a source tree without install
    __version__ = "0.0.0"

__all__ = ["ERMClassifier", "__version__"]


def __getattr__(name: str):
    # keep `import ermtrace` light: the meta-estimator (and scikit-learn) load on first use
    if name == "ERMClassifier":
        from ermtrace.meta import ERMClassifier

        return ERMClassifier
    raise AttributeError(f"module 'ermtrace' has no attribute {name!r}")
