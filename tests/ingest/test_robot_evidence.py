"""The robot found by evidence when nothing names it (issue 21): ``inspect`` ranks the
pose topics and tf frames by their names, the only Odometry and above all whether
their motion follows the commands; ``--suggest-map`` writes the best as a guess;
``load`` / ``analyze`` take a confident choice with a warning. Logs are written by
rosbags' and mcap's writers (``robotlogs``); expected poses come from the analytic
trajectories there."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from ermtrace.cli.main import _register_commands, app
from ermtrace.ingest import WarningKind, load
from ermtrace.ingest.evidence import Motion, follows_labels, follows_twists

from .robotlogs import (
    CRATE,
    NS,
    T0,
    DrivenRun,
    wanderer,
    write_husky_bag,
    write_pose_topics_bag,
    write_tf_lab_mcap,
)

_register_commands()
runner = CliRunner()


def inspect_json(log: Path, *args: str) -> dict:
    res = runner.invoke(app, ["inspect", str(log), "--json", *args])
    assert res.exit_code in (0, 2), res.output
    return json.loads(res.stdout)


def robot_role(log: Path, *args: str) -> dict:
    return inspect_json(log, *args)["discovery"]["roles"]["robot"]


def ranked(role: dict) -> dict[str, dict]:
    return {c["candidate"]: c for c in role["ranked"]}


@pytest.fixture(scope="module")
def husky(tmp_path_factory: pytest.TempPathFactory) -> Path:
    log = tmp_path_factory.mktemp("husky") / "husky"
    write_husky_bag(DrivenRun(seed=1), log)
    return log


def test_husky_log_robot_found_by_its_motion(husky: Path) -> None:
    role = robot_role(husky)
    assert role["chosen"] == "/odometry/filtered" and role["confidence"] == "high"
    cands = ranked(role)
    best = cands["/odometry/filtered"]
    assert best["follows"]["commands"] == "/cmd_vel" and best["follows"]["significant"]
    assert "the only nav_msgs/Odometry (+1.5)" in best["evidence"]
    assert cands["/mocap/crate/pose"]["static"] and cands["/mocap/crate/pose"]["score"] == 0
    ball = cands["/mocap/ball/pose"]
    assert ball["moving"] and not ball["follows"]["significant"] and ball["score"] == 0
    assert role["ranked"][0]["candidate"] == "/odometry/filtered"
    # the text shows the ranked list with each candidate's evidence
    out = runner.invoke(app, ["inspect", str(husky)]).output
    assert "robot pose: /odometry/filtered  (its motion follows the commands" in out
    assert "ranked by evidence (confidence high; commands: /cmd_vel):" in out
    assert "/mocap/crate/pose" in out and "static: never the robot" in out


def test_husky_log_loads_without_a_mapping(husky: Path) -> None:
    """``load`` (so ``analyze``) takes the robot, its commands and the objects, says so
    in a typed warning, and the robot's poses are the analytic trajectory's."""
    run = DrivenRun(seed=1)
    res = load(husky)
    guessed = [w for w in res.warnings if w.kind is WarningKind.GUESSED]
    assert len(guessed) == 1 and "took /odometry/filtered as the robot" in guessed[0].message
    assert "/cmd_vel as its commands" in guessed[0].message
    assert res.resolved["robot"] == "/odometry/filtered"
    assert set(res.observations["object"]) == {"crate", "ball"}
    obs = res.observations.set_index(["step", "object"])
    starts = res.actions["t_ns"].to_numpy()
    assert len(starts) > 10
    for step, t in enumerate(starts.tolist()):
        rx, ry, ryaw = run.robot(int(t))
        dist = math.hypot(CRATE[0] - rx, CRATE[1] - ry)
        assert abs(obs.loc[(step, "crate"), "dist"] - dist) < 1e-6
        bx, by, _ = wanderer(int(t))
        ang = math.degrees(math.remainder(math.atan2(by - ry, bx - rx) - ryaw, 2 * math.pi))
        assert abs(obs.loc[(step, "ball"), "ang"] - ang) < 1e-4


def test_analyze_works_without_a_mapping(husky: Path, tmp_path: Path) -> None:
    res = runner.invoke(app, ["analyze", str(husky), "-l", "nbc", "-o", str(tmp_path / "r")])
    assert res.exit_code == 0, res.output
    assert "took /odometry/filtered as the robot" in res.output


def test_a_named_robot_changes_nothing(husky: Path) -> None:
    """With the robot named, no evidence is gathered or shown, and no warning."""
    role = robot_role(husky, "--robot-topic", "/mocap/ball/pose", "--cmd-vel-topic", "/cmd_vel")
    assert role["chosen"] == "/mocap/ball/pose" and role["why"] == "named by robot_topic"
    assert "ranked" not in role and "confidence" not in role
    from ermtrace.ingest import LogMapping

    res = load(
        husky,
        LogMapping(
            robot_topic="/mocap/ball/pose", objects=("/mocap/crate/pose",), cmd_vel_topic="/cmd_vel"
        ),
    )
    assert res.resolved["robot"] == "/mocap/ball/pose"
    assert not [w for w in res.warnings if w.kind is WarningKind.GUESSED]


def test_suggest_map_writes_the_best_candidate_as_a_guess(husky: Path, tmp_path: Path) -> None:
    res = runner.invoke(app, ["inspect", str(husky), "--suggest-map"])
    assert res.exit_code == 0, res.output
    toml = res.stdout
    assert 'robot_topic = "/odometry/filtered"   # guess (high confidence): check it' in toml
    assert "#   1. /odometry/filtered (7.5" in toml and "static: never the robot" in toml
    (tmp_path / "m.toml").write_text(toml)
    out = runner.invoke(app, ["inspect", str(husky), "--map", str(tmp_path / "m.toml")])
    assert out.exit_code == 0, out.output
    assert "took" not in out.output  # the mapping names the robot: nothing guessed


def test_tf_lab_frame_found_static_and_sensor_frames_never(tmp_path: Path) -> None:
    log = tmp_path / "lab.mcap"
    write_tf_lab_mcap(DrivenRun(seed=2), log)
    role = robot_role(log)
    assert role["chosen"] == "tf frame turtlebot" and role["confidence"] == "high"
    cands = ranked(role)
    assert cands["tf frame turtlebot"]["follows"]["commands"] == "/planner/action"
    assert cands["tf frame table"]["static"] and cands["tf frame shelf"]["static"]
    assert cands["tf frame laser"]["attached_to"] == "turtlebot"
    cart = cands["tf frame cart"]
    assert cart["moving"] and cart["score"] == 0
    # a lab name that says nothing: motion alone finds it
    write_tf_lab_mcap(DrivenRun(seed=2), tmp_path / "b.mcap", robot_frame="unit_b")
    role = robot_role(tmp_path / "b.mcap")
    assert role["chosen"] == "tf frame unit_b" and role["confidence"] == "high"
    res = load(tmp_path / "b.mcap")
    assert res.resolved["world_frame"] == "world"
    assert set(res.observations["object"]) == {"cart", "shelf", "table"}


def test_motion_wins_over_a_misleading_name(tmp_path: Path) -> None:
    log = tmp_path / "arm.bag"
    bodies = {
        "/robot_arm_base/pose": "static",
        "/mocap/unit7/pose": "driven",
        "/mocap/box/pose": "wander",
    }
    write_pose_topics_bag(DrivenRun(seed=3), log, bodies)
    role = robot_role(log)
    assert role["chosen"] == "/mocap/unit7/pose" and role["confidence"] == "high"
    arm = ranked(role)["/robot_arm_base/pose"]
    assert arm["static"] and "its name says robot ('robot') (+1.5)" in arm["evidence"]


def test_nothing_follows_no_confident_guess(tmp_path: Path) -> None:
    """Only wandering and static bodies: no guess without a name; with the only Odometry
    a guess marked low confidence, which load does not take."""
    log = tmp_path / "wander.bag"
    write_pose_topics_bag(
        DrivenRun(seed=4), log, {"/mocap/a/pose": "wander", "/mocap/b/pose": "static"}
    )
    role = robot_role(log)
    assert role["chosen"] is None and role["confidence"] is None
    assert "no candidate's motion follows the commands" in role["why"]
    husky = tmp_path / "husky"
    write_husky_bag(DrivenRun(seed=4), husky, driven=False)
    role = robot_role(husky)
    assert role["chosen"] == "/odometry/filtered" and role["confidence"] == "low"
    assert "guess, low confidence" in role["why"]
    with pytest.raises(Exception, match="no robot pose"):
        load(husky)


def test_static_body_never_chosen_whatever_its_name(tmp_path: Path) -> None:
    log = tmp_path / "still.bag"
    write_pose_topics_bag(
        DrivenRun(seed=5), log, {"/robot/base_pose": "static", "/mocap/a/pose": "static"}
    )
    role = robot_role(log)
    assert role["chosen"] is None and role["why"] == "every candidate is static"


def test_follow_scores_from_analytic_motion() -> None:
    """The correlation itself: a unicycle driven by the commands gives r near 1 against
    both labels and cmd_vel; the wanderer does not reach the threshold."""
    run = DrivenRun(seed=6, n_actions=40)
    t = np.array(run.pose_times(), dtype=np.int64)
    drive = Motion.of(t, *np.array([run.robot(int(x)) for x in t]).T)
    wander = Motion.of(t, *np.array([wanderer(int(x)) for x in t]).T)
    starts = list(zip(run.starts, run.labels, strict=True))
    f = follows_labels(drive, "/a", starts, lambda s: s)
    assert f is not None and f.r > 0.99 and f.significant
    g = follows_twists(drive, "/cmd_vel", run.commands())
    assert g is not None and g.r > 0.99 and g.significant
    h = follows_labels(wander, "/a", starts, lambda s: s)
    assert h is not None and not h.significant
    # labels it cannot read: per-label mean turn rates differ (correlation ratio)
    odd = [(s, {"left": "a", "straight": "b", "right": "c"}[lab]) for s, lab in starts]
    e = follows_labels(drive, "/a", odd, lambda s: None)
    assert e is not None and e.signal == "turn rate by label" and e.r > 0.99
    assert T0 % NS == 0
