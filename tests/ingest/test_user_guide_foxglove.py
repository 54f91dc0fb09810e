"""Every step of the user guide's "A log written with the Foxglove SDK" walkthrough, in
order: its Python script is written and run (``$ python write_run.py``, in a fresh
interpreter, as the user runs it), its mapping file written, and each ``$ ermtrace``
command run; each output line the guide shows (``...`` abridges) must appear in what
the command prints."""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from ermtrace.cli.main import _register_commands, app

GUIDE = Path(__file__).resolve().parents[2] / "docs" / "user-guide.md"
SECTION = "## A log written with the Foxglove SDK"
_register_commands()


def steps() -> list[tuple[str, list[str]]]:
    """``("file:NAME", lines)`` for a code block whose first line is ``# NAME``, else
    ``(command, the output lines shown under it)`` per ``$`` line."""
    text = GUIDE.read_text(encoding="utf-8")
    section = text.split(SECTION, 1)[1].split("\n## ", 1)[0]
    out: list[tuple[str, list[str]]] = []
    for _lang, body in re.findall(r"```(\w*)\n(.*?)```", section, flags=re.S):
        lines = body.splitlines()
        if lines and lines[0].startswith("# ") and "." in lines[0].split()[1]:
            out.append(("file:" + lines[0].split()[1].rstrip(":"), lines))
            continue
        for line in lines:
            if line.startswith("$ "):
                out.append((line[2:], []))
            elif out:
                out[-1][1].append(line)
    return out


def test_every_foxglove_walkthrough_step_runs_as_shown(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    runner = CliRunner()
    ran = []
    for what, lines in steps():
        if what.startswith("file:"):
            (tmp_path / what[5:]).write_text("\n".join(lines) + "\n")
            continue
        argv = shlex.split(what)
        if argv[0] == "python":
            done = subprocess.run(
                [sys.executable, *argv[1:]], cwd=tmp_path, capture_output=True, text=True
            )
            assert done.returncode == 0, (what, done.stderr)
            output = done.stdout
        else:
            assert argv[0] == "ermtrace"
            res = runner.invoke(app, argv[1:])
            want_error = any(line.startswith("error:") for line in lines)
            assert res.exit_code == (2 if want_error else 0), (what, res.output)
            output = res.output
        for line in lines:
            shown = line[:-3].rstrip() if line.endswith("...") else line  # "..." abridges
            if shown.strip():
                assert shown in output, (what, line, output)
        ran.append(argv[0])
    assert ran == ["python", "ermtrace", "ermtrace", "ermtrace"]
    assert (tmp_path / "run-report" / "report.json").is_file()
