"""Named actions from velocity commands: bins on the turn rate and on the forward speed.

An ``[action_bins]`` table of the mapping (``docs/ingest.md``, "Actions from
cmd_vel") cuts ``angular.z`` (rad/s, counter-clockwise positive) by ``turn_edges``
and ``linear.x`` (m/s) by ``speed_edges``, and names every bin. A command takes the
name of its turn bin; a turn bin named ``""`` leaves it to its speed bin; a speed bin
named ``""`` means the robot is idle: no action, no step. A value on an edge belongs
to the bin nearer zero (so the bin around zero, the dead band, is closed), and an edge
at zero given twice is a bin holding zero alone.

The default is the paper's three: turn edges and speed edges at ``+-dead_band``,
``right`` / ``left`` outside the turn dead band, ``straight`` for a command moving
inside it, idle when both are inside.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

KEYS = ("turn_edges", "turn_names", "speed_edges", "speed_names")
IDLE = ""
"""The name of a bin that gives no action (a turn bin: decided by the speed bins)."""


@dataclass(frozen=True)
class ActionBins:
    """Edges (ascending) and one name per bin on each axis; see the module docstring."""

    turn_edges: tuple[float, ...] = ()
    turn_names: tuple[str, ...] = (IDLE,)
    speed_edges: tuple[float, ...] = ()
    speed_names: tuple[str, ...] = (IDLE,)

    @classmethod
    def default(cls, dead_band: float) -> ActionBins:
        """The paper's three actions with the mapping's ``dead_band``."""
        band = (-dead_band, dead_band)
        return cls(band, ("right", IDLE, "left"), band, ("straight", IDLE, "straight"))

    @property
    def names(self) -> tuple[str, ...]:
        """The actions the bins give, each once, turn bins first, in bin order."""
        out: list[str] = []
        for n in (*self.turn_names, *self.speed_names):
            if n != IDLE and n not in out:
                out.append(n)
        return tuple(out)

    def turn_bin(self, angular: np.ndarray) -> np.ndarray:
        return bin_index(np.asarray(angular, dtype=float), self.turn_edges)

    def speed_bin(self, linear: np.ndarray) -> np.ndarray:
        return bin_index(np.asarray(linear, dtype=float), self.speed_edges)

    def label(self, linear: np.ndarray, angular: np.ndarray) -> np.ndarray:
        """Each command's action name (object array), ``""`` for an idle command."""
        turn = np.asarray(self.turn_names, dtype=object)[self.turn_bin(angular)]
        speed = np.asarray(self.speed_names, dtype=object)[self.speed_bin(linear)]
        return np.where(turn != IDLE, turn, speed).astype(object)

    def to_dict(self) -> dict[str, list[Any]]:
        """JSON-ready form, the TOML table's keys."""
        return {k: list(getattr(self, k)) for k in KEYS}


def bin_index(values: np.ndarray, edges: Sequence[float]) -> np.ndarray:
    """Bin of each value for ascending ``edges``: a value on an edge goes to the bin
    nearer zero; zero goes above the first edge at zero and below any other."""
    e = np.asarray(edges, dtype=float)
    if len(e) == 0:
        return np.zeros(len(values), dtype=np.intp)
    above = np.searchsorted(e, values, side="left")  # edges strictly below: v > 0
    below = np.searchsorted(e, values, side="right")  # edges at or below: v < 0
    zero = np.searchsorted(e, 0.0, side="left") + int(bool((e == 0).any()))
    return np.where(values > 0, above, np.where(values < 0, below, zero)).astype(np.intp)


