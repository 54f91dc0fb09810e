"""Robot controllers: random actions of fixed duration, and the bumper manoeuvre.

A controller runs at the control rate (ticks). Each action (`straight`, `left`,
`right`: forward while turning, and any `ExtraAction` a scenario file adds, e.g.
`back` or `stop`) lasts a fixed number of ticks. When the front bumper
reports a contact during an action, the action is cut (its step is flagged
`interrupted`), the robot backs up, turns a bit to the left on the spot, and then
starts the next action, as in the paper's section 5.

A chooser may also answer None ("no action is safe from here", see
`simgen.foresight`): the robot then turns on the spot to the left, as in the
manoeuvre's turn, and asks again. Turning on the spot does not move the robot's
centre, so it changes no distance; it is not a bumper event.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import Enum
from typing import Any

from simgen.bodies import RobotParams

ACTIONS = ("left", "straight", "right")
"""The paper's actions; a scenario may add `ExtraAction`s after them."""


@dataclass(frozen=True)
class ExtraAction:
    """An action beyond the paper's three, with its own motion for the whole action."""

    name: str
    speed: float = 0.0  # m/s along the heading (negative: backwards)
    turn_rate: float = 0.0  # rad/s, counter-clockwise positive (REP-103)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready, the turn rate in degrees/s as in a scenario file."""
        return {"name": self.name, "speed": self.speed, "turn_rate": math.degrees(self.turn_rate)}


class Phase(Enum):
    """What the robot is doing during a tick."""

    ACTION = "action"
    BACKUP = "backup"
    TURN = "turn"
    ROTATE = "rotate"  # turning on the spot before an action because none is safe


def ticks(duration: float, control_dt: float) -> int:
    """Number of control ticks of a duration (at least one for a positive duration)."""
    n = round(duration / control_dt)
    return max(n, 1) if duration > 0 else 0


class Controller:
    """State machine of one robot; `tick()` returns the velocity command for the next tick.

    `choose` gives the next action name, or None to turn on the spot first; it is
    called once per action start (and once more after each such turn), in tick
    order, so a seeded generator behind it makes the run reproducible.
    """

    def __init__(
        self,
        params: RobotParams,
        control_dt: float,
        choose: Callable[[], str | None],
        extra: Sequence[ExtraAction] = (),
    ) -> None:
        self.params = params
        self.choose = choose
        self.extra = {a.name: a for a in extra}
        self.actions = (*ACTIONS, *self.extra)
        self.action_ticks = ticks(params.action_duration, control_dt)
        self.backup_ticks = ticks(params.backup_duration, control_dt)
        self.turn_ticks = ticks(params.avoid_turn_duration, control_dt)
        self.phase = Phase.TURN
        self.left = 0  # ticks left in the current phase
        self.action: str | None = None
        self.started: str | None = None  # action started at the last tick, if any
        self.cut = False  # the last tick cut the running action
        self.rotations = 0  # turns on the spot because no action was safe

    def tick(self, bumped: bool) -> tuple[float, float]:
        """Advance one tick given the bumper state; return (linear m/s, angular rad/s)."""
        self.started = None
        self.cut = False
        if self.phase is Phase.ACTION and bumped and self.left > 0:
            self.cut = True
            self.phase, self.left = Phase.BACKUP, self.backup_ticks
        while self.left == 0:
            if self.phase is Phase.BACKUP:
                self.phase, self.left = Phase.TURN, self.turn_ticks
                continue
            choice = self.choose()
            if choice is None:
                self.phase, self.left = Phase.ROTATE, self.turn_ticks
                self.rotations += 1
                continue
            if choice not in self.actions:
                raise ValueError(f"unknown action {choice!r}")
            self.action = choice
            self.phase, self.left = Phase.ACTION, self.action_ticks
            self.started = choice
        self.left -= 1
        return self.command()

    def command(self) -> tuple[float, float]:
        """Velocity command of the current phase (REP-103: positive angular = left)."""
        p = self.params
        if self.phase is Phase.BACKUP:
            return -p.backup_speed, 0.0
        if self.phase in (Phase.TURN, Phase.ROTATE):
            return 0.0, p.avoid_turn_rate
        return self.action_command(self.action or "")

    def action_command(self, action: str) -> tuple[float, float]:
        """Velocity command of an action (what `simgen.foresight` traces ahead)."""
        p = self.params
        extra = self.extra.get(action)
        if extra is not None:
            return extra.speed, extra.turn_rate
        turn = {"left": p.turn_rate, "straight": 0.0, "right": -p.turn_rate}[action]
        return p.speed, turn

    def motion_direction(self, mid_heading: float) -> float:
        """World direction the drive pushes this tick: a wheeled robot drives along its
        heading at the middle of the tick (the chord of the commanded arc)."""
        return mid_heading

    @property
    def manoeuvring(self) -> bool:
        """True while the bumper's collision-avoidance manoeuvre runs (what `/robot/bumper`
        says); a turn on the spot because no action was safe is not one."""
        return self.phase in (Phase.BACKUP, Phase.TURN)


