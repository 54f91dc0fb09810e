"""Logs written with the Foxglove SDK and with ``mcap`` + ``mcap-protobuf-support``:
Foxglove's schemas (FrameTransforms as tf, PoseInFrame, PosesInFrame, SceneUpdate
entities) in protobuf and JSON, actions and the bumper on JSON channels with the
writer's own schemas, read through a mapping into the examples the analytic
trajectories give."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from mcap.writer import Writer as McapWriter

from ermtrace.errors import InputError
from ermtrace.ingest import build_mapping, inspect, load, messages
from ermtrace.ingest.mapping import LogMapping
from ermtrace.ingest.readers.mcap import McapSource

from .foxglove_logs import (
    BUMPER_AT,
    POSES_ORDER,
    VARIANTS,
    write_foxglove_mcap,
    write_protobuf_mcap,
)
from .synth import NS, OBJECTS, Synth, quat
from .test_foreign_logs import assert_matches

ACTIONS = {"action_topic": "/planner/action", "action_field": "label"}
BUMPER = {"bumper_topic": "/safety/contact", "bumper_field": "pressed"}
POSES = {
    "tf": {"robot_frame": "base_link"},
    "pose": {"robot_topic": "/learner/pose", "objects": ("/tracked/*/pose",)},
    "poses": {
        "robot_topic": "/learner/pose",
        "objects": ("/tracked",),
        "renames": {f"tracked/{i}": n for i, n in enumerate(POSES_ORDER)},
    },
    "scene": {"robot_topic": "/learner/pose", "objects": ("/scene",)},
}


def mapping(variant: str, **extra: object) -> LogMapping:
    return build_mapping(**POSES[variant], **ACTIONS, **BUMPER, **extra)


def interrupted_steps(s: Synth) -> list[int]:
    """The steps during which the bumper read pressed (independently of ermtrace)."""
    starts = [t for t, _ in s.actions]
    return sorted({max(i for i, t0 in enumerate(starts) if t0 <= t) for t in BUMPER_AT})


@pytest.mark.parametrize("variant", VARIANTS)
def test_sdk_log_gives_the_trajectories_examples(tmp_path: Path, variant: str) -> None:
    s = Synth(seed=21)
    path = tmp_path / "run.mcap"
    write_foxglove_mcap(s, path, variant)
    result = load(path, mapping(variant))
    assert_matches(result, s)
    obs = result.observations
    hit = sorted(obs.loc[obs["interrupted"], "step"].unique().tolist())
    assert hit == interrupted_steps(s) == [2, 5]
    assert not [w for w in result.warnings if w.kind.value == "never_seen"]


def test_sdk_tf_static_box_holds_for_all_time(tmp_path: Path) -> None:
    """box_a is published once on /tf_static, stamped 0: it is at every step, as a ROS
    static transform is."""
    s = Synth(seed=22)
    path = tmp_path / "run.mcap"
    write_foxglove_mcap(s, path, "tf")
    result = load(path, mapping("tf"))
    box = result.observations[result.observations["object"] == "box_a"]
    assert box["step"].tolist() == list(range(len(s.actions)))
    assert result.resolved["static"] == ["box_a"]


@pytest.mark.parametrize("variant", VARIANTS)
def test_inspect_names_the_pose_topics_and_frames(tmp_path: Path, variant: str) -> None:
    path = tmp_path / "run.mcap"
    write_foxglove_mcap(Synth(seed=23), path, variant)
    ins = inspect(path, mapping(variant))
    d = ins.discovery
    assert d is not None
    cands = d.roles["robot"].candidates
    if variant == "tf":
        edges = {(e.parent, e.child, e.static) for e in d.frames}
        assert edges == {
            ("world", "base_link", False),
            ("world", "ball", False),
            ("world", "rover", False),
            ("world", "box_a", True),
        }
        assert "tf frame base_link" in cands
    else:
        for t in [
            "/learner/pose",
            *([f"/tracked/{n}/pose" for n in OBJECTS] * (variant == "pose")),
        ]:
            assert t in cands
        # a topic of many bodies (PosesInFrame, SceneUpdate) is never the robot
        assert {"/tracked", "/scene"}.isdisjoint(cands)
    assert d.roles["actions"].chosen == "/planner/action"
    labels = d.roles["actions"].detail["labels"]["/planner/action"]
    assert set(labels) <= {"left", "straight", "right"} and sum(labels.values()) == 8


def test_mcap_protobuf_writer(tmp_path: Path) -> None:
    """A second writer: ``mcap``'s Writer with ``mcap-protobuf-support``'s schemas; the
    actions in ``data`` of a JSON channel without a schema (the default action_field)."""
    s = Synth(seed=24)
    path = tmp_path / "run.mcap"
    write_protobuf_mcap(s, path)
    result = load(path, build_mapping(**POSES["pose"], action_topic="/planner/action"))
    assert_matches(result, s)


def write_json_foxglove(s: Synth, path: Path) -> None:
    """Foxglove's schemas in JSON (``jsonschema`` schemas, time as ``sec``/``nsec``):
    every body a FrameTransform in one FrameTransforms on /tf, the robot also a
    PoseInFrame on /learner/pose; the actions ``{"data": ...}``."""
    with path.open("wb") as f:
        w = McapWriter(f)
        w.start()
        ids = {
            n: w.register_schema(n, "jsonschema", b"{}")
            for n in ("foxglove.FrameTransforms", "foxglove.PoseInFrame")
        }
        tf = w.register_channel("/tf", "json", ids["foxglove.FrameTransforms"])
        robot = w.register_channel("/learner/pose", "json", ids["foxglove.PoseInFrame"])
        act = w.register_channel(
            "/planner/action", "json", w.register_schema("Act", "jsonschema", b"{}")
        )
        starts = dict(s.actions)

        def pose(x: float, y: float, yaw: float) -> dict[str, object]:
            qx, qy, qz, qw = quat(yaw)
            return {
                "position": {"x": x, "y": y, "z": 0},
                "orientation": {"x": qx, "y": qy, "z": qz, "w": qw},
            }

        for t in s.sample_ns.tolist():
            ts = {"sec": t // NS, "nsec": t % NS}
            trs = []
            for body in OBJECTS:
                p = pose(*s.pose(body, t))
                trs.append(
                    {
                        "timestamp": ts,
                        "parent_frame_id": "world",
                        "child_frame_id": body,
                        "translation": p["position"],
                        "rotation": p["orientation"],
                    }
                )
            w.add_message(
                tf, log_time=t, publish_time=t, data=json.dumps({"transforms": trs}).encode()
            )
            msg = {"timestamp": ts, "frame_id": "world", "pose": pose(*s.pose("robot", t))}
            w.add_message(robot, log_time=t, publish_time=t, data=json.dumps(msg).encode())
            if t in starts:
                w.add_message(
                    act, log_time=t, publish_time=t, data=json.dumps({"data": starts[t]}).encode()
                )
        w.finish()


def test_json_encoded_foxglove_schemas(tmp_path: Path) -> None:
    s = Synth(seed=25)
    path = tmp_path / "run.mcap"
    write_json_foxglove(s, path)
    m = build_mapping(
        robot_topic="/learner/pose", object_frames=("*",), action_topic="/planner/action"
    )
    result = load(path, m)
    assert_matches(result, s)


def test_header_stamps_or_recording_times(tmp_path: Path) -> None:
    """Foxglove's ``timestamp`` is read as a header stamp; ``stamp = "log"`` (no header
    stamps) takes the recording time instead."""
    s = Synth(seed=26)
    path = tmp_path / "run.mcap"
    write_foxglove_mcap(s, path, "pose", bumper=False)
    with McapSource(path) as src:
        msg = list(next(iter(src.batches({"/learner/pose"}))).decoded())[3]
    stamped = messages.pose_samples(msg, "foxglove.PoseInFrame", 10**12, use_header=True)
    logged = messages.pose_samples(msg, "foxglove.PoseInFrame", 10**12, use_header=False)
    assert (stamped[0].t, logged[0].t) == (int(s.sample_ns[3]), 10**12)
    x, y, yaw = s.pose("robot", int(s.sample_ns[3]))
    np.testing.assert_allclose([logged[0].x, logged[0].y, logged[0].yaw], [x, y, yaw], atol=1e-12)


def test_action_field_missing_from_the_messages(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    write_foxglove_mcap(Synth(seed=27), path, "pose", bumper=False)
    m = build_mapping(**POSES["pose"], action_topic="/planner/action")  # default field: data
    with pytest.raises(InputError, match=r"no field 'data'.*action_field names the field"):
        load(path, m)


def test_bumper_field_missing_from_the_messages(tmp_path: Path) -> None:
    """A protobuf channel of any schema may be the bumper; one without the field says so."""
    path = tmp_path / "run.mcap"
    write_foxglove_mcap(Synth(seed=28), path, "pose", bumper=False)
    m = build_mapping(**POSES["pose"], **ACTIONS, bumper_topic="/learner/pose")
    with pytest.raises(InputError, match=r"/learner/pose.*no field 'data'.*bumper_field"):
        load(path, m)


@pytest.mark.parametrize("bad", ["", "a b", "1x", "a..b"])
def test_action_field_must_be_a_field_name(bad: str) -> None:
    with pytest.raises(InputError, match="action_field must be a field name"):
        build_mapping(action_field=bad)


def test_single_frame_transform_and_the_parent_filter() -> None:
    """``foxglove.FrameTransform`` (one a message, as ``FrameTransformChannel`` writes
    it) is tf as FrameTransforms is; ``parent`` keeps the transforms under that frame."""

    def ns(**kw: object) -> SimpleNamespace:
        return SimpleNamespace(**kw)

    def tr(parent: str, child: str, x: float, yaw: float) -> SimpleNamespace:
        qx, qy, qz, qw = quat(yaw)
        return ns(
            timestamp=ns(sec=3, nsec=7),
            parent_frame_id=parent,
            child_frame_id=child,
            translation=ns(x=x, y=-x, z=0.0),
            rotation=ns(x=qx, y=qy, z=qz, w=qw),
        )

    (one,) = messages.pose_samples(tr("/world", "cart", 1.5, 0.4), "foxglove.FrameTransform", 0)
    assert (one.frame, one.parent, one.t) == ("cart", "world", 3 * NS + 7)
    np.testing.assert_allclose([one.x, one.y, one.yaw, one.quat_norm], [1.5, -1.5, 0.4, 1.0])
    both = ns(transforms=[tr("world", "a", 1.0, 0.0), tr("odom", "b", 2.0, 0.0)])
    kept = messages.pose_samples(both, "foxglove.FrameTransforms", 0, parent="world")
    assert [s.frame for s in kept] == ["a"]
    assert {"foxglove.FrameTransform", "foxglove.FrameTransforms"} <= messages.TF_TYPES
