"""The log's own actions (issue 22): a lab's planner labels used as they are, the
``[actions]`` renaming and merging, and named actions from cmd_vel bins.

The lab log is written here with rosbags' own writer (not simgen), under lab topic
names, with five planner actions as std_msgs/String and the planner's velocity
commands beside them; ``ermtrace analyze`` reads it with a mapping that names the
topics only.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ermtrace.errors import InputError
from ermtrace.ingest import load
from ermtrace.ingest.actionbins import ActionBins, bins_problems, parse_bins
from ermtrace.ingest.cmdvel import discretise
from ermtrace.ingest.mapping import build_mapping, mapping_from_dict
from ermtrace.learningsets import LearningSets

from ..cli import run
from .robotlogs import write_ros2_events
from .synth import NS, Msgs, observation, robot_pose

PLANNER = ("forward", "back", "turn_left", "turn_right", "stop")
MOTION = {
    "forward": (0.15, 0.0),
    "back": (-0.15, 0.0),
    "turn_left": (0.0, 0.6),
    "turn_right": (0.0, -0.6),
    "stop": (0.0, 0.0),
}
CRATES = {"crate_a": (1.0, 0.2), "crate_b": (-0.7, 0.9)}
TOPICS = (
    'robot_topic = "/vicon/turtlebot/pose"\n'
    'objects = ["/vicon/crate_*/pose"]\n'
    'action_topic = "/planner/action"\n'
)
BINS = (
    "[action_bins]\n"
    "turn_edges = [-0.3, 0.3]\n"
    'turn_names = ["turn_right", "", "turn_left"]\n'
    "speed_edges = [-0.05, 0.05]\n"
    'speed_names = ["back", "stop", "forward"]\n'
)


def planner_labels(n: int, seed: int = 3) -> list[str]:
    rng = np.random.default_rng(seed)
    labels = list(PLANNER) + [PLANNER[int(i)] for i in rng.integers(len(PLANNER), size=n - 5)]
    return [labels[int(i)] for i in rng.permutation(n)]


def write_lab_bag(path: Path, labels: list[str]) -> None:
    """ROS 2 bag: PoseStamped of the robot and two crates at 30 Hz, one planner label a
    second on /planner/action, and its motion as 10 Hz Twist on /cmd_vel."""
    m = Msgs(ros1=False)
    events: list[tuple[int, str, str, Any]] = []
    for k in range(len(labels) * 30 + 1):
        t = k * NS // 30
        events.append(
            (
                t,
                "/vicon/turtlebot/pose",
                "geometry_msgs/msg/PoseStamped",
                m.pose_stamped(t, *robot_pose(t / NS)),
            )
        )
        for name, (x, y) in CRATES.items():
            events.append(
                (
                    t,
                    f"/vicon/{name}/pose",
                    "geometry_msgs/msg/PoseStamped",
                    m.pose_stamped(t, x, y, 0.0),
                )
            )
    for s, label in enumerate(labels):
        events.append((s * NS, "/planner/action", "std_msgs/msg/String", m.string(label)))
        for k in range(10):
            lin, ang = MOTION[label]
            events.append(
                (s * NS + k * NS // 10, "/cmd_vel", "geometry_msgs/msg/Twist", m.twist(lin, ang))
            )
    write_ros2_events(path, m, events)


def expected(labels: list[str]) -> pd.DataFrame:
    rows = []
    for step, label in enumerate(labels):
        robot = robot_pose(float(step))
        for name in sorted(CRATES):
            rows.append(observation(step, name, robot, (*CRATES[name], 0.0), label))
    return pd.DataFrame(rows)


@pytest.fixture(scope="module")
def lab_bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[str]]:
    labels = planner_labels(40)
    path = tmp_path_factory.mktemp("lab") / "planner"
    write_lab_bag(path, labels)
    return path, labels


def observed(res: Any) -> pd.DataFrame:
    obs = res.observations.sort_values(["step", "object"], kind="stable", ignore_index=True)
    return obs[["step", "object", "dist", "ang", "action"]]


def test_five_planner_actions_are_analysed_as_they_are(lab_bag, tmp_path: Path) -> None:
    bag, labels = lab_bag
    (tmp_path / "lab.toml").write_text(TOPICS)
    res = load(bag, build_mapping(tmp_path / "lab.toml"))
    got = observed(res)
    want = expected(labels)[: len(got)]
    assert got["action"].tolist() == want["action"].tolist()
    np.testing.assert_allclose(got["dist"], want["dist"], atol=1e-9)
    out = tmp_path / "report"
    done = run("analyze", bag, "--map", tmp_path / "lab.toml", "-l", "nbc", "-o", out, "--quiet")
    assert done.returncode == 0, done.stderr
    report = json.loads((out / "report.json").read_text())
    # the paper's labels first when present (none here), then the others sorted
    assert report["log"]["action_set"] == sorted(PLANNER)
    assert report["slices"] and report["curves"]


def test_actions_table_renames_and_merges(lab_bag, tmp_path: Path) -> None:
    bag, labels = lab_bag
    (tmp_path / "lab.toml").write_text(
        TOPICS + '[actions]\nturn_left = "left"\nturn_right = "right"\nmove = ["forward", "back"]\n'
    )
    res = load(bag, build_mapping(tmp_path / "lab.toml"))
    merged = {"turn_left": "left", "turn_right": "right", "forward": "move", "back": "move"}
    got = observed(res)["action"].tolist()
    assert got == [merged.get(a, a) for a in expected(labels)["action"]][: len(got)]
    sets = LearningSets.from_observations(res.observations)
    assert sets.actions == ("left", "right", "move", "stop")  # the paper's first, in order


def test_a_label_mapped_to_two_actions_is_refused() -> None:
    with pytest.raises(InputError, match="two actions"):
        mapping_from_dict({"actions": {"go": "straight", "left": ["go"]}})


def test_cmd_vel_bins_give_the_planner_actions(lab_bag, tmp_path: Path) -> None:
    bag, labels = lab_bag
    (tmp_path / "bins.toml").write_text(
        TOPICS.replace('action_topic = "/planner/action"', 'cmd_vel_topic = "/cmd_vel"')
        + "step_period = 1.0\n"
        + BINS
    )
    res = load(bag, build_mapping(tmp_path / "bins.toml"))
    assert res.actions["action"].tolist() == labels
    got = observed(res)
    assert got["action"].tolist() == expected(labels)["action"].tolist()[: len(got)]


def test_bad_bins_are_one_error_with_every_problem(lab_bag, tmp_path: Path) -> None:
    bag, _ = lab_bag
    cmd = TOPICS.replace('action_topic = "/planner/action"', 'cmd_vel_topic = "/cmd_vel"')
    (tmp_path / "form.toml").write_text(
        cmd
        + '[action_bins]\nturn_edges = [0.3, -0.3]\nturn_names = ["r", ""]\n'
        + 'speed_edges = [0.0]\nspeed_names = ["back", "forward"]\nwidth = 2\n'
    )
    out = tmp_path / "out"
    done = run("analyze", bag, "--map", tmp_path / "form.toml", "-o", out, "--quiet")
    assert done.returncode == 2 and not out.exists()
    msg = done.stderr
    assert "form.toml" in msg and "3 problems" in msg, msg
    for part in ("ascending", "needs 3 names", "width"):
        assert part in msg, part
    # well-formed bins that do not fit the log: a bin no command falls in and a rename
    # of a name no bin gives, in the same one error
    (tmp_path / "log.toml").write_text(
        cmd
        + "step_period = 1.0\n"
        + BINS.replace("[-0.05, 0.05]", "[-0.05, 0.05, 1.0]").replace(
            '"forward"]', '"forward", "sprint"]'
        )
        + '[actions]\nspin = "left"\n'
    )
    done = run("analyze", bag, "--map", tmp_path / "log.toml", "-o", out, "--quiet")
    assert done.returncode == 2 and not out.exists()
    msg = done.stderr
    assert "planner" in msg and "2 problems" in msg, msg
    for part in ("'sprint'", "no command of the log falls in it", "'spin'"):
        assert part in msg, part


def test_bins_problems_is_a_list_for_other_checks_to_join() -> None:
    bins, form = parse_bins(
        {"turn_edges": [-0.3, 0.3], "turn_names": ["r", "", "l"], "speed_names": ["go"]}
    )
    assert form == [] and bins is not None
    twists = [(0, 0.1, 0.0), (1, 0.1, 0.5)]
    assert bins_problems(bins, twists) == [
        "[action_bins] turn bin 1 [-inf, -0.3] rad/s ('r'): no command of the log falls "
        "in it (of 2 commands)"
    ]
    assert bins_problems(bins, [*twists, (2, 0.0, -1.0)], {"l": "left"}) == []


@settings(max_examples=200)
@given(
    st.floats(-3, 3, allow_nan=False),
    st.floats(-3, 3, allow_nan=False),
    st.sampled_from([0.0, 0.05, 0.3]),
)
def test_default_bins_are_the_papers_dead_band_rule(lin: float, ang: float, band: float) -> None:
    """The default discretisation is the rule before bins existed: idle inside the dead
    band on both axes, else left / straight / right by the turn rate."""
    got = ActionBins.default(band).label(np.array([lin]), np.array([ang]))[0]
    moving = abs(lin) > band or abs(ang) > band
    assert got == (discretise(np.array([ang]), band)[0] if moving else "")


def test_edges_belong_to_the_bin_nearer_zero() -> None:
    bins = ActionBins((-0.5, 0.0, 0.0, 0.5), ("r2", "r1", "zero", "l1", "l2"))
    v = np.array([-0.6, -0.5, -0.1, 0.0, 0.1, 0.5, 0.6])
    assert bins.label(np.zeros(len(v)), v).tolist() == ["r2", "r1", "r1", "zero", "l1", "l1", "l2"]


def test_unsorted_and_miscounted_bins_are_listed_together() -> None:
    bins, problems = parse_bins(
        {"turn_edges": [1, math.inf], "speed_edges": [0.2, 0.1], "speed_names": ["a"]}
    )
    assert bins is None
    text = " | ".join(problems)
    assert "finite numbers" in text and "ascending" in text and "needs 3 names" in text
    assert "turn_edges is given without turn_names" in text
