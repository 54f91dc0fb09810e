"""Mapping: TOML keys, globs and object names, behaviour label files."""

from __future__ import annotations

from pathlib import Path

import pytest

from ermtrace.errors import InputError
from ermtrace.ingest import build_mapping, load
from ermtrace.ingest.mapping import read_behaviours_file
from ermtrace.ingest.readers.base import TopicInfo
from ermtrace.ingest.topics import _glob_regex, _name_from_topic, resolve

from .synth import Synth, synth_samples, write_pose_mcap

POSE = "geometry_msgs/msg/PoseStamped"


def topics(*names: str) -> list[TopicInfo]:
    out = [TopicInfo(n, POSE, 1, "cdr") for n in names]
    return [*out, TopicInfo("/robot/action", "std_msgs/msg/String", 1, "cdr")]


def test_glob_star_is_one_segment_and_double_star_several() -> None:
    assert _glob_regex("/mocap/*/pose").match("/mocap/box1/pose").group(1) == "box1"
    assert _glob_regex("/mocap/*/pose").match("/mocap/a/b/pose") is None
    assert _glob_regex("/mocap/**/pose").match("/mocap/a/b/pose").group(1) == "a/b"


def test_literal_topic_names() -> None:
    assert _name_from_topic("/mocap/box1/pose") == "box1"
    assert _name_from_topic("/vicon/crate") == "crate"
    assert _name_from_topic("/tracker/ball/odom") == "ball"


def test_objects_as_a_table_name_them_explicitly() -> None:
    m = build_mapping(robot_topic="/r", objects={"crate": "/t/1", "ball": "/t/2"})
    plan = resolve(m, topics("/r", "/t/1", "/t/2"), Path("x"))
    assert plan.object_topics == {"/t/1": "crate", "/t/2": "ball"}


def test_robot_topic_is_not_an_object_even_if_the_glob_matches() -> None:
    m = build_mapping(robot_topic="/mocap/robot", objects=("/mocap/*",))
    plan = resolve(m, topics("/mocap/robot", "/mocap/a"), Path("x"))
    assert plan.object_topics == {"/mocap/a": "a"}


def test_two_objects_renamed_to_one_name_is_an_error(tmp_path: Path) -> None:
    s = Synth(seconds=2)
    write_pose_mcap(tmp_path / "x.mcap", synth_samples(s), s.actions)
    with pytest.raises(InputError, match="both map to 'same'"):
        load(tmp_path / "x.mcap", build_mapping(renames={"ball": "same", "rover": "same"}))


def test_mapping_file_table_form(tmp_path: Path) -> None:
    (tmp_path / "m.toml").write_text(
        '[objects]\ncrate = "/a/pose"\n[behaviours]\ncrate = "static"\n'
    )
    m = build_mapping(tmp_path / "m.toml")
    assert m.objects == {"crate": "/a/pose"} and m.behaviours == {"crate": "static"}


@pytest.mark.parametrize(
    ("name", "text"),
    [
        ("b.csv", "object,behaviour\nbox,static\nbot,moving\n"),
        ("b.json", '{"box": "static", "bot": "moving"}'),
        ("b.toml", 'box = "static"\nbot = "moving"\n'),
        ("c.toml", '[behaviours]\nbox = "static"\nbot = "moving"\n'),
    ],
)
def test_behaviour_files(tmp_path: Path, name: str, text: str) -> None:
    (tmp_path / name).write_text(text)
    assert read_behaviours_file(tmp_path / name) == {"box": "static", "bot": "moving"}


def test_bad_behaviour_file(tmp_path: Path) -> None:
    (tmp_path / "b.csv").write_text("name,kind\nbox,static\n")
    with pytest.raises(InputError, match="object"):
        read_behaviours_file(tmp_path / "b.csv")
    with pytest.raises(InputError, match="not found"):
        read_behaviours_file(tmp_path / "none.csv")


def test_two_topics_naming_the_same_object_is_an_error() -> None:
    m = build_mapping(robot_topic="/r", objects=("/a/*/pose", "/b/*/pose"))
    with pytest.raises(InputError, match="both name object 'box'"):
        resolve(m, topics("/r", "/a/box/pose", "/b/box/pose"), Path("x"))


def test_an_object_called_robot_is_an_error() -> None:
    with pytest.raises(InputError, match="learner's name"):
        resolve(build_mapping(), topics("/robot/pose", "/objects/robot/pose"), Path("x"))
