"""Issue 21's damaged-input cases: each was a traceback, a hang, a silent exit 0 or a
multi-line error; each is now one line naming the file (InputError) or a typed warning."""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from ermtrace.errors import InputError
from ermtrace.evaluation import shipped
from ermtrace.ingest import build_mapping, load
from ermtrace.ingest.cmdvel import MAX_STEPS_PER_COMMAND
from ermtrace.ingest.inspection import inspect
from ermtrace.ingest.mapping import LogMapping
from ermtrace.ingest.readers.tabular import MAX_OBSERVATION_OBJECTS
from ermtrace.ingest.warning import WarningKind
from ermtrace.learningsets import LearningSets
from tests.fuzz.corpus import (
    _attachment,
    mcap_attachment_replaced,
    mcap_schema_edited,
    ros1_index_swapped,
    ros1_redefined,
    unusable_test_sets,
)

REPO = Path(__file__).resolve().parents[2]
SAMPLES = REPO / "sample_logs"


def one_line_error(path: Path, mapping: LogMapping | None = None) -> str:
    """``load(path)`` raises an InputError of one line; its text."""
    with pytest.raises(InputError) as info:
        load(path, mapping)
    line = info.value.one_line()
    assert "\n" not in line
    return line


def test_simgen_sibling_without_a_column_names_the_sibling(tmp_path: Path) -> None:
    for f in SAMPLES.glob("4b4r-parquet.*"):
        shutil.copy(f, tmp_path / f.name)
    poses = tmp_path / "4b4r-parquet.poses.parquet"
    pq.write_table(pq.read_table(poses).drop(["yaw"]), poses)
    line = one_line_error(tmp_path / "4b4r-parquet.parquet")
    assert line.startswith(str(poses)) and "lacks column(s) yaw" in line


def test_non_boolean_interrupted_on_an_object_row_is_refused(tmp_path: Path) -> None:
    lines = (SAMPLES / "4b4r-csv.csv").read_text().splitlines()
    header = lines[0].split(",")
    col = header.index("interrupted")
    row = lines[2].split(",")  # an object row (no action)
    assert row[header.index("object")] != "robot" and row[header.index("action")] == ""
    row[col] = "maybe"
    lines[2] = ",".join(row)
    path = tmp_path / "log.csv"
    path.write_text("\n".join(lines) + "\n")
    line = one_line_error(path)
    assert line.startswith(str(path)) and "column 'interrupted' has 'maybe'" in line


@pytest.mark.parametrize("period", [1e-300, 5e-324, 1e-3])
def test_step_period_far_below_the_command_period_is_refused_at_once(
    tmp_path: Path, period: float
) -> None:
    mapping = build_mapping(cmd_vel_topic="/robot/cmd_vel", step_period=period)
    log = SAMPLES / "4b4r-cdr.mcap"
    line = one_line_error(log, mapping)  # was: never returned (refused before segmenting)
    assert line.startswith(str(log)) and f"more than {MAX_STEPS_PER_COMMAND} per command" in line
    report = inspect(log, mapping)  # inspect reports it as a mapping problem
    assert any("step_period" in p for p in report.problems)


def test_step_period_at_the_command_period_still_segments() -> None:
    mapping = build_mapping(cmd_vel_topic="/robot/cmd_vel", step_period=1 / 30)
    result = load(SAMPLES / "4b4r-cdr.mcap", mapping)
    assert result.observations["step"].nunique() > 100


def test_observations_table_naming_too_many_objects_is_refused_at_once(tmp_path: Path) -> None:
    n = MAX_OBSERVATION_OBJECTS + 1
    rows = ["step,object,dist,ang,action", *(f"{k % 12},o{k},1.0,10,left" for k in range(n))]
    path = tmp_path / "log.csv"
    path.write_text("\n".join(rows) + "\n")
    line = one_line_error(path)
    assert line.startswith(str(path)) and f"names {n:,} objects" in line


