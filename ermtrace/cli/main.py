"""The `ermtrace` command: one typer app; each command module registers itself."""

from __future__ import annotations

import sys

import typer

from ermtrace.errors import AnalysisError, InputError

app = typer.Typer(
    name="ermtrace",
    help="Error Reduction Merging for robot logs: which objects behave alike, and how much faster pooling their data learns.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


@app.command("version")
def version_command() -> None:
    """Print ermtrace's version."""
    from ermtrace import __version__

    typer.echo(f"ermtrace {__version__}")


def _register_commands() -> None:
    from ermtrace.cli import analyze_cmd, ingest_cmd, learners_cmd, merge_cmd

    for module in (merge_cmd, learners_cmd, ingest_cmd, analyze_cmd):
        module.register(app)


def main(argv: list[str] | None = None) -> None:
    """Run the CLI; bad input exits 2 with one line, a failed analysis exits 1."""
    _register_commands()
    try:
        app(args=argv, standalone_mode=True)
    except InputError as exc:
        print(f"error: {exc.one_line()}", file=sys.stderr)
        sys.exit(2)
    except AnalysisError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
