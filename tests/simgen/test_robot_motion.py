"""The mobile robots' motion settings of scenario files (docs/simgen.md, "Mobile
robots' motion"): each changes the motion as stated, unset they change nothing."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pymunk
import pytest

from ermtrace.errors import InputError
from simgen.arena import Arena
from simgen.bodies import RobotParams
from simgen.controller import Controller, Phase
from simgen.run import PASSING_GROUP, build_arena, simulate
from simgen.scenarios import MOBILE_SPEED_FACTOR, ObjectSpec, builtin, load_file

DT = 1.0 / 30.0


def _file(tmp_path: Path, robot_lines: str, boxes: int = 0) -> Path:
    path = tmp_path / "world.toml"
    box = f"[[objects]]\nkind = 'box'\ncount = {boxes}\n" if boxes else ""
    path.write_text(box + "[[objects]]\nkind = 'robot'\ncount = 1\n" + robot_lines)
    return path


def test_unset_settings_give_the_scaled_learner() -> None:
    spec = builtin("4B4R").objects[-1]
    assert spec.motion == () and spec.collide_robots and spec.walls == "bumper"
    assert spec.params(RobotParams()) == RobotParams().scaled(MOBILE_SPEED_FACTOR)
    assert set(spec.to_dict()) == {"name", "kind", "behaviour", "speed", "drive"}


def test_settings_become_the_robots_parameters(tmp_path: Path) -> None:
    path = _file(
        tmp_path,
        "speed = 5\naction_duration = 0.25\nturn_rate = 200\nbackup_length = 0.1\n"
        "avoid_turn = 60\nbumper_half_angle = 45\ncollide_robots = false\nwalls = 'slide'\n",
    )
    spec = load_file(path).objects[0]
    p = spec.params(RobotParams())
    assert p.speed == pytest.approx(0.6) and p.action_duration == 0.25
    assert p.turn_rate == pytest.approx(math.radians(200))
    assert p.backup_speed * p.backup_duration == pytest.approx(0.1)
    assert p.avoid_turn_rate * p.avoid_turn_duration == pytest.approx(math.radians(60))
    assert p.bumper_half_angle == pytest.approx(math.radians(45))
    meta = spec.to_dict()
    assert meta["motion"]["action_duration"] == 0.25 and meta["walls"] == "slide"
    assert meta["collide_robots"] is False
    arena = build_arena(load_file(path), seed=0)
    robot = arena.agents[1]
    assert robot.shape.filter.group == PASSING_GROUP and not robot.wall_bumper
    assert robot.controller.action_ticks == round(0.25 / DT)


def _yaw_rates(tmp_path: Path, lines: str) -> np.ndarray:
    """The mobile robot's yaw rate (°/s) between consecutive 30 Hz pose samples."""
    run = simulate(load_file(_file(tmp_path, lines)), actions=30, seed=3, testgrid=False)
    g = run.poses[run.poses["object"] == "mobile1"]
    dyaw = np.angle(np.exp(1j * np.diff(g["yaw"].to_numpy())))
    return np.degrees(dyaw) * 30.0


def test_action_duration_changes_how_often_the_robot_changes_course(tmp_path: Path) -> None:
    def changes(lines: str) -> int:
        classes = np.round(_yaw_rates(tmp_path, lines) / 20.0)
        return int(np.count_nonzero(np.diff(classes)))

    assert changes("action_duration = 0.2\n") > 2 * changes("")


def test_turn_rate_sets_the_turning_of_the_actions(tmp_path: Path) -> None:
    default = np.abs(_yaw_rates(tmp_path, ""))
    slow = np.abs(_yaw_rates(tmp_path, "turn_rate = 20\n"))
    # the speed factor (12 by default) times the learner's 36 °/s; the avoidance turn
    # is 90 °/s in both
    fast = 36.0 * MOBILE_SPEED_FACTOR
    assert np.mean(np.isclose(default, fast, atol=3.0)) > 0.2
    assert not np.isclose(slow, fast, atol=3.0).any()
    assert np.mean(np.isclose(slow, 20.0, atol=2.0)) > 0.2


