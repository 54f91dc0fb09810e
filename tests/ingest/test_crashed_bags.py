"""ROS 2 recordings left by a recorder that was killed, and bags with a type rosbags
cannot parse.

A killed ``ros2 bag record`` leaves its ``.db3`` files without ``metadata.yaml`` (and,
killed before closing, without the database's own copy of it). Such recordings are
written here with rosbags' Writer, then ``metadata.yaml`` is deleted; a split bag is made
by copying the rows of one written database into three ``<name>_N.db3`` files with the
same sqlite schema (rosbags' Writer does not split), as schema version 4 (message
definitions in the database, ROS 2 Iron and later) and version 3 (none: Humble, so
rosbags' standard types). Each must read as the intact bag does, and as ``synth``'s
analytic trajectories say, with a warning that the metadata was missing.
"""

from __future__ import annotations

import shutil
import sqlite3
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from ruamel.yaml import YAML

from ermtrace.errors import InputError
from ermtrace.ingest import IngestResult, WarningKind, build_mapping, inspect, load
from ermtrace.ingest.detect import detect_format

from .synth import NS, Synth, write_ros2_odom_bag

SAMPLE = Path(__file__).parents[2] / "sample_logs" / "4b4r-ros2-sqlite3"
MISSING = "metadata.yaml is missing"
LAB = {
    "robot_topic": "/amcl_pose",
    "objects": ("/tracker/*/odom",),
    "cmd_vel_topic": "/cmd_vel",
    "dead_band": 0.1,
    "step_period": 1.0,
}


def texts(result: IngestResult) -> list[str]:
    """The warnings' text; each of this module's own warnings also checked for its kind."""
    for w in result.warnings:
        if MISSING in str(w):
            assert w.kind is WarningKind.MISSING_METADATA
        if "cannot be parsed" in str(w):
            assert w.kind is WarningKind.UNREADABLE_TOPIC
    return [str(w) for w in result.warnings]


