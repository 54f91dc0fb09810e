"""The dense test set: 3600 examples, both classes, the paper's three-rule accuracy."""

from __future__ import annotations

import numpy as np
import pandas as pd

from ermtrace.relation import MOTION_EDGE
from simgen.arena import ArenaParams
from simgen.bodies import RobotParams
from simgen.observe import three_rule_model
from simgen.testgrid import execute, grid_points

DOCUMENTED_ACCURACY = 0.9200  # docs/simgen.md
TOLERANCE = 0.015


def test_grid_shape_and_classes(grid: pd.DataFrame) -> None:
    assert len(grid) == 3600
    assert list(grid.columns) == [
        "x", "y", "heading", "action", "dist", "ang", "label", "dist_next", "ang_next", "box_shift",
    ]  # fmt: skip
    assert set(grid["label"]) == {"+", "-"}
    assert grid.groupby(["x", "y"]).ngroups == 100
    assert sorted(grid["heading"].unique()) == list(range(0, 360, 30))
    assert grid["action"].value_counts().eq(1200).all()
    assert ((grid["ang"] > -180) & (grid["ang"] <= 180)).all()
    assert np.allclose(np.sort(grid["x"].unique()), grid_points())


def test_three_rule_model_accuracy_is_calibrated(grid: pd.DataFrame) -> None:
    pred = three_rule_model(grid["ang"].to_numpy())
    accuracy = float(np.mean(pred == grid["label"].to_numpy()))
    assert abs(accuracy - DOCUMENTED_ACCURACY) <= TOLERANCE, accuracy


def test_errors_follow_the_papers_pattern(grid: pd.DataFrame) -> None:
    """Mirrored under REP-103: ang in (-90,-70) with left, (70,90) with right -> "+"."""
    pred = three_rule_model(grid["ang"].to_numpy())
    err = grid[pred != grid["label"].to_numpy()]
    a, act = err["ang"], err["action"]
    type1 = ((a > -90) & (a < -70) & (act == "left")) | ((a > 70) & (a < 90) & (act == "right"))
    type2 = ((a > -100) & (a < -90) & (act == "right")) | ((a > 90) & (a < 100) & (act == "left"))
    assert (err.loc[type1, "label"] == "+").all() and (err.loc[type2, "label"] == "-").all()
    assert 0.40 <= type1.mean() <= 0.62  # paper: 51 %
    assert 0.12 <= type2.mean() <= 0.26  # paper: 19 %
    in_band = ((a.abs() > 70) & (a.abs() < 100)).mean()
    assert in_band >= 0.75  # paper: all; here the rest come from the start cells next to the box
    # the rest lie just outside the band, or start at one of the four cells next to the box
    outside = err[~((a.abs() > 70) & (a.abs() < 100))]
    near_band = (outside["ang"].abs() > 60) & (outside["ang"].abs() < 110)
    assert (near_band | (outside["dist"] < 0.3)).all()


def test_grid_is_mirror_symmetric(grid: pd.DataFrame) -> None:
    """Reflecting y and the heading swaps left and right and negates ang: same labels."""
    g = grid.assign(
        key_h=grid["heading"].round(6), key_x=grid["x"].round(6), key_y=grid["y"].round(6)
    )
    mirror = grid.assign(
        key_x=grid["x"].round(6),
        key_y=(-grid["y"]).round(6),
        key_h=((360 - grid["heading"]) % 360).round(6),
        action=grid["action"].map({"left": "right", "right": "left", "straight": "straight"}),
    )
    m = g.merge(mirror, on=["key_x", "key_y", "key_h", "action"], suffixes=("", "_m"))
    assert len(m) == 3600
    same = np.isclose(m["ang"], -m["ang_m"], atol=1e-9) | np.isclose(m["ang"].abs(), 180)
    assert same.all()
    assert (m["label"] == m["label_m"]).mean() > 0.97  # physics contact noise may flip a few


def test_execute_a_straight_move_towards_the_box() -> None:
    d0, a0, d1, a1, shift = execute(RobotParams(), ArenaParams(), -0.5, 0.0, 0.0, "straight")
    assert np.isclose(d0, 0.5) and np.isclose(a0, 0.0)
    assert np.isclose(d0 - d1, RobotParams().speed * RobotParams().action_duration, atol=1e-3)
    assert abs(a1) < 1e-6 and shift < 1e-9  # still dead ahead, the box not touched


def test_the_other_relations_measurements(grid: pd.DataFrame) -> None:
    # the paper's label is the sign of dist_next - dist; the box moves only when pushed
    plus = grid["dist_next"].to_numpy() >= grid["dist"].to_numpy()
    assert (np.where(plus, "+", "-") == grid["label"].to_numpy()).all()
    assert ((grid["ang_next"] > -180) & (grid["ang_next"] <= 180)).all()
    assert (grid["box_shift"] >= 0).all()
    pushed = grid["box_shift"] > 0.001
    assert 0 < pushed.sum() < 0.05 * len(grid)
    assert (grid.loc[pushed, "dist"] < 0.5).all()  # only from starts next to the box
    assert grid["box_shift"].max() < MOTION_EDGE  # the bumper backs off: never "moved"
    # a turn on the spot moves the bearing by the turn: left (counter-clockwise) lowers ang
    far = grid["dist"] > 0.5
    left = grid[far & (grid["action"] == "left") & (grid["ang"].abs() < 120)]
    assert (left["ang_next"] < left["ang"]).mean() > 0.95