@pytest.mark.parametrize(("length", "turn"), [(None, None), (0.02, 90.0), (0.3, 10.0)])
def test_bumper_manoeuvre_length_and_turn(length: float | None, turn: float | None) -> None:
    motion = tuple(
        (k, v) for k, v in (("backup_length", length), ("avoid_turn", turn)) if v is not None
    )
    params = ObjectSpec("m1", "robot", "moving", 3.0, motion=motion).params(RobotParams())
    c = Controller(params, DT, lambda: "straight")
    c.tick(False)
    c.tick(True)  # the bumper cuts the action
    backed = turned = 0.0
    while c.phase is not Phase.ACTION:
        linear, angular = c.command()
        backed += -linear * DT
        turned += angular * DT
        c.tick(False)
    assert backed == pytest.approx(0.18 if length is None else length, abs=params.backup_speed * DT)
    assert math.degrees(turned) == pytest.approx(30.0 if turn is None else turn, abs=3.1)


def test_walls_slide_keeps_the_action_against_a_wall() -> None:
    def phases(wall_bumper: bool) -> set[Phase]:
        arena = Arena()
        params = RobotParams().scaled(3.0)
        agent = arena.add_robot(
            "m", params, (0.8, 0.0), 0.0, Controller(params, DT, lambda: "straight")
        )
        agent.wall_bumper = wall_bumper
        seen = set()
        for _ in range(60):
            arena.tick()
            seen.add(agent.controller.phase)
        return seen

    assert Phase.BACKUP in phases(True)
    assert phases(False) == {Phase.ACTION}


def test_collide_robots_false_lets_robots_pass_through_each_other() -> None:
    def crossed(passing: bool) -> tuple[bool, bool]:
        arena = Arena()
        params = RobotParams().scaled(3.0)
        a = arena.add_robot(
            "a", params, (-0.3, 0.0), 0.0, Controller(params, DT, lambda: "straight")
        )
        b = arena.add_robot(
            "b", params, (0.3, 0.0), math.pi, Controller(params, DT, lambda: "straight")
        )
        bumped = False
        for agent in (a, b):
            if passing:
                agent.shape.filter = pymunk.ShapeFilter(group=PASSING_GROUP)
        for _ in range(45):
            arena.tick()
            bumped |= a.controller.phase is Phase.BACKUP
        return a.body.position.x > 0.2, bumped

    assert crossed(True) == (True, False)
    assert crossed(False) == (False, True)


BAD = {
    "duration_zero": ("action_duration = 0\n", "action_duration (s) must be in"),
    "turn_type": ("turn_rate = 'fast'\n", "turn_rate (°/s) must be a number"),
    "backup_long": ("backup_length = 2\n", "backup_length (m) must be in"),
    "avoid_negative": ("avoid_turn = -5\n", "avoid_turn (°) must be in"),
    "collide_type": ("collide_robots = 'no'\n", "collide_robots must be true or false"),
    "walls": ("walls = 'bounce'\n", "walls must be one of bumper, slide"),
    "shadow": ("drive = 'shadow'\nwalls = 'slide'\n", "walls applies to kind"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_settings_give_one_clear_error(case: str, tmp_path: Path) -> None:
    text, message = BAD[case]
    path = _file(tmp_path, text)
    with pytest.raises(InputError, match=re.escape(message)) as info:
        load_file(path)
    assert info.value.path == str(path)
    assert "\n" not in info.value.one_line()


def test_box_with_a_motion_setting_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "box.toml"
    path.write_text("[[objects]]\nkind = 'box'\naction_duration = 0.5\n")
    with pytest.raises(InputError, match="action_duration applies to kind"):
        load_file(path)