def assert_matches(obs: pd.DataFrame, synth: Synth) -> None:
    want = synth.expected()
    assert obs["step"].tolist() == want["step"].tolist()
    assert obs["object"].tolist() == want["object"].tolist()
    np.testing.assert_allclose(obs["dist"], want["dist"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(obs["ang"], want["ang"], rtol=0, atol=1e-9)
    assert obs["action"].tolist() == want["action"].tolist()


def split_db3(db: Path, folder: Path, parts: int, schema: int) -> list[Path]:
    """Copy ``db``'s rows into ``parts`` databases ``<name>_0.db3 ...`` in ``folder``, each
    with ``db``'s own tables (every topic, definition and schema row; a consecutive run of
    the messages by id), as rosbag2 splits a recording. ``schema=3`` drops the message
    definitions and records schema version 3, as ROS 2 Humble writes; no file keeps the
    ``metadata`` table's rows (a recorder killed before closing never writes them)."""
    src = sqlite3.connect(db)
    tables = [
        (name, sql)
        for name, sql in src.execute(
            "SELECT name, sql FROM sqlite_master WHERE type = 'table' AND sql IS NOT NULL"
        )
        if not (schema < 4 and name == "message_definitions")
    ]
    ids = [i for (i,) in src.execute("SELECT id FROM messages ORDER BY id")]
    bounds = np.array_split(np.array(ids), parts)
    stem = folder.name
    out = []
    for k, chunk in enumerate(bounds):
        path = folder / f"{stem}_{k}.db3"
        dst = sqlite3.connect(path)
        for name, sql in tables:
            dst.execute(sql)
            if name == "metadata":
                continue
            rows = src.execute(
                f"SELECT * FROM {name} WHERE id BETWEEN ? AND ?"
                if name == "messages"
                else f"SELECT * FROM {name}",
                (int(chunk[0]), int(chunk[-1])) if name == "messages" else (),
            ).fetchall()
            if rows:
                marks = ",".join("?" * len(rows[0]))
                dst.executemany(f"INSERT INTO {name} VALUES ({marks})", rows)
        if schema < 4:
            dst.execute("UPDATE schema SET schema_version = ?", (schema,))
        dst.commit()
        dst.close()
        out.append(path)
    src.close()
    return out


def test_sample_bag_without_metadata_yaml(tmp_path: Path) -> None:
    """The shipped simgen bag with metadata.yaml deleted: the directory and its bare .db3
    read as the intact bag (simgen's metadata from the database's own copy)."""
    intact = load(SAMPLE)
    bag = tmp_path / "run"
    shutil.copytree(SAMPLE, bag)
    (bag / "metadata.yaml").unlink()
    db = next(bag.glob("*.db3"))
    for path in (bag, db):
        assert detect_format(path) == "ros2bag"
        got = load(path)
        pd.testing.assert_frame_equal(got.observations, intact.observations)
        assert got.behaviours == intact.behaviours and got.behaviours
        assert got.metadata == intact.metadata
        assert got.test_set is not None
        pd.testing.assert_frame_equal(got.test_set, intact.test_set)
        assert got.source["format"] == "ros2bag"
        assert [w for w in texts(got) if MISSING in w] == [
            w for w in texts(got) if "database's own copy" in w
        ]
        assert len([w for w in texts(got) if MISSING in w]) == 1
        assert [w for w in texts(got) if MISSING not in w] == texts(intact)


def test_killed_recorder_loses_only_the_custom_data(tmp_path: Path) -> None:
    """Without metadata.yaml and without the database's copy of it, the observations are
    still the intact bag's; simgen's behaviour labels (in custom_data) are lost, and the
    warning says so."""
    intact = load(SAMPLE)
    bag = tmp_path / "run"
    shutil.copytree(SAMPLE, bag)
    (bag / "metadata.yaml").unlink()
    db = next(bag.glob("*.db3"))
    with sqlite3.connect(db) as con:
        con.execute("DELETE FROM metadata")
    got = load(db)
    cols = ["step", "object", "dist", "ang", "action", "interrupted"]
    pd.testing.assert_frame_equal(got.observations[cols], intact.observations[cols])
    assert not got.behaviours and "behaviour" not in got.observations
    assert any(
        MISSING in w and "custom data (e.g. simgen's metadata) lost" in w for w in texts(got)
    )


def test_bare_db3_of_a_lab_bag(tmp_path: Path) -> None:
    """A lab bag (rosbags' Writer, its own topic names) whose metadata.yaml is deleted
    gives the observations computed from the trajectories; inspect shows the warning."""
    s = Synth(seed=21, seconds=4)
    bag = tmp_path / "lab_run"
    write_ros2_odom_bag(s, bag, storage="sqlite3", image_side=8)
    (bag / "metadata.yaml").unlink()
    (db,) = bag.glob("*.db3")
    mapping = build_mapping(**LAB)
    result = load(bag, mapping)
    assert_matches(result.observations, s)
    assert any(MISSING in w for w in texts(result))
    seen = inspect(db, mapping)
    assert seen.problems == [] and seen.result is not None
    assert_matches(seen.result.observations, s)
    assert any(MISSING in w for w in texts(seen.result))


@pytest.mark.parametrize("schema", [4, 3])
def test_split_bag_without_metadata_yaml(tmp_path: Path, schema: int) -> None:
    s = Synth(seed=22, seconds=5)
    whole = tmp_path / "whole"
    write_ros2_odom_bag(s, whole, storage="sqlite3", image_side=8)
    mapping = build_mapping(**LAB)
    intact = load(whole, mapping)
    folder = tmp_path / "lab_run"
    folder.mkdir()
    (db,) = whole.glob("*.db3")
    files = split_db3(db, folder, 3, schema)
    with sqlite3.connect(files[1]) as con:  # each part holds a part of the recording
        (n,) = con.execute("SELECT count(*) FROM messages").fetchone()
        (lo,) = con.execute("SELECT min(timestamp) FROM messages").fetchone()
    assert n > 0 and lo > 0
    assert detect_format(folder) == "ros2bag"
    result = load(folder, mapping)
    assert_matches(result.observations, s)
    pd.testing.assert_frame_equal(result.observations, intact.observations)
    (warning,) = [w for w in texts(result) if MISSING in w]
    assert "lab_run_0.db3, lab_run_1.db3, lab_run_2.db3" in warning
    counts = {t.topic: t.count for t in result.topics}
    assert counts == {t.topic: t.count for t in intact.topics}
    assert result.time_span == intact.time_span


def test_split_files_are_read_in_split_order(tmp_path: Path) -> None:
    """``_10`` comes after ``_9`` (not between ``_1`` and ``_2``): the warning lists the
    files as rosbag2 numbered them."""
    s = Synth(seed=23, seconds=3)
    whole = tmp_path / "whole"
    write_ros2_odom_bag(s, whole, storage="sqlite3", image_side=0)
    folder = tmp_path / "r"
    folder.mkdir()
    split_db3(next(whole.glob("*.db3")), folder, 11, 4)
    result = load(folder, build_mapping(**LAB))
    assert_matches(result.observations, s)
    (warning,) = [w for w in texts(result) if MISSING in w]
    assert ", ".join(f"r_{k}.db3" for k in range(11)) in warning


def test_folder_without_bag_files_is_refused(tmp_path: Path) -> None:
    (tmp_path / "notes.txt").write_text("x")
    with pytest.raises(InputError, match=r"no metadata\.yaml, no \.db3 file"):
        detect_format(tmp_path)


SERVICE_TOPIC = "/add_two_ints/_service_event"
SERVICE_TYPE = "example_interfaces/srv/AddTwoInts_Event"
SRV_TEXT = "int64 a\nint64 b\n---\nint64 sum\n"  # a .srv, not a .msg


def add_topic(bag: Path, topic: str, msgtype: str, msgdef: str, count: int = 3) -> None:
    """Add a topic with its own definition to a sqlite3 bag written by rosbags: written by
    rosbags' Writer into a second bag, whose rows (topic, definition, messages) and
    metadata.yaml entry are then copied into ``bag``."""
    extra = bag.with_name(bag.name + "_extra")
    with Writer2(extra, version=9, storage_plugin=StoragePlugin.SQLITE3) as w:
        conn = w.add_connection(topic, msgtype, msgdef=msgdef, rihs01="RIHS01_" + "ab" * 32)
        for k in range(count):
            w.write(conn, k * NS, b"\x00\x01\x00\x00" + bytes(40))
    (db,) = bag.glob("*.db3")
    (sdb,) = extra.glob("*.db3")
    with sqlite3.connect(db) as con:
        con.execute("ATTACH DATABASE ? AS extra", (str(sdb),))
        (tid,) = con.execute("SELECT max(id) + 1 FROM topics").fetchone()
        con.execute(
            "INSERT INTO topics SELECT ?, name, type, serialization_format, "
            "offered_qos_profiles, type_description_hash FROM extra.topics",
            (tid,),
        )
        con.execute(
            "INSERT INTO message_definitions (topic_type, encoding, encoded_message_definition, "
            "type_description_hash) SELECT topic_type, encoding, encoded_message_definition, "
            "type_description_hash FROM extra.message_definitions"
        )
        con.execute(
            "INSERT INTO messages (topic_id, timestamp, data) "
            "SELECT ?, timestamp, data FROM extra.messages",
            (tid,),
        )
    yaml = YAML(typ="safe")
    meta = yaml.load((bag / "metadata.yaml").read_text())
    info = meta["rosbag2_bagfile_information"]
    more = yaml.load((extra / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    info["topics_with_message_count"] += more["topics_with_message_count"]
    info["message_count"] += more["message_count"]
    with (bag / "metadata.yaml").open("w") as f:
        yaml.dump(meta, f)
    shutil.rmtree(extra)


def test_unparseable_type_is_skipped_with_a_warning(tmp_path: Path) -> None:
    """A bag with a service-event topic whose definition rosbags cannot parse (refused
    whole before: ``corrupt or unreadable ROS 2 bag (... Could not parse ...)``)."""
    s = Synth(seed=24, seconds=4)
    bag = tmp_path / "lab_run"
    write_ros2_odom_bag(s, bag, storage="sqlite3", image_side=0)
    add_topic(bag, SERVICE_TOPIC, SERVICE_TYPE, SRV_TEXT)
    mapping = build_mapping(**LAB)
    result = load(bag, mapping)
    assert_matches(result.observations, s)
    (skipped,) = texts(result)
    assert skipped.startswith(
        f"topic {SERVICE_TOPIC} skipped: its type {SERVICE_TYPE} cannot be parsed ("
    )
    listed = {t.topic: t for t in result.topics}
    assert listed[SERVICE_TOPIC].count == 3 and listed[SERVICE_TOPIC].encoding == "unparsed"
    seen = inspect(bag, mapping)
    assert seen.problems == [] and seen.discovery is not None
    assert any(t.topic == SERVICE_TOPIC for t in seen.discovery.topics)  # never decoded


def test_unparseable_type_is_an_error_when_mapped(tmp_path: Path) -> None:
    """The robot's pose on a topic whose PoseStamped definition does not parse: an error
    naming the topic and its type, not a skip."""
    s = Synth(seed=25, seconds=3)
    bag = tmp_path / "lab_run"
    write_ros2_odom_bag(s, bag, storage="sqlite3", image_side=0)
    add_topic(bag, "/truth", "geometry_msgs/msg/PoseStamped", "std_msgs/Header header\n---\n")
    (skipped,) = texts(load(bag, build_mapping(**LAB)))  # unmapped: skipped
    assert skipped.startswith("topic /truth skipped: its type geometry_msgs/msg/PoseStamped")
    with pytest.raises(
        InputError, match="topic /truth: its type geometry_msgs/msg/PoseStamped cannot be parsed"
    ):
        load(bag, build_mapping(**{**LAB, "robot_topic": "/truth"}))