@dataclass(frozen=True)
class ShadowParams:
    """How a shadow robot keeps station near the learner (see `ShadowController`)."""

    gain: float = 1.0  # extra radial motion per unit of the learner's radial motion
    restore: float = 5.0  # 1/m: how fast the gain shrinks/grows with the distance error
    min_distance: float = 0.3  # m: preferred distances are clipped into [min, max]
    max_distance: float = 0.7
    wall_clearance: float = 0.12  # m: closer to a wall than this, it slides around the learner
    slide_speed: float = 0.07  # m/s around the learner while near a wall
    max_speed: float = 0.6  # m/s


class ShadowController:
    """An omnidirectional robot that shadows the learner and over-reacts to it.

    Every tick it moves with the learner's velocity plus `gain` times the learner's
    radial velocity along the line between them (so when the learner comes towards it,
    it backs off further than the learner came; when the learner leaves, it closes in
    further than the learner went). The over-reaction is scaled by
    exp(+-restore x (preferred - distance)), more when it brings the distance back
    towards the preferred one (its initial one, clipped), less otherwise, which keeps
    the shadow near without ever moving against the sign of the learner's move. Near
    a wall it slides around the learner, which leaves the distance unchanged. Its
    distance therefore grows when the learner faces it and shrinks when the learner
    turns its back: the opposite of a box. It has no bumper manoeuvre and keeps its
    heading.
    """

    def __init__(
        self, params: RobotParams, control_dt: float, shadow: ShadowParams, half: float
    ) -> None:
        self.params = params
        self.shadow = shadow
        self.control_dt = control_dt
        self.half = half
        self.learner: Any = None  # pymunk.Body of the learner
        self.body: Any = None  # pymunk.Body of this robot
        self.preferred = 0.0
        self.direction = 0.0  # world direction of motion for the coming tick
        self.started: str | None = None
        self.cut = False
        self.manoeuvring = False

    def attach(self, learner: Any, body: Any) -> None:
        """Bind the learner followed and this robot's own body (after both exist)."""
        self.learner, self.body = learner, body
        d = (body.position - learner.position).length
        self.preferred = min(max(d, self.shadow.min_distance), self.shadow.max_distance)

    def tick(self, bumped: bool) -> tuple[float, float]:
        """(speed m/s, 0): the speed along `direction`, which this tick also sets."""
        s = self.shadow
        lp, lv = self.learner.position, self.learner.velocity
        p = self.body.position
        rx, ry = p.x - lp.x, p.y - lp.y
        d = math.hypot(rx, ry) or 1e-9
        ux, uy = rx / d, ry / d
        radial = lv.x * ux + lv.y * uy  # learner's speed towards this robot
        # Over-react with the sign of the learner's move, more when that brings the
        # distance back towards the preferred one, less when it takes it further.
        error = max(min(s.restore * (self.preferred - d), 6.0), -6.0)
        out = s.gain * radial * math.exp(error if radial > 0 else -error)
        vx, vy = lv.x + out * ux, lv.y + out * uy
        # Near a wall: drop the part of the motion into it, slide around the learner.
        for axis, coord in ((0, p.x), (1, p.y)):
            if abs(coord) > self.half - self.params.radius - s.wall_clearance:
                inward = -math.copysign(1.0, coord)
                v_axis = vx if axis == 0 else vy
                if v_axis * inward < 0:
                    if axis == 0:
                        vx = 0.0
                    else:
                        vy = 0.0
                tx, ty = -uy, ux  # around the learner (counter-clockwise)
                t_in = (tx if axis == 0 else ty) * inward
                sign = 1.0 if t_in >= 0 else -1.0
                slide = s.slide_speed
                vx, vy = vx + sign * slide * tx, vy + sign * slide * ty
        speed = math.hypot(vx, vy)
        if speed > s.max_speed:
            vx, vy, speed = vx * s.max_speed / speed, vy * s.max_speed / speed, s.max_speed
        self.direction = math.atan2(vy, vx)
        return speed, 0.0

    def motion_direction(self, mid_heading: float) -> float:
        """World direction the drive pushes this tick: the one `tick` chose."""
        return self.direction
