"""One simulated run: `simulate(scenario, actions, seed)` -> `SimRun`.

The learning robot (`robot`) performs `actions` random actions among the scenario's
objects. The run ends when action number `actions` starts, so the observations table
has rows for steps 0..actions and gives exactly `actions` examples per object. With a
field of view (`Scenario.view`) an object has a pose sample, and a row at a step, only
when the learner sees it then: its track starts and ends mid-run, as a tracker's does.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
import pymunk

from ermtrace.errors import InputError
from ermtrace.geometry import canonical_yaw, dist_ang
from simgen import __version__
from simgen.arena import Agent, Arena, ArenaParams, place
from simgen.bodies import RobotParams, footprint_radius
from simgen.controller import (
    ACTIONS,
    Controller,
    ExtraAction,
    ShadowController,
    ShadowParams,
)
from simgen.foresight import SafeChooser
from simgen.observe import FieldOfView
from simgen.scenarios import PLACEMENT_GAP, Scenario

MAX_ACTIONS = 20_000  # 4B8R at 30 Hz: ~8 million pose rows, a few hundred MB
MAX_POSE_ROWS = 40_000_000  # pose samples x bodies a run may hold in memory (~2 GB)


@dataclass
class SimRun:
    """Everything a run produced, before any file is written (architecture.md)."""

    poses: pd.DataFrame  # t, object, x, y, yaw
    actions: pd.DataFrame  # t, step, action, interrupted
    cmd_vel: pd.DataFrame  # t, linear, angular
    bumper: pd.DataFrame  # t, active
    observations: pd.DataFrame  # step, object, dist, ang, action, behaviour, interrupted
    metadata: dict[str, Any]
    testgrid: pd.DataFrame | None = None  # x, y, heading, action, dist, ang, label
    touched: dict[str, float] = field(default_factory=dict)  # object -> first contact time
    # learner: turns on the spot because no action was safe, actions started although none was
    learner_stats: dict[str, int] = field(default_factory=dict)
    # step, object, x, y, t: each object's own world position at each step start
    # (for the relations about the object's own motion, ermtrace/relation.py)
    positions: pd.DataFrame | None = None


def valid_pose_rates(scenario: Scenario) -> list[int]:
    """Pose rates (Hz) that sample the physics at a regular, exact period."""
    hz = scenario.arena.control_hz * scenario.arena.substeps
    return [r for r in range(1, hz + 1) if hz % r == 0]


def random_chooser(rng: np.random.Generator, actions: Sequence[str] = ACTIONS) -> Callable[[], str]:
    """Uniform random actions from a seeded generator."""
    names = tuple(actions)

    def choose() -> str:
        return names[int(rng.integers(len(names)))]

    return choose


def build_arena(scenario: Scenario, seed: int) -> Arena:
    """The arena with the learner and the scenario's objects at seeded random places."""
    scenario.check_fits()
    seq = np.random.SeedSequence(seed)
    place_seq, learner_seq, *robot_seqs = seq.spawn(2 + len(scenario.objects))
    rng = np.random.default_rng(place_seq)
    radii = [footprint_radius("robot", scenario.robot)]
    radii += [footprint_radius(o.kind, scenario.robot) for o in scenario.objects]
    centres = place(rng, radii, scenario.arena.half, gap=PLACEMENT_GAP)
    if centres is None:
        raise InputError(
            None,
            f"scenario {scenario.name}: could not place {len(radii)} bodies "
            f"without overlap (seed {seed}); use fewer objects",
        )
    angles = rng.uniform(-np.pi, np.pi, size=len(radii))
    arena = Arena(scenario.arena)
    dt = scenario.arena.control_dt
    learner = _wheeled(
        arena,
        "robot",
        scenario.robot,
        (float(centres[0, 0]), float(centres[0, 1])),
        float(angles[0]),
        np.random.default_rng(learner_seq),
        scenario.learner_foresight,
        scenario.actions,
    )
    for i, obj in enumerate(scenario.objects, start=1):
        pos, ang = (float(centres[i, 0]), float(centres[i, 1])), float(angles[i])
        if obj.kind != "robot":
            arena.add_object(obj.name, obj.kind, pos, ang)
            continue
        params = obj.params(scenario.robot)
        if obj.drive == "shadow":
            # Too weak to push a box (floor friction ~1.8 N): a shadow moves around things.
            params = dataclasses.replace(params, drive_force=SHADOW_DRIVE_FORCE)
            shadow = ShadowController(
                params, dt, ShadowParams(max_speed=params.speed), scenario.arena.half
            )
            agent = arena.add_robot(obj.name, params, pos, ang, shadow)
            shadow.attach(learner.body, agent.body)
        else:
            agent = _wheeled(
                arena,
                obj.name,
                params,
                pos,
                ang,
                np.random.default_rng(robot_seqs[i - 1]),
                obj.drive == "foresight",
            )
            agent.wall_bumper = obj.walls == "bumper"
            if not obj.collide_robots:
                # Shapes of one non-zero group never collide: these robots pass
                # through each other (and foresight ignores them), not through the rest.
                agent.shape.filter = pymunk.ShapeFilter(group=PASSING_GROUP)
    return arena


