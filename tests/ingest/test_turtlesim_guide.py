"""Every ``$`` command of the user guide's "A turtlesim recording" section, run in order on
the two-turtle ROS 1 bag it describes (written by ``arraylogs``); each output line the
guide shows (``...`` abridges) must appear in what the command prints."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest
from typer.testing import CliRunner

from ermtrace.cli.main import _register_commands, app

from .arraylogs import ArrayMsgs, turtlesim_events, write_ros1
from .synth import Synth

GUIDE = Path(__file__).resolve().parents[2] / "docs" / "user-guide.md"
_register_commands()


def blocks() -> list[tuple[str, list[str]]]:
    text = GUIDE.read_text(encoding="utf-8")
    section = text.split("## A turtlesim recording", 1)[1].split("\n## ", 1)[0]
    return [
        (lang or "shell", body.splitlines())
        for lang, body in re.findall(r"```(\w*)\n(.*?)```", section, flags=re.S)
    ]


@pytest.fixture
def turtles(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    m = ArrayMsgs(ros1=True)
    write_ros1(tmp_path / "turtles.bag", m, turtlesim_events(m, Synth(seed=7), tf=True))
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_every_turtlesim_command_runs_as_shown(turtles: Path) -> None:
    runner = CliRunner()
    ran, wrote = 0, []
    for kind, lines in blocks():
        if kind == "toml":
            assert lines[0].startswith("# ")
            (turtles / lines[0][2:].strip()).write_text("\n".join(lines[1:]) + "\n")
            wrote.append(lines[0][2:].strip())
            continue
        commands: list[tuple[str, list[str]]] = []
        for line in lines:
            if line.startswith("$ "):
                commands.append((line[2:], []))
            else:
                commands[-1][1].append(line)
        for command, shown in commands:
            argv = shlex.split(command)
            assert argv[0] == "ermtrace"
            res = runner.invoke(app, argv[1:])
            want_error = any(x.startswith("error:") for x in shown)
            assert res.exit_code == (2 if want_error else 0), (command, res.output)
            for line in shown:
                text = line[:-3].rstrip() if line.endswith("...") else line
                if text.strip():
                    assert text in res.output, (command, line, res.output)
            ran += 1
    assert ran == 4 and wrote == ["turtles.toml"]
    assert (turtles / "turtle-report" / "report.html").exists()
