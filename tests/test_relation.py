"""Relations (ermtrace/relation.py): the built-ins' classes, the derived columns, every
problem in one error, the paper's relation unchanged, and a custom relation from a
``[relation]`` table analysed end to end on a lab log."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ermtrace.config import AnalysisConfig
from ermtrace.errors import InputError
from ermtrace.learningsets import LearningSets
from ermtrace.relation import (
    ANG,
    DIST,
    MOTION,
    Discretisation,
    Relation,
    as_relation,
    check_relation,
    examples,
    grid_test_set,
    relation_from_table,
    relation_problems,
)

from .cli import run
from .ingest.lablogs import LABELS, write_odom_ros1_bag
from .ingest.synth import Synth

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_logs" / "4b4r-cdr.mcap"


def obs(rows: list[tuple[int, str, float, float, str]]) -> pd.DataFrame:
    return pd.DataFrame(rows, columns=["step", "object", "dist", "ang", "action"])


def test_sign_and_bins() -> None:
    sign = Discretisation()
    assert list(sign.apply(np.array([-1e-12, 0.0, 2.0]))) == ["-", "+", "+"]  # 0 is "+"
    three = Discretisation((-0.1, 0.1), ("closer", "same", "farther"))
    assert list(three.apply(np.array([-0.2, -0.1, 0.05, 0.1, 3.0]))) == [
        "closer", "same", "same", "farther", "farther",
    ]  # fmt: skip
    assert three.classes == ("closer", "farther", "same")  # sorted: the engine's codes


def test_ang_is_towards_or_away_from_straight_ahead() -> None:
    table = obs(
        [
            (0, "a", 1.0, 30.0, "left"), (1, "a", 1.0, 20.0, "left"), (2, "a", 1.0, -25.0, "left"),
            (3, "a", 1.0, 170.0, "left"), (4, "a", 1.0, -175.0, "left"),
        ]
    )  # fmt: skip
    ex = examples(ANG, table)
    # 30 -> 20 towards the front; 20 -> -25 away; -25 -> 170 away; 170 -> -175 (past the
    # back, |ang| 170 -> 175) away; a signed change would call the last one +15 or -345
    assert ex["label"].tolist() == ["-", "+", "+", "+"]
    signed = examples(Relation("s", ("ang",), "ang"), table)
    # wrapped: -25 -> 170 is -165, 170 -> -175 is +15
    assert signed["label"].tolist() == ["-", "-", "-", "+"]


def test_derived_columns_and_motion() -> None:
    table = obs([(s, "k", 1.0 + 0.1 * s, 10.0 * s, "straight") for s in range(4)])
    table.loc[len(table)] = (5, "k", 2.0, 0.0, "left")  # a gap at step 4
    positions = pd.DataFrame(
        {
            "step": [0, 1, 2, 3, 5],
            "object": "k",
            "x": [0.0, 0.0, 0.3, 0.3, 0.3],
            "y": [0.0, 0.0, 0.4, 0.4, 0.4],
            "t": [0.0, 1.0, 3.0, 4.0, 6.0],
        }
    )
    rel = Relation("r", ("ddist", "dang", "speed"), "position", MOTION.discretisation)
    ex = examples(rel, table, positions)
    # step 0 has no previous step, step 3 no next one (the gap), so steps 1 and 2 remain
    assert ex["step"].tolist() == [1, 2]
    np.testing.assert_allclose(ex["ddist"], [0.1, 0.1])
    np.testing.assert_allclose(ex["dang"], [10.0, 10.0])
    np.testing.assert_allclose(ex["speed"], [0.0, 0.25])  # 0.5 m in 2 s
    assert ex["label"].tolist() == ["moved", "still"]


def test_every_problem_in_one_message() -> None:
    rel = relation_from_table(
        {
            "name": "bad",
            "features": ["dist", "heading"],
            "target": "dist",
            "bins": [100.0, 100.0, 50.0],
            "labels": ["a", "b", "c", "d"],
        }
    )
    problems = relation_problems(rel, obs([(0, "a", 1.0, 0.0, "left"), (1, "a", 1.1, 0.0, "left")]))
    text = " | ".join(problems)
    assert "unknown feature column 'heading'" in text
    assert "given twice" in text and "not sorted" in text
    assert "single class" in text
    with pytest.raises(InputError) as info:
        check_relation(rel, obs([(0, "a", 1.0, 0.0, "left"), (1, "a", 1.1, 0.0, "left")]),
                       more=["an action bin no command falls in"])  # fmt: skip
    message = info.value.message
    assert message.count("; (") == len(problems) and "no command falls in" in message
    # keys of the wrong type are listed together when the table is read
    with pytest.raises(InputError) as info:
        relation_from_table({"features": "dist", "target": 3, "colour": "red"})
    assert all(k in info.value.message for k in ("features", "target", "colour"))


def test_positions_are_needed_for_motion() -> None:
    table = obs([(0, "a", 1.0, 0.0, "left"), (1, "a", 1.1, 0.0, "left")])
    assert any("poses" in p for p in relation_problems(MOTION, table))


def test_the_general_path_builds_the_papers_sets_like_the_fast_one() -> None:
    from ermtrace.pipeline import load

    observations = load(SAMPLE).observations
    fast = LearningSets.from_observations(observations)
    assert Relation("dist", ("dist", "ang"), "dist").is_paper  # equal to DIST: the fast path
    copy = Relation("copy", ("dist", "ang"), "dist")  # another name: the general path
    general = LearningSets.from_observations(observations, relation=copy)
    assert fast.ids == general.ids and fast.classes == general.classes
    assert fast.schema == general.schema
    for a, b in zip(fast.sets, general.sets, strict=True):
        assert (a.y == b.y).all() and (a.steps == b.steps).all()
        pd.testing.assert_frame_equal(a.X, b.X)
        assert a.behaviour == b.behaviour


def test_grid_test_set() -> None:
    grid = pd.DataFrame(
        {
            "dist": [1.0, 1.0], "ang": [30.0, -30.0], "action": ["left", "left"],
            "label": ["+", "+"], "dist_next": [1.0, 1.0], "ang_next": [20.0, -40.0],
            "box_shift": [0.0, 0.02],
        }
    )  # fmt: skip
    assert grid_test_set(ANG, grid)["label"].tolist() == ["-", "+"]
    assert grid_test_set(MOTION, grid)["label"].tolist() == ["still", "moved"]
    assert grid_test_set(Relation("d", ("ddist",), "dist"), grid) is None  # no such column


def test_config_reports_and_keys_the_relation_only_when_not_the_papers() -> None:
    paper, ang = AnalysisConfig(), AnalysisConfig(relation="ang")
    assert paper.relation is DIST and ang.relation is ANG
    assert "relation" not in paper.report_parameters() and "relation" not in paper.task_parameters()
    assert ang.report_parameters()["relation"]["name"] == "ang"
    assert ang.task_parameters()["relation"]["target"] == "abs_ang"
    assert as_relation("motion") is MOTION
    with pytest.raises(InputError, match="neither a built-in"):
        AnalysisConfig(relation="no-such-relation")


def lab_bag(tmp_path: Path) -> tuple[Path, Path]:
    """A lab's ROS 1 bag (its own action names) and its mapping with a [relation]."""
    bag = tmp_path / "lab.bag"
    write_odom_ros1_bag(Synth(seed=4, seconds=40), bag, bumps=())
    actions = "\n".join(f'{lab} = "{ours}"' for ours, lab in LABELS.items())
    mapping = tmp_path / "lab.toml"
    mapping.write_text(
        'robot_topic = "/vicon/turtlebot/turtlebot"\nobjects = ["/vicon/*/*"]\n'
        'action_topic = "/planner/decision"\n'
        f"[actions]\n{actions}\n"
        "[relation]\n"
        'name = "approach"\n'
        'features = ["dist", "ddist", "speed"]\n'
        'target = "dist"\n'
        "bins = [-0.02, 0.02]\n"
        'labels = ["closer", "same", "farther"]\n'
    )
    return bag, mapping


