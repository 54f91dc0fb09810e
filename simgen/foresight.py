"""Collision foresight: would an action, started now, run the robot into something?

The paper's learning robot "avoids actions that lead to collision". Before it starts
an action, the robot traces the path its wheels would drive (the same chords the
arena's drive follows: one per control tick, along the heading at the middle of the
tick) and asks the arena whether its disc, anywhere on that path, would come within
`margin` of a wall, a passive object or another robot *where they are now*. Things
that move meanwhile (another robot driving into it, a box that robot pushes) cannot
be foreseen; the bumper manoeuvre handles those.

Queries only read the pymunk space (no body, shape or solver state changes), so a run
with foresight is as deterministic as one without.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import pymunk

FORESIGHT_MARGIN = 0.01
"""m of clearance the robot wants between its disc and anything on an action's path."""

MAX_ROTATIONS = 12
"""Turns on the spot (each the manoeuvre's 30 degrees) before the robot gives up looking
for a safe action and draws among all three: 12 x 30 = a full circle."""


def action_path(
    x: float, y: float, yaw: float, linear: float, angular: float, n_ticks: int, dt: float
) -> np.ndarray:
    """Centres after each of `n_ticks` control ticks of the command (linear, angular).

    The drive moves along the heading at the middle of each tick (`Arena.control`),
    so free motion follows the chords of the commanded arc; shape (n_ticks, 2).
    """
    k = np.arange(n_ticks, dtype=float)
    headings = yaw + angular * dt * (k + 0.5)
    steps = linear * dt * np.column_stack((np.cos(headings), np.sin(headings)))
    return np.array([x, y]) + np.cumsum(steps, axis=0)


def path_is_clear(
    space: pymunk.Space, own: pymunk.Shape, path: np.ndarray, radius: float, margin: float
) -> bool:
    """True when a disc of `radius` centred on every point of `path` stays more than
    `margin` away from every shape in `space` but `own`."""
    reach = radius + margin
    every = pymunk.ShapeFilter(group=own.filter.group)  # a group skips its own members
    for px, py in path:
        for hit in space.point_query((float(px), float(py)), reach, every):
            if hit.shape is not own:
                return False
    return True


class SafeChooser:
    """The learner's action choice with foresight: uniform among the safe actions.

    Called by a `Controller` at every action start. Returns None when no action is
    safe (the controller then turns on the spot and asks again); after
    `MAX_ROTATIONS` refusals in a row it draws among all actions, so a robot boxed in
    on every side still moves (and its bumper takes over). One draw from `rng` per
    returned action, `rng.integers(len(safe))`: with all actions safe this is the
    draw a robot without foresight makes, so the streams agree until the first
    unsafe action.
    """

    def __init__(
        self,
        rng: np.random.Generator,
        actions: Sequence[str],
        command: Callable[[str], tuple[float, float]],
        n_ticks: int,
        dt: float,
        margin: float = FORESIGHT_MARGIN,
    ) -> None:
        self.rng = rng
        self.actions = tuple(actions)
        self.command = command
        self.n_ticks = n_ticks
        self.dt = dt
        self.margin = margin
        self.space: pymunk.Space | None = None
        self.body: pymunk.Body | None = None
        self.shape: pymunk.Shape | None = None
        self.radius = 0.0
        self.refusals = 0  # consecutive None answers
        self.unsafe_starts = 0  # actions started although none was safe

    def attach(
        self, space: pymunk.Space, body: pymunk.Body, shape: pymunk.Shape, radius: float
    ) -> None:
        """Bind the robot (a disc of `radius`) whose paths are checked: its body and shape
        exist only after the controller that calls this chooser has been created."""
        self.space, self.body, self.shape, self.radius = space, body, shape, radius

    def safe_actions(self) -> list[str]:
        """The actions whose whole path is clear right now, in `actions` order."""
        if self.space is None or self.body is None or self.shape is None:
            raise RuntimeError("SafeChooser used before attach()")
        p, yaw = self.body.position, self.body.angle
        out = []
        for action in self.actions:
            linear, angular = self.command(action)
            path = action_path(p.x, p.y, yaw, linear, angular, self.n_ticks, self.dt)
            if path_is_clear(self.space, self.shape, path, self.radius, self.margin):
                out.append(action)
        return out

    def __call__(self) -> str | None:
        safe = self.safe_actions()
        if not safe:
            if self.refusals < MAX_ROTATIONS:
                self.refusals += 1
                return None
            safe = list(self.actions)
            self.unsafe_starts += 1
        self.refusals = 0
        return safe[int(self.rng.integers(len(safe)))]
