"""Physics invariants over long runs: containment, boxes at rest unless touched,
mobile robots faster than the learner, the bumper manoeuvre happens and is flagged."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from simgen.arena import Arena
from simgen.bodies import GRAVITY, OBJECT_PARAMS, RobotParams
from simgen.run import SimRun, build_arena
from simgen.scenarios import MOBILE_SPEED_FACTOR, builtin


def _half_extent(name: str, run: SimRun) -> float:
    if name == "robot" or run.metadata["objects"][name]["kind"] == "robot":
        return run.metadata["robot"]["radius"]
    return OBJECT_PARAMS[run.metadata["objects"][name]["kind"]].size / 2


def test_nothing_leaves_the_arena(long_run: SimRun) -> None:
    half = long_run.metadata["arena"]["size"] / 2
    # contacts are found after a physics step, so a body may overlap a wall by about
    # one step of its motion before the solver pushes it back
    factor = max(o.get("speed", 1.0) for o in long_run.metadata["objects"].values())
    fastest = long_run.metadata["robot"]["speed"] * factor
    slop = 2 * fastest / long_run.metadata["arena"]["physics_hz"] + 0.001
    p = long_run.poses
    for name, g in p.groupby("object"):
        limit = half - _half_extent(str(name), long_run) + slop
        assert g["x"].abs().max() <= limit, name
        assert g["y"].abs().max() <= limit, name
    assert np.isfinite(p[["x", "y", "yaw"]].to_numpy()).all()


def test_untouched_boxes_do_not_move_and_touched_ones_only_after_contact(long_run: SimRun) -> None:
    p = long_run.poses
    boxes = [n for n, b in long_run.metadata["behaviours"].items() if b == "static"]
    for name in boxes:
        g = p[p["object"] == name]
        first = long_run.touched.get(name, np.inf)
        before = g[g["t"] <= first]
        assert (before[["x", "y", "yaw"]].nunique() == 1).all(), name
    assert long_run.touched, "a crowded 300-action run should push some box"


def _box_contacts(arena: Arena, name: str) -> bool:
    body = arena.bodies[arena.names.index(name)]
    found: list[bool] = []
    body.each_arbiter(lambda arb: found.append(bool(arb.contact_point_set.points)))
    return any(found)


def test_boxes_stop_when_no_longer_pushed() -> None:
    """Step a crowded arena by hand: a box moves only while touched or just after."""
    scenario = builtin("4B8R")
    arena = build_arena(scenario, seed=4)
    boxes = [o.name for o in scenario.objects if o.kind == "box"]
    last_contact = dict.fromkeys(boxes, -np.inf)
    prev = {b: arena.bodies[arena.names.index(b)].position for b in boxes}
    moved_after_contact = 0
    # A robot at v hitting a box leaves it at most 2 m_r / (m_r + m_b) v (an elastic
    # hit); floor friction stops it from there in that speed / (mu g), plus a tick.
    box, robot = OBJECT_PARAMS["box"], RobotParams()
    hit = 2 * robot.mass / (robot.mass + box.mass) * robot.speed * MOBILE_SPEED_FACTOR
    stops_within = hit / (box.floor_friction * GRAVITY) + 1 / scenario.arena.control_hz
    for _ in range(60 * 30):  # 60 s
        arena.control()
        for _ in range(scenario.arena.substeps):
            arena.step()
            for b in boxes:
                if _box_contacts(arena, b):
                    last_contact[b] = arena.time
        for b in boxes:
            pos = arena.bodies[arena.names.index(b)].position
            if (pos - prev[b]).length > 1e-9:
                # floor friction stops a pushed box within a fraction of a second
                assert arena.time - last_contact[b] <= stops_within, (
                    b,
                    arena.time,
                    last_contact[b],
                )
                moved_after_contact += 1
            prev[b] = pos
    assert moved_after_contact > 0


def test_mobile_robots_are_substantially_faster(long_run: SimRun) -> None:
    p = long_run.poses.sort_values(["object", "t"], kind="stable")
    speeds = {}
    for name, g in p.groupby("object"):
        step = np.hypot(np.diff(g["x"].to_numpy()), np.diff(g["y"].to_numpy()))
        speeds[str(name)] = step.sum() / (g["t"].iloc[-1] - g["t"].iloc[0])
    learner = speeds["robot"]
    mobiles = [speeds[n] for n, b in long_run.metadata["behaviours"].items() if b == "moving"]
    assert len(mobiles) == 8
    assert min(mobiles) > MOBILE_SPEED_FACTOR / 2 * learner  # 12x: about 9.7x measured
    boxes = [speeds[n] for n, b in long_run.metadata["behaviours"].items() if b == "static"]
    # boxes move only when pushed, so at a small share of the pushers' speed
    assert max(boxes) < 0.02 * min(mobiles)


def test_bumper_manoeuvre_happens_and_is_flagged(long_run: SimRun) -> None:
    a = long_run.actions
    robot = long_run.metadata["robot"]
    assert a["interrupted"].sum() >= 5
    assert not a["interrupted"].all()
    c = long_run.cmd_vel.merge(long_run.bumper, on="t")
    starts = a["t"].to_numpy()
    step_of = np.searchsorted(starts, c["t"].to_numpy(), side="right") - 1
    c["step"] = step_of
    per_step = c[c["step"] < len(a) - 1].groupby("step")
    backed = per_step["linear"].min() < 0
    active = per_step["active"].any()
    flagged = a.set_index("step")["interrupted"].reindex(backed.index)
    # interrupted <=> the step contains the backing-up manoeuvre and the bumper topic says so
    pd.testing.assert_series_equal(backed, flagged, check_names=False)
    pd.testing.assert_series_equal(active, flagged, check_names=False)
    # uninterrupted actions last exactly the fixed duration, plus whole turns on the spot
    # when the learner then found no safe action (simgen.foresight, at most 12);
    # interrupted ones include the manoeuvre
    durations = np.diff(starts)
    ok = ~a["interrupted"].to_numpy()[:-1]
    turns = (durations[ok] - robot["action_duration"]) / robot["avoid_turn_duration"]
    assert np.allclose(turns, np.round(turns)) and turns.min() > -1e-9 and turns.max() <= 12 + 1e-9
    assert (np.round(turns) == 0).mean() > 0.5
    manoeuvre = robot["backup_duration"] + robot["avoid_turn_duration"]
    assert np.all(durations[~ok] >= manoeuvre - 1e-9)
    assert np.all(durations[~ok] <= robot["action_duration"] + manoeuvre * 13 + 1e-9)


def test_interrupted_flag_reaches_the_observations(long_run: SimRun) -> None:
    obs = long_run.observations
    flags = obs.groupby("step")["interrupted"].agg(["min", "max"])
    assert (flags["min"] == flags["max"]).all()
    expected = long_run.actions.set_index("step")["interrupted"]
    assert (flags["max"] == expected).all()


def test_pose_stream_is_regular_and_contains_every_action_start(long_run: SimRun) -> None:
    t = np.unique(long_run.poses["t"].to_numpy())
    assert np.allclose(np.diff(t), 1 / 30)
    assert np.isin(long_run.actions["t"].to_numpy(), t).all()
    assert long_run.poses.groupby("t").size().eq(13).all()


@pytest.mark.parametrize("rate", [10, 60, 120])
def test_other_pose_rates(rate: int) -> None:
    from simgen.run import simulate

    run = simulate(builtin("1B"), actions=5, seed=2, pose_rate_hz=rate, testgrid=False)
    t = np.unique(run.poses["t"].to_numpy())
    assert np.allclose(np.diff(t), 1 / rate)
    base = simulate(builtin("1B"), actions=5, seed=2, pose_rate_hz=30, testgrid=False)
    pd.testing.assert_frame_equal(
        run.observations, base.observations
    )  # logging never changes physics
