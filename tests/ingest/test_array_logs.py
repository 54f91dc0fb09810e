"""turtlesim recordings and many objects on one topic (PoseArray, MarkerArray,
Detection3DArray), written with rosbags' and mcap's writers, against observations
computed from the trajectories (``tests/ingest/arraylogs.py``)."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pytest

from ermtrace.errors import InputError
from ermtrace.ingest import build_mapping, bulk, load, load_mapping_file
from ermtrace.ingest.detect import open_messages

from .arraylogs import (
    GONE_NS,
    ArrayMsgs,
    assert_observations,
    detection_events,
    expected,
    marker_events,
    pose_array_events,
    turtlesim_events,
    write_mcap_ros2,
    write_ros1,
    write_ros2,
)
from .synth import Synth

TURTLE_MAP = (
    'robot_topic = "/turtle1/pose"\nobjects = ["/turtle2/pose"]\n'
    'cmd_vel_topic = "/turtle1/cmd_vel"\nstep_period = 1.0\n'
)


def test_ros1_turtlesim_by_pose_topics_and_by_tf(tmp_path: Path) -> None:
    s = Synth(seed=11)
    bag = tmp_path / "turtles.bag"
    write_ros1(bag, ArrayMsgs(ros1=True), turtlesim_events(ArrayMsgs(ros1=True), s, tf=True))
    (tmp_path / "turtles.toml").write_text(TURTLE_MAP)
    by_topic = load(bag, load_mapping_file(tmp_path / "turtles.toml"))
    assert_observations(by_topic, expected(s, {"turtle2": "ball"}, round32=True))
    assert {t.msgtype for t in by_topic.topics} >= {"turtlesim/msg/Pose", "tf/msg/tfMessage"}
    by_tf = load(
        bag,
        build_mapping(robot_frame="turtle1", cmd_vel_topic="/turtle1/cmd_vel", step_period=1.0),
    )
    assert_observations(by_tf, expected(s, {"turtle2": "ball"}))


@pytest.mark.parametrize("strip_definitions", [False, True])
def test_ros2_turtlesim_turtle1_robot_turtle2_object(
    tmp_path: Path, strip_definitions: bool
) -> None:
    s = Synth(seed=12)
    bag = tmp_path / "turtles"
    m = ArrayMsgs(ros1=False)
    write_ros2(bag, m, turtlesim_events(m, s, tf=False))
    if strip_definitions:  # a Humble recording: no message_definitions, the standard types
        db = next(bag.glob("*.db3"))
        with sqlite3.connect(db) as con:
            con.execute("DELETE FROM message_definitions")
    result = load(
        bag,
        build_mapping(
            robot_topic="/turtle1/pose",
            objects=("/turtle*/pose",),
            cmd_vel_topic="/turtle1/cmd_vel",
            step_period=1.0,
        ),
    )
    assert_observations(result, expected(s, {"turtle2": "ball"}, round32=True))
    assert result.resolved["objects"] == {"turtle2": "/turtle2/pose"}


def test_bulk_decoder_declines_turtlesim_and_the_library_reads_it(tmp_path: Path) -> None:
    s = Synth(seed=13, seconds=2)
    path = tmp_path / "t.mcap"
    m = ArrayMsgs(ros1=False)
    write_mcap_ros2(path, m, turtlesim_events(m, s, tf=False))
    with open_messages(path, "mcap") as src:
        batches = list(src.batches({"/turtle1/pose"}))
    assert batches and all(bulk.poses(b) is None for b in batches)
    result = load(
        path,
        build_mapping(
            robot_topic="/turtle1/pose",
            objects=("/turtle2/pose",),
            cmd_vel_topic="/turtle1/cmd_vel",
            step_period=1.0,
        ),
    )
    assert_observations(result, expected(s, {"turtle2": "ball"}, round32=True))


@pytest.mark.parametrize("writer", ["mcap", "ros1", "ros2"])
def test_pose_array_objects_by_index(tmp_path: Path, writer: str) -> None:
    s = Synth(seed=14)
    m = ArrayMsgs(ros1=writer == "ros1")
    path = tmp_path / (
        "mocap.mcap" if writer == "mcap" else "mocap.bag" if writer == "ros1" else "mocap"
    )
    {"mcap": write_mcap_ros2, "ros1": write_ros1, "ros2": write_ros2}[writer](
        path, m, pose_array_events(m, s, ["box_a", "ball", "rover"])
    )
    result = load(
        path,
        build_mapping(
            robot_topic="/mocap/robot", objects=("/mocap/poses",), action_topic="/planner/action"
        ),
    )
    want = {"poses/0": "box_a", "poses/1": "ball", "poses/2": "rover"}
    assert_observations(result, expected(s, want))
    assert result.resolved["objects"] == {k: "/mocap/poses" for k in want}


def test_pose_array_objects_by_names_renamed_and_glob(tmp_path: Path) -> None:
    s = Synth(seed=15)
    path = tmp_path / "mocap.mcap"
    m = ArrayMsgs(ros1=False)
    write_mcap_ros2(path, m, pose_array_events(m, s, ["box_a", "ball", "rover"]))
    (tmp_path / "lab.toml").write_text(
        'robot_topic = "/mocap/robot"\nobjects = ["/mocap/p*"]\naction_topic = "/planner/action"\n'
        '[array_names]\n"/mocap/poses" = ["crate", "ball"]\n[renames]\ncrate = "box_a"\n'
    )
    result = load(path, load_mapping_file(tmp_path / "lab.toml"))
    # the third element, beyond the list, keeps its index name
    assert_observations(result, expected(s, {"box_a": "box_a", "ball": "ball", "poses/2": "rover"}))


def test_pose_array_names_are_checked(tmp_path: Path) -> None:
    s = Synth(seed=16, seconds=2)
    path = tmp_path / "mocap.mcap"
    m = ArrayMsgs(ros1=False)
    write_mcap_ros2(path, m, pose_array_events(m, s, ["box_a", "ball"]))
    base = dict(robot_topic="/mocap/robot", action_topic="/planner/action")
    with pytest.raises(InputError, match="learner's name"):
        load(
            path,
            build_mapping(
                objects=("/mocap/poses",), array_names={"/mocap/poses": ["robot"]}, **base
            ),
        )
    with pytest.raises(InputError, match="not an object topic"):
        load(
            path,
            build_mapping(objects=("/mocap/robot",), array_names={"/mocap/poses": ["a"]}, **base),
        )
    with pytest.raises(InputError, match="only arrays without ids"):
        load(
            path,
            build_mapping(
                objects=("/mocap/robot", "/mocap/poses"),
                array_names={"/mocap/robot": ["a"]},
                **base,
            ),
        )
    with pytest.raises(InputError, match="distinct"):
        load(
            path,
            build_mapping(
                objects=("/mocap/poses",), array_names={"/mocap/poses": ["a", "a"]}, **base
            ),
        )
    # a PoseArray may not be the robot
    with pytest.raises(InputError, match="robot pose topic /mocap/poses has type"):
        load(
            path,
            build_mapping(objects=(), robot_topic="/mocap/poses", action_topic="/planner/action"),
        )


@pytest.mark.parametrize("writer", ["mcap", "ros1"])
def test_marker_array_ns_id_and_a_deleted_marker_is_a_gap(tmp_path: Path, writer: str) -> None:
    s = Synth(seed=17)
    m = ArrayMsgs(ros1=writer == "ros1")
    path = tmp_path / ("markers.mcap" if writer == "mcap" else "markers.bag")
    (write_mcap_ros2 if writer == "mcap" else write_ros1)(path, m, marker_events(m, s))
    result = load(
        path,
        build_mapping(
            robot_topic="/robot_pose",
            objects=("/markers",),
            action_topic="/planner/action",
            renames={"7": "rover"},
        ),
    )
    gone = {step for step, (t, _) in enumerate(s.actions) if GONE_NS[0] < t < GONE_NS[1]}
    want = expected(
        s,
        {"objects/0": "box_a", "objects/1": "ball", "rover": "rover"},
        missing=lambda name, step: name == "objects/1" and step in gone,
    )
    assert gone == {3, 4}
    assert_observations(result, want)
    assert any(w.source == "objects/1" and w.kind == "gap" for w in result.warnings)


def test_array_ids_are_checked_like_topic_objects(tmp_path: Path) -> None:
    s = Synth(seed=18, seconds=2)
    m = ArrayMsgs(ros1=False)
    path = tmp_path / "det.mcap"
    events = detection_events(m, s, {"robot": "ball", "box": "box_a"})
    events += [
        (t, "/box/pose", "geometry_msgs/msg/PoseStamped", m.pose_stamped(t, *s.pose("rover", t)))
        for t in s.sample_ns.tolist()
    ]
    write_mcap_ros2(path, m, events)
    with pytest.raises(InputError) as err:
        load(
            path,
            build_mapping(
                robot_topic="/robot_pose",
                objects=("/detections", "/box/pose"),
                action_topic="/planner/action",
            ),
        )
    assert "object 'robot' of /detections takes the learner's name" in str(err.value)
    assert "object 'box' is named by both /box/pose and /detections" in str(err.value)


@pytest.mark.parametrize("writer", ["mcap", "ros1", "ros2"])
def test_detection3d_array_ids(tmp_path: Path, writer: str) -> None:
    s = Synth(seed=19)
    m = ArrayMsgs(ros1=writer == "ros1")
    ids = {"11": "box_a", "12": "ball", "13": "rover"}
    path = tmp_path / ("det.mcap" if writer == "mcap" else "det.bag" if writer == "ros1" else "det")
    {"mcap": write_mcap_ros2, "ros1": write_ros1, "ros2": write_ros2}[writer](
        path, m, detection_events(m, s, ids)
    )
    result = load(
        path,
        build_mapping(
            robot_topic="/robot_pose", objects=("/detections",), action_topic="/planner/action"
        ),
    )
    assert_observations(result, expected(s, ids))
    assert sorted(result.resolved["objects"]) == ["11", "12", "13"]


def test_inspect_lists_the_object_ids_of_each_array_topic(tmp_path: Path) -> None:
    import json

    from typer.testing import CliRunner

    from ermtrace.cli.main import _register_commands, app

    _register_commands()
    s = Synth(seed=20, seconds=6)
    m = ArrayMsgs(ros1=False)
    path = tmp_path / "markers.mcap"
    write_mcap_ros2(path, m, marker_events(m, s) + pose_array_events(m, s, ["box_a", "ball"]))
    runner = CliRunner()
    res = runner.invoke(
        app,
        [
            "inspect",
            str(path),
            "--robot-topic",
            "/robot_pose",
            "--objects",
            "/markers",
            "--action-topic",
            "/planner/action",
        ],
    )
    assert res.exit_code == 0, res.output
    assert "objects on /markers (up to 3 a message): objects/0, objects/1, 7" in res.output
    assert "objects on /mocap/poses (up to 2 a message): 0, 1" in res.output
    assert "objects/1 <- /markers" in res.output
    res = runner.invoke(app, ["inspect", str(path), "--json"])
    arrays = json.loads(res.stdout)["discovery"]["arrays"]
    assert arrays["/markers"]["ids"] == ["objects/0", "objects/1", "7"]
    assert arrays["/markers"]["samples"]["objects/1"] < arrays["/markers"]["samples"]["7"]
    assert arrays["/mocap/poses"]["most_per_message"] == 2
    # array topics are object candidates, never the robot's
    roles = json.loads(res.stdout)["discovery"]["roles"]
    assert "/markers" in roles["objects"]["candidates"]
    assert "/markers" not in roles["robot"]["candidates"]
