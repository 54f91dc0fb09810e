"""Bad input: a one-line InputError naming the file, or documented handling with a
warning; never a traceback, never a partial output file."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ermtrace.errors import InputError
from ermtrace.ingest import build_mapping, load, load_mapping_file

from ..cli import Done, run
from .synth import (
    NS,
    OBJECTS,
    Synth,
    synth_samples,
    write_mcap_raw,
    write_pose_mcap,
    write_ros1_tf_bag,
    write_ros2_odom_bag,
)

REPO = Path(__file__).resolve().parents[2]


def run_cli(*args: str) -> Done:
    """The CLI in-process (tests/cli.py), from the repository root."""
    return run(*args, cwd=REPO)


@pytest.fixture
def good_mcap(tmp_path: Path) -> tuple[Path, Synth]:
    s = Synth(seed=7, seconds=4)
    path = tmp_path / "good.mcap"
    write_pose_mcap(path, synth_samples(s), s.actions)
    return path, s


def expect_error(path: Path, mapping=None, *, match: str) -> InputError:
    """``load`` fails with one line naming ``path`` and containing ``match`` (required:
    a message that says what is wrong is part of the contract)."""
    assert match, "say which message is expected"
    with pytest.raises(InputError) as info:
        load(path, mapping)
    err = info.value
    assert err.path == str(path)
    assert "\n" not in err.one_line()
    assert match in err.one_line()
    return err


# ---------------------------------------------------------------- damaged files


@pytest.mark.parametrize("keep", [0.4, 0.7, 0.97])
def test_truncated_mcap_is_read_up_to_its_last_complete_chunk(tmp_path: Path, keep: float) -> None:
    s = Synth(seed=7, seconds=8)
    path = tmp_path / "cut.mcap"
    write_pose_mcap(path, synth_samples(s), s.actions, chunk_size=8192)
    full = load(path).observations
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])
    result = load(path)
    assert str(result.warnings[0]).startswith("MCAP is cut short (no footer): read front to back ")
    got = result.observations
    assert 0 < len(got) <= len(full)
    kept = got.merge(full, on=["step", "object"], suffixes=("", "_full"))
    assert len(kept) == len(got)
    np.testing.assert_allclose(kept["dist"], kept["dist_full"], atol=1e-9)


def test_mcap_cut_inside_its_header_is_an_error(good_mcap) -> None:
    path, _ = good_mcap
    path.write_bytes(path.read_bytes()[:40])
    expect_error(path, match="MCAP")


def test_corrupt_mcap_chunk_is_caught_by_crc(good_mcap) -> None:
    path, _ = good_mcap
    data = bytearray(path.read_bytes())
    mid = len(data) // 3
    data[mid : mid + 16] = bytes(16)
    path.write_bytes(bytes(data))
    expect_error(path, match="corrupt")


def test_truncated_ros1_bag(tmp_path: Path) -> None:
    s = Synth(seed=1, seconds=3)
    bag = tmp_path / "cut.bag"
    write_ros1_tf_bag(s, bag, image_side=0)
    bag.write_bytes(bag.read_bytes()[: bag.stat().st_size // 2])
    expect_error(
        bag,
        build_mapping(robot_frame="base_link", action_topic="/teleop/action"),
        match="ROS 1 bag",
    )


def test_corrupt_ros2_sqlite_bag(tmp_path: Path) -> None:
    s = Synth(seed=1, seconds=2)
    bag = tmp_path / "b"
    write_ros2_odom_bag(s, bag, image_side=0)
    db = next(bag.glob("*.db3"))
    db.write_bytes(db.read_bytes()[:300])
    expect_error(
        bag,
        build_mapping(
            robot_topic="/amcl_pose", objects=("/tracker/*/odom",), cmd_vel_topic="/cmd_vel"
        ),
        match="ROS 2 bag",
    )


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (b"", "file is empty"),
        (b"\x00\x01\x02garbage" * 10, "unknown file format"),
        (b"#ROSBAG V1.2\n", "unsupported ROS bag version"),
    ],
)
def test_unknown_or_empty_files(tmp_path: Path, content: bytes, message: str) -> None:
    path = tmp_path / "x.mcap"
    path.write_bytes(content)
    expect_error(path, match=message)


def test_csv_that_is_not_a_log(tmp_path: Path) -> None:
    path = tmp_path / "x.csv"
    path.write_text("a,b\n1,2\n")
    expect_error(path, match="expected poses")


def test_unknown_message_encoding_on_a_mapped_topic(tmp_path: Path) -> None:
    s = Synth(seconds=2)
    path = tmp_path / "fb.mcap"
    write_pose_mcap(path, synth_samples(s), s.actions, encoding="flatbuffer")
    expect_error(path, match="message encoding 'flatbuffer'; readable encodings are")


def test_message_encoding_that_does_not_fit_its_schema(tmp_path: Path) -> None:
    """A protobuf channel whose schema is a ROS message definition (ros2msg)."""
    s = Synth(seconds=2)
    path = tmp_path / "pb.mcap"
    write_pose_mcap(path, synth_samples(s), s.actions, encoding="protobuf")
    expect_error(path, match="message encoding 'protobuf' with schema encoding 'ros2msg'")


def test_unknown_encoding_on_an_unmapped_topic_is_ignored(tmp_path: Path) -> None:
    s = Synth(seconds=2)
    path = tmp_path / "mixed.mcap"
    write_pose_mcap(path, synth_samples(s), s.actions, foreign_channel=True)
    result = load(path)
    assert "/weird" in {t.topic for t in result.topics}
    np.testing.assert_allclose(result.observations["dist"], s.expected()["dist"], atol=1e-9)


def test_mcap_without_chunks_or_statistics_is_scanned(tmp_path: Path) -> None:
    s = Synth(seed=3, seconds=3)
    path = tmp_path / "flat.mcap"
    write_pose_mcap(path, synth_samples(s), s.actions, use_chunking=False, use_statistics=False)
    result = load(path)
    np.testing.assert_allclose(result.observations["dist"], s.expected()["dist"], atol=1e-9)
    assert {t.topic: t.count for t in result.topics}["/robot/pose"] == len(s.sample_ns)


# ---------------------------------------------------------------- mapping problems


def test_mapped_topic_missing(good_mcap) -> None:
    path, _ = good_mcap
    expect_error(path, build_mapping(robot_topic="/nope"), match="/nope")
    expect_error(path, build_mapping(objects=("/mocap/*/pose",)), match="/mocap/*/pose")
    expect_error(path, build_mapping(action_topic="/cmd"), match="/cmd")


def test_mapped_topic_of_the_wrong_type(good_mcap) -> None:
    path, _ = good_mcap
    expect_error(path, build_mapping(robot_topic="/robot/action"), match="std_msgs/msg/String")


def test_bad_mapping_files(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("robot_topik = '/x'\n")
    with pytest.raises(InputError, match="unknown mapping key 'robot_topik'"):
        load_mapping_file(bad)
    bad.write_text("dead_band = 'wide'\n")
    with pytest.raises(InputError, match="dead_band"):
        load_mapping_file(bad)
    bad.write_text("max_age = -1\n")
    with pytest.raises(InputError, match="max_age"):
        load_mapping_file(bad)
    bad.write_text("robot_topic = \n")
    with pytest.raises(InputError, match="malformed TOML"):
        load_mapping_file(bad)


def test_empty_action_label(tmp_path: Path) -> None:
    s = Synth(seconds=2)
    path = tmp_path / "a.mcap"
    write_pose_mcap(path, synth_samples(s), [(0, "left"), (NS, "  ")])
    expect_error(path, match="1 action message(s) of 2 have an empty label")


def test_a_label_of_the_logs_own_is_an_action(tmp_path: Path) -> None:
    s = Synth(seconds=3)
    path = tmp_path / "a.mcap"
    write_pose_mcap(path, synth_samples(s), [(0, "left"), (NS, "Forward "), (2 * NS, "left")])
    assert load(path).actions["action"].tolist() == ["left", "forward", "left"]


# ---------------------------------------------------------------- documented handling


def test_timestamps_going_backwards_are_sorted_with_a_warning(tmp_path: Path) -> None:
    s = Synth(seed=8, seconds=4)
    samples = synth_samples(s)
    samples["ball"] = samples["ball"][::-1]  # header stamps run backwards, recording times forwards
    path = tmp_path / "back.mcap"
    write_pose_mcap(path, samples, s.actions, log_order=True)
    result = load(path)
    np.testing.assert_allclose(result.observations["dist"], s.expected()["dist"], atol=1e-9)
    assert any(w.startswith("ball: time goes backwards") for w in map(str, result.warnings))


def test_duplicate_timestamps_keep_the_last_sample(tmp_path: Path) -> None:
    s = Synth(seed=9, seconds=3)
    samples = synth_samples(s)
    t0 = samples["box_a"][30][0]
    samples["box_a"].insert(30, (t0, 5.0, 5.0, 0.0, 1.0))  # first copy is wrong, the last wins
    path = tmp_path / "dup.mcap"
    write_pose_mcap(path, samples, s.actions)
    result = load(path)
    np.testing.assert_allclose(result.observations["dist"], s.expected()["dist"], atol=1e-9)
    assert any("box_a: 1 duplicate timestamp" in w for w in map(str, result.warnings))


def test_nan_and_inf_poses_are_dropped(tmp_path: Path) -> None:
    s = Synth(seed=10, seconds=3)
    samples = synth_samples(s)
    t, *_ = samples["rover"][31]
    samples["rover"][31] = (t, math.nan, 0.0, 0.0, 1.0)
    t, *_ = samples["robot"][29]
    samples["robot"][29] = (t, math.inf, 0.0, 0.0, 1.0)
    path = tmp_path / "nan.mcap"
    write_pose_mcap(path, samples, s.actions)
    result = load(path)
    assert np.isfinite(result.observations[["dist", "ang"]].to_numpy()).all()
    np.testing.assert_allclose(result.observations["dist"], s.expected()["dist"], atol=1e-9)
    assert any("rover: 1 pose(s) with NaN/inf" in w for w in map(str, result.warnings))
    assert any("robot: 1 pose(s) with NaN/inf" in w for w in map(str, result.warnings))


def test_non_unit_quaternions_warn_and_keep_the_heading(tmp_path: Path) -> None:
    s = Synth(seed=11, seconds=3)
    samples = synth_samples(s)
    samples["robot"] = [(t, x, y, yaw, 1.7) for t, x, y, yaw, _ in samples["robot"]]
    samples["ball"][10] = (samples["ball"][10][0], 0.0, 0.0, 0.0, 0.0)  # zero quaternion
    path = tmp_path / "q.mcap"
    write_pose_mcap(path, samples, s.actions)
    result = load(path)
    np.testing.assert_allclose(result.observations["ang"], s.expected()["ang"], atol=1e-9)
    assert any(
        w.startswith("robot: ") and "not unit length" in w for w in map(str, result.warnings)
    )
    assert any(
        "ball: 1 pose(s) with a zero quaternion dropped" in w for w in map(str, result.warnings)
    )


def test_objects_appearing_and_vanishing_mid_run_are_gaps(tmp_path: Path) -> None:
    s = Synth(seed=12, seconds=8)
    samples = synth_samples(s)
    samples["ball"] = [r for r in samples["ball"] if r[0] >= 3 * NS]  # appears at 3 s
    samples["rover"] = [r for r in samples["rover"] if not 2 * NS < r[0] < 5 * NS]  # away 2..5 s
    path = tmp_path / "gaps.mcap"
    write_pose_mcap(path, samples, s.actions)
    result = load(path)
    obs = result.observations
    assert sorted(obs.loc[obs.object == "ball", "step"]) == [3, 4, 5, 6, 7]
    assert sorted(obs.loc[obs.object == "rover", "step"]) == [0, 1, 2, 5, 6, 7]
    assert result.gaps == 3 + 2
    assert result.examples == {"ball": 4, "box_a": 7, "rover": 4}
    assert any(w.startswith("ball: missing at 3 of 8 steps") for w in map(str, result.warnings))
    assert any(w.startswith("rover: missing at 2 of 8 steps") for w in map(str, result.warnings))
    kept = obs.merge(s.expected(), on=["step", "object"])
    np.testing.assert_allclose(kept["dist_x"], kept["dist_y"], atol=1e-9)


def test_interpolation_does_not_bridge_a_hole(tmp_path: Path) -> None:
    s = Synth(seed=13, seconds=3)
    samples = synth_samples(s)
    # keep one sample 0.1 s after the step-1 start and none for 1 s before it
    samples["box_a"] = [r for r in samples["box_a"] if not 0 < r[0] < NS + NS // 10 - 1]
    path = tmp_path / "hole.mcap"
    write_pose_mcap(path, samples, s.actions)
    result = load(path, build_mapping(max_age=0.15))
    assert 1 in result.observations.loc[result.observations.object == "box_a", "step"].tolist()
    assert result.gaps == 0


def test_object_topic_with_no_messages_is_never_seen(tmp_path: Path) -> None:
    s = Synth(seed=14, seconds=3)
    samples = synth_samples(s)
    samples["ball"] = []
    path = tmp_path / "never.mcap"
    write_pose_mcap(path, samples, s.actions)
    result = load(path)
    assert "ball" not in set(result.observations["object"])
    assert any(
        w == "ball: never seen (no valid pose in the log)" for w in map(str, result.warnings)
    )


def test_other_encodings_through_the_same_checks(tmp_path: Path) -> None:
    s = Synth(seed=15, seconds=2)
    path = tmp_path / "r1.mcap"
    write_mcap_raw(s, path, "ros1")
    expect_error(
        path,
        build_mapping(robot_topic="/robot_pose", objects=("/objects2d/*",)),
        match="no actions",
    )


# ---------------------------------------------------------------- CLI: exit 2, nothing half-written


def test_cli_bad_input_exits_2_with_one_line(tmp_path: Path, good_mcap) -> None:
    path, _ = good_mcap
    data = bytearray(path.read_bytes())
    data[len(data) // 3 : len(data) // 3 + 16] = bytes(16)  # damaged chunk
    path.write_bytes(bytes(data))
    out = tmp_path / "o" / "trace.parquet"
    out.parent.mkdir()
    proc = run_cli("convert", str(path), "-o", str(out))
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {path}: ")
    assert "Traceback" not in proc.stderr
    assert list(out.parent.iterdir()) == []


def test_cli_missing_topic_exits_2(good_mcap) -> None:
    path, _ = good_mcap
    proc = run_cli("inspect", str(path), "--robot-topic", "/nope")
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "/nope" in proc.stderr


def test_objects_glob_names_all_bodies(good_mcap) -> None:
    path, _ = good_mcap
    assert sorted(load(path).resolved["objects"]) == sorted(OBJECTS)
