"""What the learner's camera reports: distance and angle from the learner to each object.

`dist` is metres between centres; `ang` is the bearing of the object relative to the
robot's heading, degrees in (-180, 180], counter-clockwise positive (REP-103: an
object on the robot's left has positive `ang`). The label of an example is "+" when
the distance grows or stays (`dist[t+1] >= dist[t]`), "-" when it shrinks.
`dist_ang` itself is ``ermtrace.geometry``'s, the one ingest uses, so a log's
observations are the same whether simgen or ingest computes them.

By default the camera sees the whole arena (the paper's overhead camera). A
`FieldOfView` limits it to a range and an opening angle around the learner's heading,
as an onboard camera and its tracker: an object outside it at some instant is not
reported then, so its track starts and ends mid-run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ermtrace.geometry import dist_ang, wrap_degrees
from ermtrace.geometry import distance_label as label

__all__ = ["FieldOfView", "dist_ang", "label", "three_rule_model", "wrap_degrees"]

MAX_RANGE = 100.0  # m: beyond any arena simgen builds


@dataclass(frozen=True)
class FieldOfView:
    """The learner's camera: objects within `range` metres (centre to centre) and at most
    `angle / 2` degrees either side of its heading are seen (`angle` = 360: all round)."""

    range: float = math.inf
    angle: float = 360.0  # degrees, the whole opening

    def __post_init__(self) -> None:
        if not (0.0 < self.range <= MAX_RANGE or self.range == math.inf):
            raise ValueError(f"view range must be in (0, {MAX_RANGE:g}] m, got {self.range!r}")
        if not 0.0 < self.angle <= 360.0:
            raise ValueError(f"view angle must be in (0, 360] degrees, got {self.angle!r}")

    def sees(self, dist: np.ndarray, ang: np.ndarray) -> np.ndarray:
        """Which (dist, ang) observations fall inside the view (boundaries included)."""
        inside = np.asarray(dist) <= self.range
        if self.angle < 360.0:
            inside &= np.abs(np.asarray(ang)) <= self.angle / 2.0
        return np.asarray(inside, dtype=bool)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: range in metres (None: unlimited) and the opening in degrees."""
        return {
            "range": None if self.range == math.inf else self.range,
            "angle": self.angle,
        }


def three_rule_model(ang: np.ndarray) -> np.ndarray:
    """The paper's approximate model: "-" when -90 <= ang <= 90, else "+"."""
    a = np.asarray(ang, dtype=float)
    return np.where(np.abs(a) <= 90.0, "-", "+").astype(object)
