"""Warnings as typed records: every emitter gives its kind, and code decides by kind.

The read summary of an error raised after reading once chose the warning to cite by
matching words in the text ("cut short", "truncat", "lost", ...); ``--strict`` refused
every warning. Both now decide by :class:`WarningKind`, whatever the message says, and
these tests fail if matching words comes back.
"""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ermtrace.errors import InputError
from ermtrace.ingest import (
    IngestResult,
    IngestWarning,
    LogMapping,
    WarningKind,
    build_mapping,
    load,
)
from ermtrace.ingest import warning as warning_module
from ermtrace.ingest.actions import actions_from_labels, announced_actions_missing
from ermtrace.ingest.clean import clean_samples, poses_frame
from ermtrace.ingest.cmdvel import segment
from ermtrace.ingest.readers import tabular
from ermtrace.ingest.readers.base import TopicInfo
from ermtrace.ingest.result import from_observations, from_trace
from ermtrace.ingest.samples import NS, Samples
from ermtrace.ingest.steps import observe
from ermtrace.ingest.tf import Tree, resolve_tree
from ermtrace.ingest.topics import plan_topics

from .synth import Synth
from .test_steps import trace_of
from .test_tabular import poses_csv

OLD_WORDS = ("cut short", "truncat", "damaged", "lost", "skipped")


def kinds_of(ws: list[IngestWarning]) -> list[tuple[WarningKind, str]]:
    return [(w.kind, w.message) for w in ws]


def emitted() -> list[IngestWarning]:
    """A warning from every emitter of ingest, through its own code."""
    out: list[IngestWarning] = []
    # clean: NaN, zero quaternion, another length, backwards, duplicate; zero stamps
    t = np.array([3, 1, 2, 2, 4, 5], dtype=np.int64) * NS
    x = np.array([0.0, 1.0, 2.0, 2.0, np.nan, 5.0])
    norm = np.array([1.0, 1.0, 1.0, 1.0, 1.0, 0.0])
    norm[0] = 1.5
    clean_samples("box", t, x, x.copy(), np.zeros(6), norm, out)
    zero = Samples()  # header stamps all zero, recording times set
    n = np.zeros(2)
    zero.add_arrays(np.zeros(2, np.int64), np.array([1, 2]), np.zeros(2, np.int64), n, n, n, n + 1)
    poses_frame({"ball": zero}, LogMapping(), Path("log"), out)
    # actions: unused [actions] label, backwards, shared start
    mapping = LogMapping(actions={"forward": "straight"})
    actions_from_labels([(2, "left"), (1, "right"), (1, "left")], Path("log"), out, mapping=mapping)
    # cmd_vel: backwards, NaN; a one-command blip merged
    twists = [(int(k * 0.1 * NS), 0.3, 0.0) for k in range(40)]
    twists += [(int((4 + k * 0.1) * NS), 0.3, 0.5) for k in range(10)]
    twists += [(int((5 + k * 0.1) * NS), 0.3, 0.0) for k in range(20)]
    twists[3], twists[4] = twists[4], twists[3]
    twists.append((int(9 * NS), float("nan"), 0.0))
    out += segment(twists, LogMapping()).warnings
    blip = [(int(k * 0.1 * NS), 0.3, 0.0) for k in range(20)] + [(2 * NS + 1, 0.3, 0.5)]
    blip += [(int((2.1 + k * 0.1) * NS), 0.3, 0.0) for k in range(20)]
    out += segment(blip, LogMapping(step_period=1.0)).warnings
    # steps: never seen, robot gap, object gap, no overlap, no steps
    tr = trace_of({"robot": [(0, 0, 0, 0), (1, 1, 0, 0)], "box": [(0, 2, 0, 0)]}, [0, 1, 2])
    tr.expected_objects = ["robot", "box", "crate"]
    out += observe(tr, 0.2).warnings
    out += observe(trace_of({"robot": [(50, 0, 0, 0)]}, [0, 1]), 0.2).warnings
    out += observe(trace_of({"robot": [(0, 0, 0, 0)]}, []), 0.2).warnings
    # topics: actions from cmd_vel, Bool topics unused, a named bumper missing
    topics = [
        TopicInfo("/robot/pose", "geometry_msgs/msg/PoseStamped", 1, "cdr"),
        TopicInfo("/robot/cmd_vel", "geometry_msgs/msg/Twist", 1, "cdr"),
        TopicInfo("/base/bump", "std_msgs/msg/Bool", 1, "cdr"),
    ]
    out += plan_topics(LogMapping(objects=()), topics).warnings
    out += plan_topics(LogMapping(objects=(), bumper_topic="/b"), topics).warnings
    # tf: a frame with two parents, a frame not under the world
    tree = Tree()
    for parent, child, count in (("world", "base", 2), ("odom", "base", 1), ("base", "laser", 1)):
        for k in range(count):
            tree.add(parent, child, False, k, k, 0.0, 0.0, 0.0, 1.0)
    out += resolve_tree(tree, None, None, "world", NS, "robot").warnings
    # the result: actions announced but not read, labels missing and unused
    cut = announced_actions_missing({"actions": 5, "generator": "simgen"}, 3)
    assert cut is not None
    out.append(cut)
    tr = trace_of({"robot": [(0, 0, 0, 0), (1, 0, 0, 0)], "box": [(0, 1, 0, 0), (1, 1, 0, 0)],
                   "ball": [(0, 2, 0, 0), (1, 2, 0, 0)]}, [0, 1])  # fmt: skip
    labels = LogMapping(behaviours={"box": "static", "ghost": "moving"})
    out += from_trace(tr, labels, {"path": "log"}, None).warnings
    # tables
    obs = pd.DataFrame({"step": [0, 0, 2], "object": ["a", "b", "a"], "dist": [1.0] * 3,
                        "ang": [0.0] * 3, "action": ["left"] * 3, "interrupted": [False] * 3})  # fmt: skip
    out += from_observations(obs, [], {}, None, LogMapping(), {"path": "o.csv"}).warnings
    rows = pd.DataFrame({"step": [0, 0, 1, 1], "object": ["a", "a", "b", "a"],
                         "dist": [1.0, 1.0, np.nan, 1.0], "ang": [0.0, 0.0, 0.0, 200.0],
                         "action": ["left"] * 4})  # fmt: skip
    out += tabular.observations_from_table(Path("o.csv"), rows, LogMapping())[1]
    return out


