"""The paper's dense test set: 10 x 10 start positions x 12 headings x 3 actions = 3600.

A scenario's extra actions (`simgen.controller.ExtraAction`) are labelled from the same
starts after the paper's three: 1200 examples more per action.

One box in the centre of the arena; the learning robot starts at each grid position
and heading, executes one action in the same physics as the runs (bumper manoeuvre
included), and the example is labelled by the sign of the change of its distance to
the box, measured when the next action would start.

Beside ``label`` (the paper's relation), each start keeps what every built-in relation
of ``ermtrace/relation.py`` needs for its own label of the same start: the distance and
bearing after the action (``dist_next``, ``ang_next``) and how far the box itself was
moved (``box_shift``, m; a push). ``ermtrace.relation.grid_test_set`` labels the grid
for a relation from them, so ``ang`` and ``motion`` have a ground-truth test set too.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import numpy as np
import pandas as pd

from simgen.arena import Arena, ArenaParams
from simgen.bodies import RobotParams
from simgen.controller import ACTIONS, Controller, ExtraAction
from simgen.observe import dist_ang, label

GRID_SIZE = 10
GRID_EXTENT = 0.8  # m: start positions span [-0.8, 0.8] in x and y (box at the origin)
HEADINGS_DEG = tuple(range(0, 360, 30))


def grid_points(extent: float = GRID_EXTENT, n: int = GRID_SIZE) -> np.ndarray:
    """The n start coordinates used for both x and y."""
    return np.linspace(-extent, extent, n)


def _scripted(first: str) -> Callable[[], str]:
    seq: Iterator[str] = iter((first,))

    def choose() -> str:
        return next(seq, "straight")

    return choose


def execute(
    robot: RobotParams,
    arena_params: ArenaParams,
    x: float,
    y: float,
    heading: float,
    action: str,
    extra: Sequence[ExtraAction] = (),
) -> tuple[float, float, float, float, float]:
    """Run one action (of the paper's three or ``extra``) from (x, y, heading rad) next
    to a box at the origin.

    Returns (dist, ang, dist after, ang after, box displacement), "after" meaning
    when the next action would start (any bumper manoeuvre included).
    """
    arena = Arena(arena_params)
    arena.add_object("box", "box", (0.0, 0.0), 0.0)
    ctrl = Controller(robot, arena_params.control_dt, _scripted(action), extra)
    agent = arena.add_robot("robot", robot, (x, y), heading, ctrl)
    arena.control()
    d0, a0 = dist_ang(x, y, heading, 0.0, 0.0)
    while True:
        for _ in range(arena_params.substeps):
            arena.step()
        arena.control()
        if ctrl.started is not None:
            break
    box = arena.bodies[0].position
    p = agent.body.position
    d1, a1 = dist_ang(p.x, p.y, agent.body.angle, box.x, box.y)
    return float(d0), float(a0), float(d1), float(a1), float(np.hypot(box.x, box.y))


def testgrid(
    robot: RobotParams | None = None,
    arena_params: ArenaParams | None = None,
    extent: float = GRID_EXTENT,
    n: int = GRID_SIZE,
    extra: Sequence[ExtraAction] = (),
) -> pd.DataFrame:
    """The dense test set: columns x, y, heading (deg), action, dist, ang, label, then
    dist_next, ang_next, box_shift (what the other relations' labels need); each start
    takes the paper's three actions, then the ``extra`` ones."""
    robot = robot or RobotParams()
    arena_params = arena_params or ArenaParams()
    coords = grid_points(extent, n)
    actions = (*ACTIONS, *(a.name for a in extra))
    rows: list[tuple[Any, ...]] = []
    for x in coords:
        for y in coords:
            for h in HEADINGS_DEG:
                for action in actions:
                    after = execute(
                        robot, arena_params, float(x), float(y), np.radians(h), action, extra
                    )
                    rows.append((float(x), float(y), float(h), action, *after))
    df = pd.DataFrame(rows, columns=["x", "y", "heading", "action", *_MEASURED])
    df["label"] = pd.array(label(df["dist"].to_numpy(), df["dist_next"].to_numpy()), dtype=object)
    df["action"] = df["action"].astype(object)
    return df[["x", "y", "heading", "action", "dist", "ang", "label", *_MEASURED[2:]]]


_MEASURED = ("dist", "ang", "dist_next", "ang_next", "box_shift")


@functools.lru_cache(maxsize=4)
def cached_testgrid(
    robot: RobotParams, arena_params: ArenaParams, extra: tuple[ExtraAction, ...] = ()
) -> pd.DataFrame:
    """`testgrid` computed once per process for the given physics and extra actions
    (callers must not mutate)."""
    return testgrid(robot, arena_params, extra=extra)