def test_a_custom_relation_from_the_mapping_end_to_end(tmp_path: Path) -> None:
    bag, mapping = lab_bag(tmp_path)
    out = tmp_path / "report"
    done = run("analyze", bag, "--map", mapping, "-l", "nbc", "-o", out, "--quiet")
    assert done.returncode == 0, done.stderr
    report = json.loads((out / "report.json").read_text())
    assert report["schema_version"] == 2
    rel = report["relation"]
    assert rel["name"] == "approach" and rel["features"] == ["dist", "ddist", "speed"]
    assert rel["discretisation"] == {
        "kind": "bins", "edges": [-0.02, 0.02], "labels": ["closer", "same", "farther"],
    }  # fmt: skip
    assert report["parameters"]["relation"] == rel
    assert report["evaluation"]["source"] == "prequential"  # a lab log ships no test set
    assert report["curves"]
    slices = report["slices"]
    assert slices and all(s["groups"] for s in slices)
    html = (out / "report.html").read_text()
    assert "approach: (dist, ddist, speed, action)" in html
    from ermtrace.report.schema import errors

    assert errors(report) == []


def test_a_bad_relation_is_one_error_and_nothing_written(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(
        '[relation]\nname = "bad"\nfeatures = ["dist", "heading"]\ntarget = "dist"\n'
        'bins = [100.0, 100.0]\nlabels = ["a", "b", "c"]\n'
    )
    out = tmp_path / "report"
    done = run("analyze", SAMPLE, "-l", "nbc", "--relation", bad, "-o", out, "--quiet")
    assert done.returncode == 2
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, done.stderr
    assert "(3 problems)" in lines[0] and "heading" in lines[0] and "single class" in lines[0]
    assert not out.exists()


def test_sweep_scores_ang_on_the_dense_grid(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    args = ("sweep", "--scenario", "2B", "--repetitions", "1", "--actions", "10", "-l", "nbc")
    done = run(*args, "--relation", "ang", "--no-cache", "-o", out, "--quiet")
    assert done.returncode == 0, done.stderr
    report = json.loads((out / "report.json").read_text())
    assert report["relation"]["name"] == "ang" and report["parameters"]["relation"]["name"] == "ang"
    assert report["evaluation"]["source"] == "shipped"
    assert "labelled by relation 'ang'" in report["evaluation"]["description"]
    assert report["curves"]
    # the same starts, another label: ang's test set is not dist's
    from simgen.scenarios import builtin
    from simgen.testgrid import cached_testgrid

    sc = builtin("2B")
    grid = cached_testgrid(sc.robot, sc.arena)
    ang = grid_test_set(ANG, grid)
    assert len(ang) == len(grid) == 3600
    assert 0.1 < (ang["label"] != grid["label"]).mean() < 0.9
    straight = ang[ang["action"] == "straight"]
    assert (straight["label"] == "+").all()  # going straight sends every bearing outwards


def test_a_shipped_grid_without_the_relations_columns_falls_back_to_prequential() -> None:
    from ermtrace import analyze

    # the sample log's grid predates ang_next: ang cannot be labelled on it
    result = analyze(SAMPLE, "nbc", relation="ang", strategies=["NoMerging"], slices=[10, 20])
    ev = result.report["evaluation"]
    assert ev["source"] == "prequential"
    assert ev["description"].startswith("the log's test set has no ground truth for relation 'ang'")
    assert result.report["relation"]["target"] == "abs_ang"
    assert not result.curves.empty


def test_bad_action_bins_and_a_bad_relation_are_one_error(tmp_path: Path) -> None:
    """The actions' bins (a bin no command falls in) and the relation's own problems
    (an unknown column, unsorted bins) in one message, exit 2, nothing written."""
    mapping = tmp_path / "lab.toml"
    mapping.write_text(
        'cmd_vel_topic = "/robot/cmd_vel"\n\n[action_bins]\n'
        "turn_edges = [-0.3, 0.3]\n"
        'turn_names = ["turn_right", "", "turn_left"]\n'
        "speed_edges = [-0.05, 0.05]\n"
        'speed_names = ["back", "stop", "forward"]\n\n'
        '[relation]\nname = "bad"\nfeatures = ["dist", "nosuch"]\ntarget = "dist"\n'
        'bins = [0.02, -0.02]\nlabels = ["a", "b", "c"]\n'
    )
    out = tmp_path / "out"
    log = Path(__file__).resolve().parent.parent / "sample_logs" / "4b4r-cdr.mcap"
    done = run("analyze", log, "--map", mapping, "-l", "nbc", "-o", out)
    assert done.returncode == 2 and not out.exists()
    lines = [line for line in done.stderr.splitlines() if line.startswith("error:")]
    assert len(lines) == 1
    assert "3 problems" in lines[0] and "no command of the log falls in" in lines[0]
    assert "'nosuch'" in lines[0] and "not sorted" in lines[0]
