"""Steps, interpolation at step boundaries, dist/ang conventions, cmd_vel discretisation."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from hypothesis import given, settings
from hypothesis import strategies as st

from ermtrace.geometry import wrap_degrees
from ermtrace.ingest.actions import actions_from_cmd_vel, mark_interrupted
from ermtrace.ingest.cmdvel import discretise
from ermtrace.ingest.mapping import LogMapping
from ermtrace.ingest.steps import observe, poses_at
from ermtrace.ingest.trace import Trace

NS = 1_000_000_000


def trace_of(
    poses: dict[str, list[tuple[float, float, float, float]]], action_times: list[float]
) -> Trace:
    rows = [(t, name, x, y, yaw) for name, samples in poses.items() for t, x, y, yaw in samples]
    p = pd.DataFrame(rows, columns=["t", "object", "x", "y", "yaw"])
    p["t_ns"] = np.round(p["t"] * NS).astype(np.int64)
    a = pd.DataFrame(
        {
            "t": action_times,
            "step": np.arange(len(action_times)),
            "action": ["straight"] * len(action_times),
            "interrupted": False,
        }
    )
    a["t_ns"] = np.round(a["t"] * NS).astype(np.int64)
    return Trace(poses=p, actions=a, expected_objects=list(poses))


def test_object_on_the_left_has_positive_ang() -> None:
    tr = trace_of(
        {
            "robot": [(0.0, 0.0, 0.0, 0.0)],
            "left": [(0.0, 0.0, 2.0, 0.0)],
            "behind": [(0.0, -1.0, 0.0, 0.0)],
        },
        [0.0],
    )
    obs = observe(tr, max_age=0.1).observations.set_index("object")
    assert obs.loc["left", "ang"] == 90.0 and obs.loc["left", "dist"] == 2.0
    assert obs.loc["behind", "ang"] == 180.0  # (-180, 180]: exactly behind is +180


def test_robot_heading_rotates_the_bearing() -> None:
    tr = trace_of({"robot": [(0.0, 1.0, 1.0, math.pi / 2)], "o": [(0.0, 2.0, 1.0, 0.0)]}, [0.0])
    assert math.isclose(observe(tr, 0.1).observations["ang"].iloc[0], -90.0)


def test_pose_is_interpolated_between_samples_and_yaw_on_the_circle() -> None:
    t = np.array([0, NS], dtype=np.int64)
    x, y, yaw = (
        np.array([0.0, 1.0]),
        np.array([2.0, 4.0]),
        np.array([math.radians(170), math.radians(-170)]),
    )
    ox, oy, oyaw, ok = poses_at(t, x, y, yaw, np.array([NS // 4, NS // 2]), max_age_ns=NS)
    assert ok.all()
    np.testing.assert_allclose(ox, [0.25, 0.5])
    np.testing.assert_allclose(oy, [2.5, 3.0])
    np.testing.assert_allclose(np.degrees(oyaw), [175.0, 180.0])


def test_sample_older_than_max_age_is_a_gap() -> None:
    t = np.array([0, 10 * NS], dtype=np.int64)
    v = np.zeros(2)
    _, _, _, ok = poses_at(
        t, v, v, v, np.array([NS // 10, 5 * NS, 10 * NS + NS // 20]), max_age_ns=NS // 5
    )
    assert ok.tolist() == [True, False, True]


def test_gap_of_the_robot_removes_the_step_for_everyone() -> None:
    tr = trace_of(
        {"robot": [(0.0, 0, 0, 0), (2.0, 0, 0, 0)], "a": [(t, 1, 0, 0) for t in (0.0, 1.0, 2.0)]},
        [0.0, 1.0, 2.0],
    )
    res = observe(tr, max_age=0.2)
    assert res.observations["step"].tolist() == [0, 2]
    assert res.gaps == 1 and res.examples == {"a": 0}
    assert any(w.startswith("robot: pose missing at 1 of 3 steps") for w in map(str, res.warnings))


@settings(max_examples=60)
@given(st.floats(-1e4, 1e4, allow_nan=False))
def test_wrap_degrees_range(a: float) -> None:
    w = float(wrap_degrees(np.array([a]))[0])
    assert -180.0 < w <= 180.0
    assert math.isclose(math.cos(math.radians(w)), math.cos(math.radians(a)), abs_tol=1e-9)


@settings(max_examples=80)
@given(st.floats(-5, 5, allow_nan=False), st.floats(0, 1, allow_nan=False))
def test_dead_band_discretisation(angular: float, band: float) -> None:
    got = discretise(np.array([angular]), band)[0]
    if angular > band:
        assert got == "left"
    elif angular < -band:
        assert got == "right"
    else:
        assert got == "straight"


def test_cmd_vel_change_mode_and_stops() -> None:
    twists = [
        (k * NS // 10, 0.2, w) for k, w in enumerate([0.5, 0.5, 0.01, -0.02, -0.4, -0.4, 0.0])
    ]
    twists.append((7 * NS // 10, 0.0, 0.0))  # stopped: no step
    twists.append((8 * NS // 10, 0.2, 0.3))
    a = actions_from_cmd_vel(twists, LogMapping(dead_band=0.05), [])
    assert a["action"].tolist() == ["left", "straight", "right", "straight", "left"]
    np.testing.assert_allclose(a["t"], [0.0, 0.2, 0.4, 0.6, 0.8])


def test_cmd_vel_step_period_splits_long_runs() -> None:
    twists = [(k * NS // 10, 0.2, 0.0) for k in range(25)]
    a = actions_from_cmd_vel(twists, LogMapping(step_period=1.0), [])
    np.testing.assert_allclose(a["t"], [0.0, 1.0, 2.0])


def test_bumper_marks_steps_it_is_active_in() -> None:
    acts = pd.DataFrame(
        {"t": [0.0, 1.0, 2.0], "step": [0, 1, 2], "action": ["left"] * 3, "interrupted": False}
    )
    acts["t_ns"] = (acts["t"] * NS).astype(np.int64)
    bumper = [(k * NS // 10, 10 <= k <= 12) for k in range(30)]
    assert mark_interrupted(acts, bumper)["interrupted"].tolist() == [False, True, False]


def test_disjoint_clocks_get_a_hint() -> None:
    tr = trace_of(
        {"robot": [(1000.0, 0, 0, 0), (1001.0, 0, 0, 0)], "a": [(1000.0, 1, 0, 0)]}, [0.0, 1.0]
    )
    res = observe(tr, max_age=0.2)
    assert res.observations.empty
    assert any("do not overlap" in w and "stamp = 'log'" in w for w in map(str, res.warnings))
