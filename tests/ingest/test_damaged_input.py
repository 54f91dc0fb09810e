"""Issue 21's damaged-input cases: each was a traceback, a hang, a silent exit 0 or a
multi-line error; each is now one line naming the file (InputError) or a typed warning."""

from __future__ import annotations

import shutil
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from ermtrace.errors import InputError
from ermtrace.ingest import load

REPO = Path(__file__).resolve().parents[2]
SAMPLES = REPO / "sample_logs"


def one_line_error(path: Path, **load_kw) -> str:
    """``load(path)`` raises an InputError of one line; its text."""
    with pytest.raises(InputError) as info:
        load(path, **load_kw)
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
