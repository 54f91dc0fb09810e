"""Scenario construction and TOML scenario files, with validation."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ermtrace.errors import InputError
from simgen.run import simulate
from simgen.scenarios import MOBILE_SPEED_FACTOR, builtin, from_counts, load_file

EXAMPLE = Path(__file__).resolve().parents[2] / "simgen" / "examples" / "mixed_speeds.toml"


@pytest.mark.parametrize(
    ("name", "boxes", "robots"),
    [("1B", 1, 0), ("2B", 2, 0), ("4B", 4, 0), ("4B4R", 4, 4), ("4B8R", 4, 8)],
)
def test_paper_scenarios(name: str, boxes: int, robots: int) -> None:
    s = builtin(name.lower())
    assert s.name == name
    assert sum(o.kind == "box" for o in s.objects) == boxes
    assert [o.speed for o in s.objects if o.kind == "robot"] == [MOBILE_SPEED_FACTOR] * robots
    assert set(s.behaviours.values()) <= {"static", "moving"}


def test_unknown_scenario() -> None:
    with pytest.raises(InputError, match="unknown scenario"):
        builtin("3B")


@settings(max_examples=25)
@given(st.integers(-5, 120), st.integers(-5, 120))
def test_counts_either_fit_or_are_refused(boxes: int, robots: int) -> None:
    try:
        s = from_counts(boxes, robots)
    except InputError as exc:
        assert boxes < 0 or robots < 0 or "do not fit" in exc.message
        return
    assert len(s.objects) == boxes + robots


def test_example_file_runs_with_its_behaviour_classes() -> None:
    s = load_file(EXAMPLE)
    assert s.name == "mixed-speeds"
    run = simulate(s, actions=10, seed=3, testgrid=False)
    classes = run.metadata["behaviours"]
    assert classes["fast1"] == "moving-fast" and classes["slow3"] == "moving-slow"
    assert classes["cylinder2"] == "static" and classes["ball1"] == "rolling"
    assert run.metadata["objects"]["fast2"]["speed"] == 4.0
    assert set(run.observations["object"]) == set(classes)


BAD_FILES = {
    "syntax": ("[[objects]\nkind = 'box'", "malformed TOML"),
    "unknown_key": ("colour = 'red'", "unknown key"),
    "kind": ("[[objects]]\nkind = 'piano'", "kind must be one of"),
    "count": ("[[objects]]\nkind = 'box'\ncount = -2", "count must be"),
    "count_type": ("[[objects]]\nkind = 'box'\ncount = 'many'", "count must be"),
    "speed": ("[[objects]]\nkind = 'robot'\nspeed = 0", "speed must be in"),
    "box_speed": ("[[objects]]\nkind = 'box'\nspeed = 2", "applies to kind"),
    "too_many": ("[[objects]]\nkind = 'box'\ncount = 150", "do not fit"),
    "name": ("[[objects]]\nkind = 'box'\nname = '../x'", "name must match"),
    "robot_param": ("[robot]\nspeed = -1", "must be in"),
    "robot_key": ("[robot]\nwheels = 3", "unknown key"),
    "objects_type": ("objects = 3", "array of tables"),
    "drive": ("[[objects]]\nkind = 'robot'\ndrive = 'chase'", "drive must be one of"),
    "box_drive": ("[[objects]]\nkind = 'box'\ndrive = 'shadow'", "applies to kind"),
    "foresight_type": ("learner_foresight = 'yes'", "true or false"),
    "action_type": ("actions = 'back'", "array of tables"),
    "action_name": ("[[actions]]\nname = 'Back up'", "name must match"),
    "action_paper": ("[[actions]]\nname = 'left'", "already one of the learner's actions"),
    "action_twice": ("[[actions]]\nname = 'back'\n[[actions]]\nname = 'back'", "already one"),
    "action_key": ("[[actions]]\nname = 'back'\nduration = 2", "unknown key"),
    "action_speed": ("[[actions]]\nname = 'dash'\nspeed = 30", "must be in"),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_malformed_scenario_files(case: str, tmp_path: Path) -> None:
    text, message = BAD_FILES[case]
    path = tmp_path / f"{case}.toml"
    path.write_text(text)
    with pytest.raises(InputError, match=message) as info:
        load_file(path)
    assert info.value.path == str(path)
    assert "\n" not in info.value.one_line()


def test_missing_scenario_file(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="not found"):
        load_file(tmp_path / "nope.toml")


def test_robot_table_takes_degrees(tmp_path: Path) -> None:
    import math

    path = tmp_path / "slow.toml"
    path.write_text("[robot]\nspeed = 0.08\nturn_rate = 20\n[[objects]]\nkind = 'box'\ncount = 2\n")
    s = load_file(path)
    assert s.robot.speed == 0.08 and math.isclose(s.robot.turn_rate, math.radians(20))
    run = simulate(s, actions=3, seed=0, testgrid=False)
    assert math.isclose(run.metadata["robot"]["turn_rate"], 20.0)
    assert run.metadata["scenario"] == "slow"


def test_drives_and_foresight_in_scenario_files(tmp_path: Path) -> None:
    path = tmp_path / "conflict.toml"
    path.write_text(
        "learner_foresight = false\n"
        "[[objects]]\nkind = 'box'\ncount = 2\n"
        "[[objects]]\nkind = 'robot'\ndrive = 'shadow'\ncount = 2\n"
        "[[objects]]\nkind = 'robot'\ndrive = 'foresight'\n"
    )
    s = load_file(path)
    assert s.learner_foresight is False
    assert {o.name: (o.drive, o.behaviour) for o in s.objects if o.kind == "robot"} == {
        "shadow1": ("shadow", "shadowing"),
        "shadow2": ("shadow", "shadowing"),
        "mobile1": ("foresight", "moving"),
    }
    run = simulate(s, actions=10, seed=1, testgrid=False)
    assert run.metadata["objects"]["shadow2"]["drive"] == "shadow"
    assert run.metadata["scenario_spec"]["learner_foresight"] is False
    assert run.learner_stats["rotations"] == 0  # without foresight it never turns on the spot
