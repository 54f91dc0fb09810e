"""A learner whose action set a scenario file extends (issue 22): `back` and `stop`
besides the paper's three, each with its own motion, with ground truth in the dense
test set; the paper's scenarios unchanged."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ermtrace.learningsets import LearningSets
from simgen import testgrid as grid
from simgen.controller import ACTIONS
from simgen.run import simulate
from simgen.scenarios import builtin, load_file

FIVE = Path(__file__).resolve().parents[2] / "simgen" / "examples" / "five_actions.toml"


def test_scenario_file_adds_actions_with_their_motion() -> None:
    sc = load_file(FIVE)
    assert sc.action_names == (*ACTIONS, "back", "stop")
    assert [a["name"] for a in sc.to_dict()["actions"]] == ["back", "stop"]
    run = simulate(sc, actions=40, seed=2, testgrid=False)
    assert set(run.observations["action"]) == set(sc.action_names)
    # each action's command is its own motion: back drives backwards, stop stands still
    cmd = run.cmd_vel.set_index("t")
    starts = run.actions[~run.actions["interrupted"]]
    for name, (lin, ang) in {
        "back": (-0.12, 0.0),
        "stop": (0.0, 0.0),
        "straight": (0.12, 0.0),
    }.items():
        t = starts.loc[starts["action"] == name, "t"].iloc[0]
        assert tuple(cmd.loc[t, ["linear", "angular"]]) == (lin, ang), name
    sets = LearningSets.from_observations(run.observations)
    assert sets.actions == sc.action_names  # the paper's three first, then back, stop


def test_the_paper_scenarios_keep_their_metadata() -> None:
    sc = builtin("2B")
    assert sc.action_names == ACTIONS and "actions" not in sc.to_dict()


def test_dense_test_set_labels_every_extra_action() -> None:
    sc = load_file(FIVE)
    small = grid.testgrid(sc.robot, sc.arena, n=2, extra=sc.actions)
    paper = grid.testgrid(sc.robot, sc.arena, n=2)
    assert len(small) == 2 * 2 * 12 * 5 and len(paper) == 2 * 2 * 12 * 3
    kept = small[small["action"].isin(ACTIONS)].reset_index(drop=True)
    pd.testing.assert_frame_equal(kept, paper)  # the paper's rows are the same rows
    stop = small[small["action"] == "stop"]
    assert (stop["label"] == "+").all()  # standing still never brings the box nearer
    back = small[small["action"] == "back"]
    ahead = np.abs(back["ang"]) < 60  # the box in front: backing away grows the distance
    assert (back.loc[ahead, "label"] == "+").all()
    assert (back.loc[np.abs(back["ang"]) > 120, "label"] == "-").all()


@pytest.mark.slow
def test_a_sweep_scores_five_actions_against_their_ground_truth() -> None:
    import ermtrace

    result = ermtrace.sweep(
        scenario_file=FIVE, repetitions=1, actions=20, cache=False, learner="nbc", u=10
    )
    report = result.report
    assert report["parameters"]["action_set"] == [*ACTIONS, "back", "stop"]
    assert "6000 examples" in report["evaluation"]["description"]
    scored = [c["ca_mean"] for c in report["curves"] if c["ca_mean"] is not None]
    assert scored and all(0.0 <= m <= 1.0 for m in scored)