SHADOW_DRIVE_FORCE = 1.0  # N
PASSING_GROUP = 1  # pymunk shape group of the robots with collide_robots = false


def _wheeled(
    arena: Arena,
    name: str,
    params: RobotParams,
    pos: tuple[float, float],
    angle: float,
    rng: np.random.Generator,
    foresight: bool,
    extra: Sequence[ExtraAction] = (),
) -> Agent:
    """A wheeled robot with random actions (the paper's three and ``extra``), drawn
    among the safe ones with `foresight`."""
    dt = arena.params.control_dt
    probe = Controller(params, dt, lambda: None, extra)
    if not foresight:
        return arena.add_robot(
            name,
            params,
            pos,
            angle,
            Controller(params, dt, random_chooser(rng, probe.actions), extra),
        )
    chooser = SafeChooser(rng, probe.actions, probe.action_command, probe.action_ticks, dt)
    agent = arena.add_robot(name, params, pos, angle, Controller(params, dt, chooser, extra))
    chooser.attach(arena.space, agent.body, agent.shape, params.radius)
    return agent


def simulate(
    scenario: Scenario,
    actions: int = 100,
    seed: int = 0,
    pose_rate_hz: int | None = 30,
    testgrid: bool = True,
    progress: Callable[[int], None] | None = None,
    start_time_ns: int | None = None,
) -> SimRun:
    """Run the scenario for `actions` learner actions; `pose_rate_hz=None` logs no pose stream.

    `progress(step)` is called at every action start. With `testgrid`, the dense test
    set of the learner's physics is attached (computed once per process, cached).
    `start_time_ns` is the wall-clock time (ns since the Unix epoch) of simulated time 0,
    recorded in the metadata; message logs are stamped from it, as a recorder stamps
    them (default `DEFAULT_START_TIME_NS`, a fixed date, so runs stay reproducible).
    """
    start = DEFAULT_START_TIME_NS if start_time_ns is None else start_time_ns
    if isinstance(start, bool) or not isinstance(start, int) or not 0 <= start <= MAX_START_TIME_NS:
        raise InputError(
            None, f"start time must be integer nanoseconds in 0..{MAX_START_TIME_NS}, got {start!r}"
        )
    if isinstance(actions, bool) or not isinstance(actions, int) or not 1 <= actions <= MAX_ACTIONS:
        raise InputError(None, f"actions must be an integer in 1..{MAX_ACTIONS}, got {actions!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError(None, f"seed must be a non-negative integer, got {seed!r}")
    rates = valid_pose_rates(scenario)
    if pose_rate_hz is not None and pose_rate_hz not in rates:
        raise InputError(
            None,
            f"pose rate must divide the {rates[-1]} Hz physics rate "
            f"(one of {', '.join(map(str, rates))}), got {pose_rate_hz!r}",
        )
    # an action lasts action_duration; manoeuvres only lengthen a run, so this is a floor
    rows = (len(scenario.objects) + 1) * actions * scenario.robot.action_duration
    if pose_rate_hz and rows * pose_rate_hz > MAX_POSE_ROWS:
        raise InputError(
            None,
            f"{len(scenario.objects) + 1} bodies x {actions} actions at {pose_rate_hz} Hz "
            f"would log over {rows * pose_rate_hz:,.0f} pose samples (limit {MAX_POSE_ROWS:,}); "
            "use fewer actions or a lower --pose-rate",
        )
    arena = build_arena(scenario, seed)
    learner = arena.agents[0]
    n_bodies = len(arena.bodies)
    physics_hz = scenario.arena.control_hz * scenario.arena.substeps
    sample_every = physics_hz // pose_rate_hz if pose_rate_hz else 0

    pose_t: list[float] = []
    pose_state: list[np.ndarray] = []
    act_t: list[float] = []
    act_name: list[str] = []
    act_cut: list[bool] = []
    step_state: list[np.ndarray] = []
    tick_t: list[float] = []
    tick_cmd: list[tuple[float, float]] = []
    tick_bump: list[bool] = []

    def sample() -> None:
        if sample_every and arena.step_count % sample_every == 0:
            pose_t.append(arena.time)
            pose_state.append(arena.state(wrap=False))

    while True:
        arena.control()
        c = learner.controller
        if c.cut:
            act_cut[-1] = True
        t = arena.time
        sample()
        if c.started is not None:
            act_t.append(t)
            act_name.append(c.started)
            act_cut.append(False)
            step_state.append(
                arena.state(wrap=False) if not pose_state or pose_t[-1] != t else pose_state[-1]
            )
            if progress is not None:
                progress(len(act_t) - 1)
            if len(act_t) == actions + 1:
                break
        tick_t.append(t)
        tick_cmd.append((learner.linear, learner.angular))
        tick_bump.append(c.manoeuvring)
        for k in range(scenario.arena.substeps):
            arena.step()
            if k < scenario.arena.substeps - 1:
                sample()

    names = arena.names
    poses = _pose_frame(pose_t, pose_state, names, scenario.view)
    steps = np.arange(len(act_t))
    actions_df = pd.DataFrame(
        {
            "t": np.asarray(act_t, dtype=float),
            "step": steps.astype(np.int64),
            "action": pd.array(act_name, dtype=object),
            "interrupted": np.asarray(act_cut, dtype=bool),
        }
    )
    states = np.stack(step_state)  # (steps, bodies, 3)
    states[:, :, 2] = canonical_yaw(states[:, :, 2])  # the yaw every log format gives back
    dist, ang = dist_ang(
        states[:, :1, 0], states[:, :1, 1], states[:, :1, 2], states[:, 1:, 0], states[:, 1:, 1]
    )
    k = n_bodies - 1
    behaviours = scenario.behaviours
    seen = np.ones(dist.size, dtype=bool)
    if scenario.view is not None:
        seen = scenario.view.sees(dist, ang).ravel()
    observations = pd.DataFrame(
        {
            "step": np.repeat(steps, k).astype(np.int64),
            "object": pd.array(
                np.tile(np.asarray(names[1:], dtype=object), len(steps)), dtype=object
            ),
            "dist": dist.ravel(),
            "ang": ang.ravel(),
            "action": pd.array(np.repeat(np.asarray(act_name, dtype=object), k), dtype=object),
            "behaviour": pd.array([behaviours[n] for n in names[1:]] * len(steps), dtype=object),
            "interrupted": np.repeat(np.asarray(act_cut, dtype=bool), k),
        }
    )
    positions = pd.DataFrame(
        {
            "step": observations["step"].to_numpy(),
            "object": observations["object"].to_numpy(),
            "x": states[:, 1:, 0].ravel(),
            "y": states[:, 1:, 1].ravel(),
            "t": np.repeat(np.asarray(act_t, dtype=float), k),
        }
    )
    if not seen.all():
        observations = observations[seen].reset_index(drop=True)
        positions = positions[seen].reset_index(drop=True)
    cmd = np.asarray(tick_cmd, dtype=float).reshape(-1, 2)
    run = SimRun(
        poses=poses,
        actions=actions_df,
        cmd_vel=pd.DataFrame({"t": np.asarray(tick_t), "linear": cmd[:, 0], "angular": cmd[:, 1]}),
        bumper=pd.DataFrame({"t": np.asarray(tick_t), "active": np.asarray(tick_bump, dtype=bool)}),
        observations=observations,
        metadata={
            **_metadata(scenario, seed, actions, pose_rate_hz, arena),
            **start_metadata(start),
        },
        touched=dict(arena.touched),
        learner_stats=_learner_stats(learner.controller),
        positions=positions,
    )
    if testgrid:
        from simgen.testgrid import cached_testgrid

        # the learner's physics around one box: the same in every arena size (the grid
        # spans +-0.8 m) and seen whole, so it is computed in the paper's arena
        paper_arena = dataclasses.replace(scenario.arena, size=ArenaParams().size)
        run.testgrid = cached_testgrid(scenario.robot, paper_arena, scenario.actions)
    return run


DEFAULT_START_TIME_NS = 1_704_067_200 * 1_000_000_000  # 2024-01-01T00:00:00Z
MAX_START_TIME_NS = 4_102_444_800 * 1_000_000_000  # 2100-01-01: stamps stay far inside int64


def start_metadata(start_time_ns: int) -> dict[str, Any]:
    """``start_time_ns`` and its ISO 8601 UTC form, for the run's metadata."""
    from datetime import UTC, datetime

    iso = (
        datetime.fromtimestamp(start_time_ns // 1_000_000_000, UTC)
        .isoformat()
        .replace("+00:00", "Z")
    )
    return {"start_time_ns": int(start_time_ns), "start_time": iso}


def _learner_stats(controller: Controller | ShadowController) -> dict[str, int]:
    chooser = getattr(controller, "choose", None)
    return {
        "rotations": getattr(controller, "rotations", 0),
        "unsafe_starts": chooser.unsafe_starts if isinstance(chooser, SafeChooser) else 0,
    }


def _pose_frame(
    times: list[float],
    states: list[np.ndarray],
    names: list[str],
    view: FieldOfView | None = None,
) -> pd.DataFrame:
    """The pose stream, body after body at each sample; with `view`, an object only at
    the samples where the learner (body 0) sees it."""
    if not states:
        return pd.DataFrame(
            {
                "t": pd.Series([], dtype=float),
                "object": pd.Series([], dtype=object),
                "x": pd.Series([], dtype=float),
                "y": pd.Series([], dtype=float),
                "yaw": pd.Series([], dtype=float),
            }
        )
    arr = np.stack(states)  # (samples, bodies, 3)
    arr[:, :, 2] = canonical_yaw(arr[:, :, 2])
    n, b = arr.shape[:2]
    frame = pd.DataFrame(
        {
            "t": np.repeat(np.asarray(times, dtype=float), b),
            "object": pd.array(np.tile(np.asarray(names, dtype=object), n), dtype=object),
            "x": arr[:, :, 0].ravel(),
            "y": arr[:, :, 1].ravel(),
            "yaw": arr[:, :, 2].ravel(),
        }
    )
    if view is None:
        return frame
    dist, ang = dist_ang(arr[:, :1, 0], arr[:, :1, 1], arr[:, :1, 2], arr[:, 1:, 0], arr[:, 1:, 1])
    keep = np.concatenate([np.ones((n, 1), dtype=bool), view.sees(dist, ang)], axis=1)
    return frame[keep.ravel()].reset_index(drop=True)


def _metadata(
    scenario: Scenario, seed: int, actions: int, pose_rate_hz: int | None, arena: Arena
) -> dict[str, Any]:
    objects = {o.name: o.to_dict() for o in scenario.objects}
    return {
        "generator": "simgen",
        "scenario": scenario.name,
        "scenario_spec": scenario.to_dict(),
        "seed": seed,
        "simgen_version": __version__,
        "arena": scenario.arena.to_dict(),
        **({"view": scenario.view.to_dict()} if scenario.view is not None else {}),
        "robot": scenario.robot.to_dict(),
        "behaviours": scenario.behaviours,
        "objects": objects,
        "actions": actions,
        "pose_rate_hz": pose_rate_hz,
        "frame": "world",
        "angles": "REP-103: yaw and ang counter-clockwise positive; ang in degrees (-180, 180]",
        "duration_s": arena.time,
    }
