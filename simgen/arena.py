"""The arena: a 2.0 m x 2.0 m walled floor in pymunk, its objects, and stepping.

World frame `world`, origin at the arena centre, x forward, y left, yaw
counter-clockwise (REP-103). Time advances in control ticks (`control_hz`); each tick
is `substeps` fixed physics steps. The sequence of pymunk operations depends only on
the scenario and the seed, so runs are reproducible (pymunk is deterministic for the
same sequence of operations on the same build).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np
import pymunk

from simgen.bodies import (
    OBJECT,
    ROBOT,
    WALL,
    RobotParams,
    add_drive,
    make_object,
    make_robot,
)
from simgen.controller import Controller, ShadowController


@dataclass(frozen=True)
class ArenaParams:
    """Geometry and timing of the arena."""

    size: float = 2.0  # m, square side
    wall_thickness: float = 0.05  # m
    control_hz: int = 30  # controller and bumper rate (Webots-like 33 ms basic step)
    substeps: int = 4  # physics steps per control tick: 120 Hz physics
    iterations: int = 20  # pymunk solver iterations
    collision_slop: float = 0.0005  # m of overlap the solver tolerates

    @property
    def control_dt(self) -> float:
        return 1.0 / self.control_hz

    @property
    def physics_dt(self) -> float:
        return 1.0 / (self.control_hz * self.substeps)

    @property
    def half(self) -> float:
        return self.size / 2.0

    def to_dict(self) -> dict[str, float | int | str]:
        d: dict[str, float | int | str] = dict(asdict(self))
        d["frame"] = "world"
        d["origin"] = "centre"
        d["physics_hz"] = self.control_hz * self.substeps
        return d


@dataclass
class Agent:
    """A robot in the arena: its body, controller and the command it is executing."""

    name: str
    body: pymunk.Body
    shape: pymunk.Shape
    controller: Controller | ShadowController
    motor: pymunk.Body  # kinematic body whose velocity the wheels impose on `body`
    linear: float = 0.0
    angular: float = 0.0
    bumped: bool = False  # front contact since the last control tick
    wall_bumper: bool = True  # False: a wall contact does not start the manoeuvre (it slides)


@dataclass
class Arena:
    """A pymunk space with walls, passive objects and robots (the learner is `robot`)."""

    params: ArenaParams = field(default_factory=ArenaParams)
    space: pymunk.Space = field(init=False)
    names: list[str] = field(init=False, default_factory=list)  # logging order
    bodies: list[pymunk.Body] = field(init=False, default_factory=list)
    agents: list[Agent] = field(init=False, default_factory=list)
    touched: dict[str, float] = field(init=False, default_factory=dict)  # first contact time
    step_count: int = field(init=False, default=0)  # physics steps so far

    def __post_init__(self) -> None:
        self.space = pymunk.Space()
        self.space.gravity = (0.0, 0.0)
        self.space.damping = 1.0
        self.space.iterations = self.params.iterations
        # pymunk's default slop (0.1) assumes pixels; in metres it would allow 10 cm overlap.
        self.space.collision_slop = self.params.collision_slop
        self._agent_of: dict[pymunk.Shape, Agent] = {}
        self._object_of: dict[pymunk.Shape, str] = {}
        self._add_walls()
        self.space.on_collision(ROBOT, None, pre_solve=self._robot_contact)
        self.space.on_collision(OBJECT, None, begin=self._object_contact)

    @property
    def time(self) -> float:
        """Simulated seconds since the start."""
        return self.step_count / (self.params.control_hz * self.params.substeps)

    def _add_walls(self) -> None:
        h, r = self.params.half, self.params.wall_thickness / 2.0
        c = h + r  # segment centre line, so that the inner faces are at +-half
        e = h + 2 * r
        for a, b in (
            ((-e, -c), (e, -c)),
            ((-e, c), (e, c)),
            ((-c, -e), (-c, e)),
            ((c, -e), (c, e)),
        ):
            wall = pymunk.Segment(self.space.static_body, a, b, r)
            wall.friction = 0.5
            wall.elasticity = 0.0
            wall.collision_type = WALL
            self.space.add(wall)

    def add_object(self, name: str, kind: str, position: tuple[float, float], angle: float) -> None:
        """Add a passive object (box, cylinder, ball)."""
        body = make_object(self.space, kind, position, angle)
        for shape in body.shapes:
            self._object_of[shape] = name
        self.names.append(name)
        self.bodies.append(body)

    def add_robot(
        self,
        name: str,
        params: RobotParams,
        position: tuple[float, float],
        angle: float,
        controller: Controller | ShadowController,
    ) -> Agent:
        """Add a velocity-controlled robot with a front bumper."""
        body, shape = make_robot(self.space, params, position, angle)
        agent = Agent(name, body, shape, controller, add_drive(self.space, body, params))
        self._agent_of[shape] = agent
        self.names.append(name)
        self.bodies.append(body)
        self.agents.append(agent)
        return agent

    def _robot_contact(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        points = arbiter.contact_point_set.points
        if not points:
            return
        a, b = arbiter.shapes
        for shape, other in ((a, b), (b, a)):
            agent = self._agent_of.get(shape)
            if agent is None or agent.bumped:
                continue
            if not agent.wall_bumper and other.collision_type == WALL:
                continue
            body = agent.body
            half = agent.controller.params.bumper_half_angle
            for p in points:
                px = 0.5 * (p.point_a.x + p.point_b.x) - body.position.x
                py = 0.5 * (p.point_a.y + p.point_b.y) - body.position.y
                rel = math.atan2(py, px) - body.angle
                rel = math.atan2(math.sin(rel), math.cos(rel))
                if abs(rel) <= half:
                    agent.bumped = True
                    break

    def _object_contact(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        for shape in arbiter.shapes:
            name = self._object_of.get(shape)
            if name is not None and name not in self.touched:
                self.touched[name] = self.time

    def control(self) -> None:
        """Start of a control tick: every controller reads its bumper and sets its command.

        The wheels command a velocity once per tick, along the heading at the middle
        of the tick (heading + angular * tick / 2), so that free motion follows the
        chord of the commanded arc. The command acts through force-limited velocity
        constraints (`add_drive`) solved together with the contacts: a robot pushes
        boxes, but does not sink into walls or other robots.
        """
        half_tick = 0.5 * self.params.control_dt
        for agent in self.agents:
            agent.linear, agent.angular = agent.controller.tick(agent.bumped)
            agent.bumped = False
            a = agent.controller.motion_direction(agent.body.angle + agent.angular * half_tick)
            agent.motor.velocity = (agent.linear * math.cos(a), agent.linear * math.sin(a))
            agent.motor.angular_velocity = agent.angular

    def step(self) -> None:
        """One fixed physics step."""
        self.space.step(self.params.physics_dt)
        self.step_count += 1

    def tick(self) -> None:
        """A whole control tick: `control()` then `substeps` physics steps."""
        self.control()
        for _ in range(self.params.substeps):
            self.step()

    def state(self, wrap: bool = True) -> np.ndarray:
        """Current (x, y, yaw) of every body in `names` order, shape (n, 3), yaw in (-pi, pi]
        (unwrapped when `wrap` is False, for callers that wrap many samples at once)."""
        out = np.empty((len(self.bodies), 3))
        for i, b in enumerate(self.bodies):
            p = b.position
            out[i, 0] = p.x
            out[i, 1] = p.y
            out[i, 2] = b.angle
        if wrap:
            out[:, 2] = wrap_angle(out[:, 2])
        return out


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Wrap radians to (-pi, pi]."""
    w = np.mod(a + np.pi, 2 * np.pi) - np.pi
    return np.where(w == -np.pi, np.pi, w)


def place(
    rng: np.random.Generator,
    radii: list[float],
    half: float,
    gap: float = 0.04,
    tries: int = 2000,
) -> np.ndarray | None:
    """Random non-overlapping centres for discs of the given radii inside the arena.

    Sequential rejection sampling (uniform for each disc given those before it);
    returns None when some disc finds no free spot in `tries` draws.
    """
    centres = np.empty((len(radii), 2))
    for i, r in enumerate(radii):
        lim = half - r - gap / 2.0
        if lim <= 0:
            return None
        for _ in range(tries):
            c = rng.uniform(-lim, lim, size=2)
            if i == 0:
                break
            d = np.hypot(*(centres[:i] - c).T)
            if np.all(d >= np.asarray(radii[:i]) + r + gap):
                break
        else:
            return None
        centres[i] = c
    return centres
