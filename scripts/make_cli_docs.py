"""Regenerate docs/cli.md from the commands themselves (every option, default, help).

Usage: .venv/bin/python scripts/make_cli_docs.py   (writes docs/cli.md)
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import typer

REPO = Path(__file__).resolve().parents[1]

INTRO = """# CLI reference

Generated from the commands by `scripts/make_cli_docs.py`; `--help` on any command
prints the same. Two tools: `ermtrace` (analysis) and `simgen` (synthetic logs).

## Exit codes (both tools)

| code | meaning |
| --- | --- |
| 0 | success |
| 1 | the analysis failed (the input was fine; e.g. a learner raised on these data) |
| 2 | bad input: a missing, damaged or unreadable file, an invalid option, an existing output folder without `--force`; one line `error: <file>: <what is wrong>` on stderr, nothing written |

Script-friendly flags of `analyze`, `compare` and `sweep`: `--quiet` prints nothing
but errors; `--json` prints a machine-readable summary on stdout (`report`,
`command`, `evaluation`, `final` groups per strategy with purity and box average,
`curves`), with the human summary moved to stderr.
"""


def _click(app: typer.Typer) -> Any:
    """The click Group typer builds for ``app``."""
    return typer.main.get_command(app)


def _param_rows(command: Any) -> list[str]:
    rows = []
    for param in command.params:
        if param.name == "help":
            continue
        if getattr(param, "param_type_name", "") == "argument":
            names = f"`{param.name.upper()}`"
            kind = "argument"
        else:
            names = ", ".join(f"`{o}`" for o in [*param.opts, *param.secondary_opts])
            kind = "flag" if getattr(param, "is_flag", False) else "option"
        default = param.default
        empty = default is None or default is False or default in ((), [])
        shown = "" if callable(default) or empty or kind == "argument" else f"`{default}`"
        if getattr(param, "multiple", False):
            kind += ", repeatable"
        text = " ".join((getattr(param, "help", None) or "").split()).replace("|", "\\|")
        rows.append(f"| {names} | {kind} | {shown} | {text} |")
    return rows


def _section(tool: str, name: str | None, command: Any) -> list[str]:
    title = f"{tool} {name}" if name else tool
    out = [f"### `{title}`", ""]
    doc = (command.help or "").strip()
    if doc:
        out += [" ".join(p.split()) + "\n" for p in doc.split("\n\n")]
    rows = _param_rows(command)
    if rows:
        out += ["| name | kind | default | meaning |", "| --- | --- | --- | --- |", *rows, ""]
    return out


def render() -> str:
    from ermtrace.cli import main as ermtrace_main
    from simgen import cli as simgen_cli

    ermtrace_main._register_commands()
    lines = [INTRO, "## ermtrace", ""]
    group = _click(ermtrace_main.app)
    for name, command in group.commands.items():
        lines += _section("ermtrace", name, command)
    lines += ["## simgen", ""]
    sim = _click(simgen_cli.app)
    lines += _section("simgen", None, sim)
    for name, command in getattr(sim, "commands", {}).items():
        lines += _section("simgen", name, command)
    return "\n".join(lines).rstrip() + "\n"


if __name__ == "__main__":
    target = REPO / "docs" / "cli.md"
    target.write_text(render(), encoding="utf-8")
    print(f"wrote {target}", file=sys.stderr)
