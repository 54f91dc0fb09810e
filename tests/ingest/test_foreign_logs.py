"""Logs written directly with rosbags' and mcap's writers, with other topic names, other
pose carriers and a heavy camera topic, ingested through a mapping file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from mcap_ros1.decoder import DecoderFactory as Ros1DecoderFactory
from mcap_ros2.decoder import DecoderFactory as Ros2DecoderFactory
from rosbags.highlevel import AnyReader

from ermtrace.ingest import build_mapping, load, load_mapping_file

from .synth import Synth, write_mcap_raw, write_ros1_tf_bag, write_ros2_odom_bag


def assert_matches(result, synth: Synth) -> None:
    want = synth.expected()
    got = result.observations
    assert got["step"].tolist() == want["step"].tolist()
    assert got["object"].tolist() == want["object"].tolist()
    np.testing.assert_allclose(got["dist"], want["dist"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(got["ang"], want["ang"], rtol=0, atol=1e-9)
    assert got["action"].tolist() == want["action"].tolist()


@pytest.fixture
def decoded_types(monkeypatch) -> list[str]:
    """Every message type any reader deserialises during the test."""
    seen: list[str] = []
    orig = AnyReader.deserialize

    def spy(self, raw, typ):
        seen.append(typ)
        return orig(self, raw, typ)

    monkeypatch.setattr(AnyReader, "deserialize", spy)
    for factory in (Ros1DecoderFactory, Ros2DecoderFactory):
        orig_for = factory.decoder_for

        def spy_for(self, encoding, schema, _orig=orig_for):
            dec = _orig(self, encoding, schema)
            if dec is None:
                return None

            def counted(data, _dec=dec, _name=schema.name):
                seen.append(_name)
                return _dec(data)

            return counted

        monkeypatch.setattr(factory, "decoder_for", spy_for)
    return seen


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_ros2_bag_odometry_and_cmd_vel(
    tmp_path: Path, storage: str, decoded_types: list[str]
) -> None:
    s = Synth(seed=1)
    bag = tmp_path / "lab_run"
    write_ros2_odom_bag(s, bag, storage=storage)
    (tmp_path / "labels.csv").write_text(
        "object,behaviour\nbox_a,static\nball,rolling\nrover,moving\n"
    )
    (tmp_path / "lab.toml").write_text(
        'robot_topic = "/amcl_pose"\n'
        'objects = ["/tracker/*/odom"]\n'
        'cmd_vel_topic = "/cmd_vel"\n'
        "dead_band = 0.1\n"
        "step_period = 1.0\n"
        'behaviours = "labels.csv"\n'
    )
    result = load(bag, load_mapping_file(tmp_path / "lab.toml"))
    assert_matches(result, s)
    assert result.behaviours == {"box_a": "static", "ball": "rolling", "rover": "moving"}
    assert result.observations["behaviour"].tolist()[:3] == ["rolling", "static", "moving"]
    assert "sensor_msgs/msg/Image" not in decoded_types
    assert "nav_msgs/msg/Odometry" in decoded_types
    assert any(t.topic == "/camera/image_raw" for t in result.topics)


def test_ros1_bag_tf_frames(tmp_path: Path, decoded_types: list[str]) -> None:
    s = Synth(seed=2)
    bag = tmp_path / "lab.bag"
    write_ros1_tf_bag(s, bag)
    (tmp_path / "lab.toml").write_text(
        'robot_frame = "base_link"\nobject_frames = ["box_*", "ball", "rover"]\naction_topic = "/teleop/action"\n'
        '[renames]\nbox_a = "box_a"\n'
    )
    result = load(bag, load_mapping_file(tmp_path / "lab.toml"))
    assert_matches(result, s)
    assert "sensor_msgs/msg/Image" not in decoded_types
    assert result.resolved["tf_objects"] == ["ball", "box_a", "rover"]


def test_ros1_bag_tf_with_renames_and_inline_behaviours(tmp_path: Path) -> None:
    s = Synth(seed=3)
    bag = tmp_path / "lab.bag"
    write_ros1_tf_bag(s, bag, image_side=0)
    (tmp_path / "lab.toml").write_text(
        'robot_frame = "base_link"\naction_topic = "/teleop/action"\n'
        '[renames]\nbox_a = "crate"\n[behaviours]\ncrate = "static"\n'
    )
    result = load(bag, load_mapping_file(tmp_path / "lab.toml"))
    assert sorted(result.observations["object"].unique()) == ["ball", "crate", "rover"]
    assert result.resolved["world_frame"] == "world"
    assert "tf: frames not relative to 'world' ignored: laser" in map(str, result.warnings)
    assert result.behaviours == {"crate": "static"}
    assert any("no behaviour label for: ball, rover" in w for w in map(str, result.warnings))


def test_mcap_ros1_encoding_pose2d(tmp_path: Path) -> None:
    s = Synth(seed=4)
    path = tmp_path / "lab.mcap"
    write_mcap_raw(s, path, "ros1")
    m = build_mapping(
        robot_topic="/robot_pose", objects=("/objects2d/*",), action_topic="/decision"
    )
    result = load(path, m)
    assert_matches(result, s)
    assert {t.encoding for t in result.topics} == {"ros1"}


def test_mcap_cdr_transform_stamped_per_topic_with_image(
    tmp_path: Path, decoded_types: list[str]
) -> None:
    s = Synth(seed=5)
    path = tmp_path / "vicon.mcap"
    write_mcap_raw(s, path, "cdr", image_side=48)
    (tmp_path / "lab.toml").write_text(
        'robot_topic = "/mocap/robot"\nobjects = "/mocap/*"\naction_topic = "/decision"\n'
    )
    result = load(path, load_mapping_file(tmp_path / "lab.toml"))
    assert_matches(result, s)
    assert "sensor_msgs/msg/Image" not in decoded_types
    # bulk-decoded: the library reads only the first message of each batch, as a check
    assert 4 <= decoded_types.count("geometry_msgs/msg/TransformStamped") < len(s.sample_ns)


def test_cli_options_override_the_mapping_file(tmp_path: Path) -> None:
    (tmp_path / "lab.toml").write_text('robot_topic = "/a"\nmax_age = 0.5\n')
    m = build_mapping(tmp_path / "lab.toml", robot_topic="/b")
    assert (m.robot_topic, m.max_age) == ("/b", 0.5)


def test_cmd_vel_message_mode_starts_a_step_per_command(tmp_path: Path) -> None:
    s = Synth(seed=6, seconds=3)
    bag = tmp_path / "b"
    write_ros2_odom_bag(s, bag, image_side=0)
    m = build_mapping(
        robot_topic="/amcl_pose",
        objects=("/tracker/*/odom",),
        cmd_vel_topic="/cmd_vel",
        cmd_vel_steps="message",
    )
    result = load(bag, m)
    assert len(result.actions) == 30  # 10 Hz for 3 s
    want = pd.Series([a for _, a in s.actions]).repeat(10).tolist()
    assert result.actions["action"].tolist() == want