def test_learning_sets_of_many_objects_are_made_in_one_pass(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Was one scan of the whole table per object (quadratic: hours for 10^5 objects).

    Counted, not timed: a scan per object compares the object column with each id,
    so the comparisons would grow with the objects."""
    n = 4_000
    compared = 0
    series_eq = pd.Series.__eq__

    def counting_eq(self: pd.Series, other: object) -> Any:
        nonlocal compared
        compared += 1
        return series_eq(self, other)

    monkeypatch.setattr(pd.Series, "__eq__", counting_eq)
    obs = pd.DataFrame(
        {
            "step": np.tile([2, 3], n),
            "object": np.repeat([f"o{k}" for k in range(n)], 2),
            "dist": np.tile([1.0, 0.5], n),
            "ang": 10.0,
            "action": "left",
        }
    ).iloc[::-1]  # reversed: each object's rows come step 3 first, and the last object first
    sets = LearningSets.from_observations(obs)
    assert compared < 10
    assert [s.object_id for s in sets.sets[:2]] == [f"o{n - 1}", f"o{n - 2}"]
    assert all(len(s.y) == 1 for s in sets.sets)
    assert sets.sets[0].y[0] == "-"  # the distance fell from step 2 to 3


def test_ros1_index_pointing_at_another_connections_message(tmp_path: Path) -> None:
    data = ros1_index_swapped((SAMPLES / "4b4r.bag").read_bytes())
    path = tmp_path / "log.bag"
    path.write_bytes(data)
    line = one_line_error(path)  # was KeyError: '/simgen/metadata'
    assert line.startswith(str(path)) and "a damaged index" in line


@pytest.mark.parametrize(
    ("msgdef", "md5", "why"),
    [
        ("garbage ### not a definition\n", None, "TypesysError"),
        ("float64 x\nfloat64 y\n", None, "its definition hashes to"),
        ("", "0123456789abcdef0123456789abcdef", "the bag says 0123456789abcdef"),
    ],
)
@pytest.mark.parametrize("cut", [False, True])
def test_ros1_pose_definition_is_checked_before_its_layout_is_trusted(
    tmp_path: Path, msgdef: str, md5: str | None, why: str, cut: bool
) -> None:
    """A bag whose PoseStamped definition is not the one its bytes follow: every pose
    topic skipped with a warning, and the log refused (no robot pose). The cut-short bag
    (read by ermtrace/ingest/readers/ros1_recover.py) was decoded as the standard type."""
    path = tmp_path / "log.bag"
    ros1_redefined(SAMPLES / "4b4r.bag", path, "geometry_msgs/msg/PoseStamped", msgdef, md5)
    if cut:
        data = path.read_bytes()
        path.write_bytes(data[: len(data) * 2 // 3])
    line = one_line_error(path)
    assert line.startswith(str(path)) and "cannot be parsed" in line and why in line
    report = inspect(path)
    warned = [str(w) for w in report.container_warnings if w.kind is WarningKind.UNREADABLE_TOPIC]
    assert len(warned) == 9 and all("\n" not in w for w in warned)


def test_schema_parser_prints_nothing_of_its_own(tmp_path: Path, capfd) -> None:
    """mcap_ros2's rosidl parser printed "Error with: geometry_msgs Point float64_x"
    before ermtrace's error line; the error line alone remains."""
    path = tmp_path / "log.mcap"
    mcap_schema_edited(
        SAMPLES / "4b4r-cdr.mcap",
        path,
        lambda name, text: text.replace(b"float64 x", b"float64_x", 1),
    )
    capfd.readouterr()
    line = one_line_error(path)
    assert line.startswith(str(path)) and "InvalidFieldDefinition: float64_x" in line
    out, err = capfd.readouterr()
    assert "Error with" not in out + err


@pytest.mark.parametrize("label", ["no-label", "labels-xy", "empty", "nan-dist"])
def test_unusable_own_test_set_warns_when_read_and_fails_analyze(
    tmp_path: Path, label: str
) -> None:
    grid = unusable_test_sets(pd.read_parquet(SAMPLES / "4b4r-csv.testgrid.parquet"))[label]
    shutil.copy(SAMPLES / "4b4r-csv.csv", tmp_path / "log.csv")
    grid.to_parquet(tmp_path / "log.testgrid.parquet")
    result = load(tmp_path / "log.csv")  # inspect and convert read it this way
    warned = [w for w in result.warnings if w.kind is WarningKind.UNUSABLE_TEST_SET]
    assert len(warned) == 1 and "cannot be used for evaluation" in warned[0].message
    with pytest.raises(InputError, match="test set"):  # analyze evaluates on it: refused
        shipped(result.test_set, str(tmp_path / "log.csv"))


def test_unusable_test_set_attachment_of_an_mcap_warns(tmp_path: Path) -> None:
    import io

    grid = _attachment(SAMPLES / "4b4r-cdr.mcap", "testgrid.parquet")
    assert grid is not None
    buf = io.BytesIO()
    unusable_test_sets(pd.read_parquet(io.BytesIO(grid)))["no-label"].to_parquet(buf)
    path = tmp_path / "log.mcap"
    mcap_attachment_replaced(SAMPLES / "4b4r-cdr.mcap", path, "testgrid.parquet", buf.getvalue())
    warned = [w for w in load(path).warnings if w.kind is WarningKind.UNUSABLE_TEST_SET]
    assert len(warned) == 1 and "lacks column(s) label" in warned[0].message


def test_the_shipped_test_sets_are_usable() -> None:
    for log in ("4b4r-csv.csv", "4b4r-cdr.mcap"):
        assert not [
            w for w in load(SAMPLES / log).warnings if w.kind is WarningKind.UNUSABLE_TEST_SET
        ]