def parse_bins(value: Any) -> tuple[ActionBins | None, list[str]]:
    """The ``[action_bins]`` table as :class:`ActionBins`, and every problem of its form
    (unknown keys, non-numbers, unsorted edges, a name count that does not fit)."""
    if isinstance(value, ActionBins):
        value = value.to_dict()
    if not isinstance(value, Mapping):
        return None, [
            "[action_bins] must be a table (turn_edges, turn_names, speed_edges, speed_names)"
        ]
    problems: list[str] = []
    unknown = sorted(set(value) - set(KEYS))
    if unknown:
        problems.append(
            f"[action_bins]: unknown key(s) {', '.join(unknown)} (known: {', '.join(KEYS)})"
        )
    if not set(value) & set(KEYS):
        problems.append(
            "[action_bins] names no bins (give turn_edges/turn_names or speed_edges/speed_names)"
        )
    parts: dict[str, Any] = {}
    for axis in ("turn", "speed"):
        edges_raw = value.get(f"{axis}_edges", [])
        names_raw = value.get(f"{axis}_names", [IDLE] if f"{axis}_edges" not in value else None)
        edges: list[float] = []
        if not isinstance(edges_raw, list) or not all(
            isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
            for x in edges_raw
        ):
            problems.append(
                f"[action_bins] {axis}_edges must be a list of finite numbers, got {edges_raw!r}"
            )
        else:
            edges = [float(x) for x in edges_raw]
            if any(b < a for a, b in itertools.pairwise(edges)):
                problems.append(
                    f"[action_bins] {axis}_edges must be ascending, got {edges_raw!r}: "
                    "unsorted edges make overlapping bins"
                )
        if names_raw is None:
            problems.append(f"[action_bins] {axis}_edges is given without {axis}_names")
            names_raw = []
        if not isinstance(names_raw, list) or not all(isinstance(n, str) for n in names_raw):
            problems.append(
                f"[action_bins] {axis}_names must be a list of strings, got {names_raw!r}"
            )
            names: list[str] = []
        else:
            names = [n.strip().lower() for n in names_raw]
            if isinstance(edges_raw, list) and len(names) != len(edges_raw) + 1:
                problems.append(
                    f"[action_bins] {axis}_names needs {len(edges_raw) + 1} names (one per bin "
                    f"of {len(edges_raw)} edge(s)), got {len(names)}"
                )
        parts[f"{axis}_edges"], parts[f"{axis}_names"] = tuple(edges), tuple(names)
    if problems:
        return None, problems
    bins = ActionBins(**parts)
    if not bins.names:
        return None, ['[action_bins] names no action (every bin is named "")']
    return bins, []


def bins_problems(
    bins: ActionBins,
    twists: Sequence[tuple[int, float, float]],
    renames: Mapping[str, str] | None = None,
) -> list[str]:
    """What is wrong with ``bins`` for this log's commands ``(t_ns, linear, angular)``:
    a named bin no command falls in, and ``[actions]`` labels (``renames``) that no bin
    gives. Empty when all is well; the caller joins the messages into its one error."""
    problems: list[str] = []
    arr = np.asarray([(r[1], r[2]) for r in twists], dtype=float).reshape(-1, 2)
    arr = arr[np.isfinite(arr).all(axis=1)]
    lin, ang = arr[:, 0], arr[:, 1]
    turn = bins.turn_bin(ang)
    hit_turn = np.bincount(turn, minlength=len(bins.turn_names))
    deferred = np.asarray(bins.turn_names, dtype=object)[turn] == IDLE
    hit_speed = np.bincount(bins.speed_bin(lin[deferred]), minlength=len(bins.speed_names))
    for axis, names, edges, hits, unit in (
        ("turn", bins.turn_names, bins.turn_edges, hit_turn, "rad/s"),
        ("speed", bins.speed_names, bins.speed_edges, hit_speed, "m/s"),
    ):
        for k, name in enumerate(names):
            if name != IDLE and hits[k] == 0:
                problems.append(
                    f"[action_bins] {axis} bin {k + 1} {_span(edges, k)} {unit} ({name!r}): "
                    f"no command of the log falls in it"
                    + (f" (of {len(lin):,} commands)" if len(lin) else " (the log has no command)")
                )
    unknown = sorted(set(renames or {}) - set(bins.names))
    if unknown:
        problems.append(
            f"[actions] renames {', '.join(map(repr, unknown))}, which no bin of the cmd_vel "
            f"discretisation gives (its actions: {', '.join(bins.names)})"
        )
    return problems


def _span(edges: Sequence[float], k: int) -> str:
    lo = f"{edges[k - 1]:g}" if k > 0 else "-inf"
    hi = f"{edges[k]:g}" if k < len(edges) else "inf"
    return f"[{lo}, {hi}]"
