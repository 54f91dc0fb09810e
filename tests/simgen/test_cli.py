"""The simgen command: defaults, repetitions, formats, and every bad-input case."""

from __future__ import annotations

from pathlib import Path

import pytest
from mcap.reader import make_reader

from simgen.cli import main


def _count_actions(path: Path) -> int:
    with open(path, "rb") as fh:
        summary = make_reader(fh).get_summary()
    ids = {c.id: c.topic for c in summary.channels.values()}
    stats = summary.statistics
    return sum(n for cid, n in stats.channel_message_counts.items() if ids[cid] == "/robot/action")


def test_defaults_write_run_mcap(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["--scenario", "2B"]) == 0
    out = capsys.readouterr().out
    assert "wrote run.mcap" in out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.mcap"]
    assert _count_actions(tmp_path / "run.mcap") == 101  # 100 actions + the start of the next


def test_repetitions_and_parquet(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "sweep" / "r.parquet"
    assert (
        main(
            [
                "--boxes",
                "2",
                "--robots",
                "1",
                "--actions",
                "5",
                "-k",
                "3",
                "--seed",
                "7",
                "-o",
                str(out),
                "--no-testgrid",
            ]
        )
        == 0
    )
    names = sorted(p.name for p in out.parent.iterdir())
    assert [n for n in names if n.count(".") == 1] == [
        "r-000.parquet",
        "r-001.parquet",
        "r-002.parquet",
    ]
    text = capsys.readouterr().out
    assert "seed 7" in text and "seed 9" in text


def test_shadows_and_no_foresight_options(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from simgen.writers.parquet import read

    out = tmp_path / "c.parquet"
    assert (
        main(
            [
                "--boxes",
                "2",
                "--shadows",
                "2",
                "--no-foresight",
                "--actions",
                "4",
                "-o",
                str(out),
                "--no-testgrid",
            ]
        )
        == 0
    )
    assert "2B2C-nofs" in capsys.readouterr().out
    meta = read(out)["metadata"]
    assert meta["behaviours"] == {
        "box1": "static",
        "box2": "static",
        "shadow1": "shadowing",
        "shadow2": "shadowing",
    }
    assert meta["scenario_spec"]["learner_foresight"] is False
    assert (
        main(
            [
                "--scenario",
                "4b4c",
                "--actions",
                "3",
                "-o",
                str(tmp_path / "d.mcap"),
                "--no-testgrid",
            ]
        )
        == 0
    )


def test_robot_speed_option_names_the_world(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """--robot-speed N on a named world is its -s<N> variant; on counts, their -s<N> name."""
    from simgen.writers.parquet import read

    common = ["--actions", "3", "--no-testgrid", "-o"]
    assert (
        main(["--scenario", "4B4R", "--robot-speed", "3", *common, str(tmp_path / "a.parquet")])
        == 0
    )
    assert main(["--scenario", "4B4R-s3", *common, str(tmp_path / "b.parquet")]) == 0
    assert (
        main(
            [
                "--boxes",
                "1",
                "--robots",
                "2",
                "--robot-speed",
                "5",
                *common,
                str(tmp_path / "c.parquet"),
            ]
        )
        == 0
    )
    assert main(["--scenario", "4B4R", *common, str(tmp_path / "d.parquet")]) == 0
    out = capsys.readouterr().out
    assert "(4B4R-s3, seed 0" in out and "(1B2R-s5, seed 0" in out and "(4B4R, seed 0" in out
    a, b, c, d = (read(tmp_path / f"{k}.parquet") for k in "abcd")
    assert a["metadata"] == b["metadata"] and a["observations"].equals(b["observations"])
    assert a["metadata"]["scenario"] == "4B4R-s3"
    assert {o["speed"] for o in a["metadata"]["objects"].values() if o["kind"] == "robot"} == {3.0}
    assert [o["speed"] for o in c["metadata"]["objects"].values() if o["kind"] == "robot"] == [
        5.0
    ] * 2
    assert {o["speed"] for o in d["metadata"]["objects"].values() if o["kind"] == "robot"} == {12.0}


def test_format_option_overrides_suffix(tmp_path: Path) -> None:
    out = tmp_path / "log.bin"
    assert (
        main(
            [
                "--scenario",
                "1B",
                "--actions",
                "3",
                "--format",
                "mcap",
                "-o",
                str(out),
                "--no-testgrid",
            ]
        )
        == 0
    )
    assert out.read_bytes()[:8] == b"\x89MCAP0\r\n"


def test_testgrid_subcommand(tmp_path: Path) -> None:
    import pandas as pd

    out = tmp_path / "grid.parquet"
    assert main(["testgrid", "-o", str(out)]) == 0
    grid = pd.read_parquet(out)
    assert len(grid) == 3600 and list(grid.columns) == [
        "x",
        "y",
        "heading",
        "action",
        "dist",
        "ang",
        "label",
        "dist_next",
        "ang_next",
        "box_shift",
    ]


BAD = {
    "unknown_scenario": ["--scenario", "7B"],
    "no_scenario": [],
    "two_scenarios": ["--scenario", "1B", "--boxes", "2"],
    "negative_actions": ["--scenario", "1B", "--actions", "-1"],
    "zero_actions": ["--scenario", "1B", "--actions", "0"],
    "absurd_actions": ["--scenario", "1B", "--actions", "1000000000"],
    "not_a_number": ["--scenario", "1B", "--actions", "many"],
    "negative_boxes": ["--boxes", "-3"],
    "absurd_robots": ["--robots", "100000"],
    "negative_shadows": ["--boxes", "2", "--shadows", "-1"],
    "shadows_and_scenario": ["--scenario", "4B", "--shadows", "2"],
    "too_many_objects": ["--boxes", "70", "--robots", "10"],
    "repetitions": ["--scenario", "1B", "-k", "0"],
    "negative_seed": ["--scenario", "1B", "--seed", "-1"],
    "pose_rate": ["--scenario", "1B", "--pose-rate", "7"],
    "unknown_format": ["--scenario", "1B", "--format", "xls"],
    "unknown_suffix": ["--scenario", "1B", "-o", "OUT/run.xyz"],
    "parent_is_file": ["--scenario", "1B", "-o", "FILE/run.mcap"],
    "output_is_dir": ["--scenario", "1B", "-o", "OUT"],
    "unknown_option": ["--scenario", "1B", "--speed", "3"],
    "missing_file": ["--scenario-file", "OUT/none.toml"],
    "malformed_file": ["--scenario-file", "BAD"],
    "testgrid_suffix": ["testgrid", "-o", "OUT/grid.txt"],
    "robot_speed_zero": ["--scenario", "4B4R", "--robot-speed", "0"],
    "robot_speed_absurd": ["--boxes", "1", "--robots", "1", "--robot-speed", "50"],
    "robot_speed_twice": ["--scenario", "4B4R-s3", "--robot-speed", "5"],
    "robot_speed_file": ["--scenario-file", "FILE", "--robot-speed", "3"],
    "robot_speed_bad_suffix": ["--scenario", "4B4R-s0"],
}


def _expand(arg: str, root: Path) -> str:
    """Upper-case placeholders OUT (a directory), FILE (a file), BAD (a bad TOML) -> paths."""
    for token in ("OUT", "FILE", "BAD"):
        arg = arg.replace(token, str(root / token))
    return arg


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_exits_2_with_one_line_and_no_file(
    case: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "OUT").mkdir()
    (tmp_path / "FILE").write_text("not a directory")
    (tmp_path / "BAD").write_text("[[objects]]\nkind = 'box'\ncount = 1e9\n")
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    code = main([_expand(a, tmp_path) for a in BAD[case]])
    captured = capsys.readouterr()
    assert code == 2
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), captured.err
    assert captured.out == ""
    assert sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*")) == before
