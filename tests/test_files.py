"""ermtrace.files: the one atomic writer, the one file digest, the one TOML reader."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest

from ermtrace import files, parsing
from ermtrace.errors import ErmtraceError, InputError


def test_write_replaces_whole_or_not_at_all(tmp_path: Path) -> None:
    target = tmp_path / "a.json"
    files.write_text(target, "old")
    with pytest.raises(RuntimeError), files.atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("crash while writing")
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json"]  # no temporary left
    files.write_text(target, "new")
    assert target.read_text() == "new" and (target.stat().st_mode & 0o777) != 0o600


def test_several_targets_are_renamed_together(tmp_path: Path) -> None:
    a, b = tmp_path / "a.parquet", tmp_path / "a.poses.parquet"
    with pytest.raises(ValueError), files.atomic_paths(a, b) as (ta, tb):
        ta.write_bytes(b"1")
        raise ValueError
    assert not a.exists() and not b.exists()
    with files.atomic_paths(a, b) as (ta, tb):
        ta.write_bytes(b"1")
        tb.write_bytes(b"2")
    assert a.read_bytes() == b"1" and b.read_bytes() == b"2"


def test_parents_and_folders(tmp_path: Path) -> None:
    deep = tmp_path / "x" / "y" / "f.txt"
    with pytest.raises(InputError, match="does not exist"):
        files.write_text(deep, "t")
    files.write_text(deep, "t", parents=True)
    assert deep.read_text() == "t"
    with pytest.raises(InputError, match="is a folder"):
        files.write_text(tmp_path / "x", "t")
    # A folder target (a report, a ROS 2 bag) keeps its name and replaces the old one.
    bag = tmp_path / "bag"
    for content in ("first", "second"):
        with files.atomic_path(bag, keep_name=True, replace_dir=True) as tmp:
            assert tmp.name == "bag"
            tmp.mkdir()
            (tmp / "data.db3").write_text(content)
        assert (bag / "data.db3").read_text() == content
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bag", "x"]


def test_sha256_of_file_and_folder(tmp_path: Path) -> None:
    f = tmp_path / "f.bin"
    f.write_bytes(b"abc" * 1000)
    assert files.sha256_file(f) == (hashlib.sha256(b"abc" * 1000).hexdigest(), 3000)
    folder = tmp_path / "bag"
    folder.mkdir()
    (folder / "m.yaml").write_text("x")
    first = files.sha256_file(folder)
    (folder / "m.yaml").rename(folder / "n.yaml")
    assert files.sha256_file(folder)[0] != first[0]  # names count, not only contents
    with pytest.raises(InputError, match="cannot read"):
        files.sha256_file(tmp_path / "missing")


def test_read_toml_reports_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "m.toml"
    bad.write_text("a = [")
    with pytest.raises(InputError, match="malformed TOML") as caught:
        parsing.read_toml(bad, "mapping file")
    assert isinstance(caught.value, ErmtraceError)
    with pytest.raises(InputError, match="mapping file not found"):
        parsing.read_toml(tmp_path / "none.toml", "mapping file")