def test_every_emitted_warning_has_its_kind(tmp_path: Path) -> None:
    got = emitted()
    by_text = {w.message: w.kind for w in got}
    expected = {
        "box: 1 pose(s) with NaN/inf values dropped": WarningKind.DROPPED,
        "box: 1 pose(s) with a zero quaternion dropped": WarningKind.DROPPED,
        "box: 1 duplicate timestamp(s); the last sample of each kept": WarningKind.DROPPED,
        "box: time goes backwards 1 time(s); samples sorted by time": WarningKind.CLOCK,
        "ball: header stamps are all zero; recording times used": WarningKind.CLOCK,
        "[actions] labels never seen on actions: forward": WarningKind.UNUSED_MAPPING,
        "actions: time goes backwards 1 time(s); actions sorted by time": WarningKind.CLOCK,
        "actions: 1 action(s) share a start time with a later one; the last kept": (
            WarningKind.DROPPED
        ),
        "cmd_vel: time goes backwards; commands sorted by time": WarningKind.CLOCK,
        "cmd_vel: 1 command(s) with NaN/inf dropped": WarningKind.DROPPED,
        "crate: never seen (no valid pose in the log)": WarningKind.NEVER_SEEN,
        "no actions: the log has no steps, so no observations": WarningKind.NO_STEPS,
        "no /robot/action: actions discretised from /robot/cmd_vel": WarningKind.MISSING_TOPIC,
        "no behaviour label for: ball": WarningKind.UNLABELLED,
        "3 (object, step) pair(s) absent from the table": WarningKind.GAP,
        "1 observation(s) with NaN/inf dist or ang dropped": WarningKind.DROPPED,
        "1 duplicate (step, object) row(s); the last of each kept": WarningKind.DROPPED,
        "ang outside (-180, 180] wrapped": WarningKind.REPAIRED,
    }
    for text, kind in expected.items():
        assert by_text.get(text) == kind, (text, kinds_of(got))
    starts = {
        "box: 1 quaternion(s) not unit length": WarningKind.REPAIRED,
        "cmd_vel: 1 run(s) of one action shorter than min_step": WarningKind.SEGMENTATION,
        "robot: pose missing at 1 of 3 steps": WarningKind.GAP,
        "robot: pose missing at 2 of 2 steps": WarningKind.GAP,
        "box: missing at 2 of 3 steps": WarningKind.GAP,
        "action times (0.000..1.000 s) and robot pose times": WarningKind.CLOCK,
        "bumper topic /b is not in the log": WarningKind.MISSING_TOPIC,
        "no bumper: /robot/bumper is not in the log": WarningKind.UNUSED_TOPIC,
        "tf: frame 'base' has several parents": WarningKind.UNUSED_TOPIC,
        "tf: frames not relative to 'world' ignored: laser": WarningKind.UNUSED_TOPIC,
        "the log's metadata announces 5 actions": WarningKind.TRUNCATED,
        "behaviour labels for objects not in the log ignored: ghost": WarningKind.UNUSED_MAPPING,
    }
    for start, kind in starts.items():
        hits = {w.kind for w in got if w.message.startswith(start)}
        assert hits == {kind}, (start, kinds_of(got))
    # the readers' and tables' own warnings, through load
    s = Synth(seed=41, seconds=3)
    poses_csv(s, tmp_path / "p.csv")
    df = pd.read_csv(tmp_path / "p.csv")
    df.loc[len(df)] = {"t": 0.5, "object": "box_a", "x": np.nan, "y": 0.0, "yaw": 9.0}
    df.loc[3, "yaw"] = 9.0
    df.to_csv(tmp_path / "p.csv", index=False)
    table = load(tmp_path / "p.csv").warnings
    assert (WarningKind.DROPPED, "1 row(s) with an object but no x dropped") in kinds_of(table)
    assert (WarningKind.UNITS, "yaw has values beyond ±2π: the poses shape expects radians") in (
        kinds_of(table)
    )
    sample = Path(__file__).resolve().parents[2] / "sample_logs" / "4b4r-cdr.mcap"
    data = sample.read_bytes()
    (tmp_path / "cut.mcap").write_bytes(data[: len(data) * 3 // 4])
    cut = load(tmp_path / "cut.mcap").warnings
    assert cut[0].kind is WarningKind.TRUNCATED and cut[0].message.startswith("MCAP is cut short")
    # a ROS 2 bag without its metadata.yaml, and one of its topics of a type that cannot
    # be parsed (tests/ingest/test_crashed_bags.py builds such a topic)
    from .test_crashed_bags import SAMPLE as ROS2_SAMPLE
    from .test_crashed_bags import SERVICE_TOPIC, SERVICE_TYPE, SRV_TEXT, add_topic

    bag = tmp_path / "bag"
    shutil.copytree(ROS2_SAMPLE, bag)
    add_topic(bag, SERVICE_TOPIC, SERVICE_TYPE, SRV_TEXT)
    (bag / "metadata.yaml").unlink()
    crashed = load(bag).warnings
    assert [w.kind for w in crashed] == [
        WarningKind.MISSING_METADATA,
        WarningKind.UNREADABLE_TOPIC,
    ]
    assert crashed[1].source == SERVICE_TOPIC
    # a log where nothing names the robot: the body driven by the labels is taken
    from .robotlogs import DrivenRun, write_pose_topics_bag

    driven = tmp_path / "driven.bag"
    write_pose_topics_bag(
        DrivenRun(n_actions=12), driven, {"/mocap/unit7/pose": "driven", "/crate": "static"}
    )
    guessed = [w for w in load(driven).warnings if w.source == "robot"]
    assert [w.kind for w in guessed] == [WarningKind.GUESSED]
    assert guessed[0].message.startswith("no robot_topic or robot_frame and no /robot/pose")
    # a log whose own test set (testgrid sidecar) has no label column
    logs = Path(__file__).resolve().parents[2] / "sample_logs"
    shutil.copy(logs / "4b4r-csv.csv", tmp_path / "grid.csv")
    grid = pd.read_parquet(logs / "4b4r-csv.testgrid.parquet").drop(columns=["label"])
    grid.to_parquet(tmp_path / "grid.testgrid.parquet")
    unusable = load(tmp_path / "grid.csv").warnings
    assert [w.kind for w in unusable] == [WarningKind.UNUSABLE_TEST_SET]
    everything = got + table + cut + crashed + guessed + unusable
    assert all(isinstance(w, IngestWarning) for w in everything)
    # every kind has an emitter (a new kind without one, or a kind no longer emitted, fails)
    assert {w.kind for w in everything} == set(WarningKind)


def result_with(*ws: IngestWarning) -> IngestResult:
    empty = pd.DataFrame({"step": pd.Series(dtype=int), "object": pd.Series(dtype=str)})
    return IngestResult(
        observations=empty,
        test_set=None,
        metadata={},
        behaviours=None,
        warnings=list(ws),
        gaps=0,
        source={"path": "log.mcap"},
        poses=pd.DataFrame({"t": []}),
        actions=pd.DataFrame({"t": []}),
    )


def test_strict_refuses_by_kind_whatever_the_text() -> None:
    assert set(WarningKind) == warning_module.STRICT_KINDS  # docs/robustness.md: any warning
    for kind in WarningKind:
        plain = IngestWarning(kind, None, "something happened")
        assert not any(w in plain.message for w in OLD_WORDS)
        with pytest.raises(InputError) as err:
            result_with(plain).check_strict(True)
        assert err.value.message == "something happened [--strict]"
        result_with(plain).check_strict(False)
    result_with().check_strict(True)
    three = [IngestWarning(WarningKind.GAP, "box", f"w{i}") for i in range(3)]
    with pytest.raises(InputError) as err:
        result_with(*three).check_strict(True)
    assert err.value.message == "w0 (and 2 more warnings) [--strict]"


def test_strict_follows_the_kinds_not_the_words(monkeypatch: pytest.MonkeyPatch) -> None:
    """Narrowed to the cut kind, strict refuses a cut warning without the old words and
    passes a clock warning full of them."""
    monkeypatch.setattr(warning_module, "STRICT_KINDS", frozenset({WarningKind.TRUNCATED}))
    wordy = IngestWarning(WarningKind.CLOCK, None, "data lost, truncated, cut short, skipped")
    plain = IngestWarning(WarningKind.TRUNCATED, None, "the end is missing")
    result_with(wordy).check_strict(True)
    with pytest.raises(InputError) as err:
        result_with(wordy, plain).check_strict(True)
    assert err.value.message == "the end is missing [--strict]"


def test_read_summary_cites_the_cut_kind_not_the_words() -> None:
    wordy = IngestWarning(WarningKind.CLOCK, None, "data lost, truncated, cut short, skipped")
    plain = IngestWarning(WarningKind.TRUNCATED, None, "the end is missing")
    assert result_with(wordy).read_summary() == "0 action steps, 0 objects read"
    assert result_with(wordy, plain).read_summary().endswith("read; the end is missing")


def test_warning_is_its_message_and_its_kinds_are_closed() -> None:
    w = IngestWarning(WarningKind.GAP, "box", "box: missing at 1 of 3 steps")
    assert str(w) == f"{w}" == "box: missing at 1 of 3 steps"
    assert IngestWarning("gap", "box", "x").kind is WarningKind.GAP  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        IngestWarning("mystery", None, "x")  # type: ignore[arg-type]


def test_mapping_is_a_deprecated_alias_of_log_mapping() -> None:
    import ermtrace.ingest
    import ermtrace.ingest.mapping

    with pytest.warns(DeprecationWarning, match="LogMapping"):
        from ermtrace.ingest import Mapping
    assert Mapping is LogMapping
    assert not hasattr(ermtrace.ingest.mapping, "Mapping")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert build_mapping() == ermtrace.ingest.LogMapping()
