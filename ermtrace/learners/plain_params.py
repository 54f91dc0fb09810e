"""Parameters in scikit-learn's conventions for learners that do not import it.

The engine's learners (``nbc.core.LoessNaiveBayesCore``, ``c45.core.C45ClassifierCore``)
keep scikit-learn out of an analysis's start-up, yet the engine copies and keys them
as it does an estimator (``get_params``, ``_get_param_names``). :class:`PlainParams`
gives them that from one list of names; their scikit-learn estimators derive from
them, with ``BaseEstimator``'s methods first.
"""

from __future__ import annotations

from typing import Any, ClassVar


class PlainParams:
    """``get_params``, ``_get_param_names`` and ``repr`` over ``_PARAM_NAMES``: the
    ``__init__`` arguments, sorted, each stored as given and a plain value."""

    _PARAM_NAMES: ClassVar[tuple[str, ...]] = ()

    @classmethod
    def _get_param_names(cls) -> list[str]:
        """The parameter names, sorted (as ``BaseEstimator._get_param_names``)."""
        return list(cls._PARAM_NAMES)

    def get_params(self, deep: bool = True) -> dict[str, Any]:
        """The parameters by name (they are plain values, so ``deep`` changes nothing)."""
        return {name: getattr(self, name) for name in self._PARAM_NAMES}

    def __repr__(self) -> str:
        params = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"{type(self).__name__}({params})"


__all__ = ["PlainParams"]
