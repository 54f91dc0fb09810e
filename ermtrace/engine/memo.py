"""What the strategies of one slice share: models fitted on the same members, their scores.

NoMerging's single objects and ERM's unmerged ones are the same fits on the same
data, and MergeAll's model is often ERM's last merge, so a replay (``ermtrace/engine/loop.py``)
opens one :class:`SliceMemo` per slice (:func:`sharing`) and every fit on that
slice's learning sets (``strategies.fit_group_models``, ``pairs.PairEstimator``)
and every score of its models (``scoring``) goes through it. Entries keep the
objects their keys name (the learner, the model, the scored examples) alive, so an
``id()`` in a key can never be reused by another object while the memo exists
(docs/engine.md). Outside a replay's sequential path no memo is open and everything
is computed afresh.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from contextvars import ContextVar
from typing import Any

from ermtrace.learningsets import LearningSets

_PARAM_NAMES: dict[type, tuple[str, ...] | None] = {}


def learner_key(learner: Any) -> str:
    """The learner's class and parameter values as text: what its models depend on.

    The same information as a scikit-learn estimator's ``repr`` (which pretty-prints
    through ``get_params`` and ``inspect.signature``, about a millisecond per call,
    once per fit in a replay), read directly: the parameter names once per class,
    then ``getattr`` per call (by scikit-learn's convention a parameter is stored as
    the attribute of that name). Objects without ``get_params`` use ``repr``.
    """
    klass = type(learner)
    if klass not in _PARAM_NAMES:
        get_params = getattr(learner, "get_params", None)
        _PARAM_NAMES[klass] = tuple(get_params(deep=False)) if callable(get_params) else None
    names = _PARAM_NAMES[klass]
    if names is None:
        return repr(learner)
    values = ", ".join(f"{n}={getattr(learner, n, None)!r}" for n in names)
    return f"{klass.__module__}.{klass.__qualname__}({values})"


class SliceMemo:
    """Models and scores of one slice's learning sets ``sets``, shared by its strategies."""

    __slots__ = ("_models", "_scores", "sets")

    def __init__(self, sets: LearningSets) -> None:
        self.sets = sets
        #: (learner id, learner parameters, members) -> (learner, model)
        self._models: dict[tuple[int, str, tuple[str, ...]], tuple[Any, Any]] = {}
        #: (kind, model id, examples id) -> (model, examples, score)
        self._scores: dict[tuple[str, int, int], tuple[Any, Any, Any]] = {}

    def model(self, learner: Any, members: Sequence[str], fit: Callable[[], Any]) -> Any:
        """``fit()``'s model of ``learner`` on the concatenation of ``members`` (in that
        order), fitted once. The key holds the learner's parameters, so a learner changed
        in between never gets a stale model."""
        key = (id(learner), learner_key(learner), tuple(members))
        hit = self._models.get(key)
        if hit is not None and hit[0] is learner:
            return hit[1]
        model = fit()
        self._models[key] = (learner, model)
        return model

    def score(self, kind: str, model: Any, examples: Any, compute: Callable[[], Any]) -> Any:
        """``compute()``, the ``kind`` score of ``model`` on ``examples``, computed once."""
        key = (kind, id(model), id(examples))
        hit = self._scores.get(key)
        if hit is not None and hit[0] is model and hit[1] is examples:
            return hit[2]
        value = compute()
        self._scores[key] = (model, examples, value)
        return value


_OPEN: ContextVar[SliceMemo | None] = ContextVar("ermtrace_slice_memo", default=None)


@contextmanager
def sharing(sets: LearningSets) -> Iterator[SliceMemo]:
    """Open a memo for the strategies run on ``sets`` inside the ``with`` block."""
    memo = SliceMemo(sets)
    token = _OPEN.set(memo)
    try:
        yield memo
    finally:
        _OPEN.reset(token)


def open_memo(sets: LearningSets) -> SliceMemo | None:
    """The memo open for ``sets`` (the very object), or None."""
    memo = _OPEN.get()
    return memo if memo is not None and memo.sets is sets else None


def fitted(sets: LearningSets, learner: Any, members: Sequence[str], fit: Callable[[], Any]) -> Any:
    """``fit()``, through the memo open for ``sets`` when there is one."""
    memo = open_memo(sets)
    return fit() if memo is None else memo.model(learner, members, fit)
