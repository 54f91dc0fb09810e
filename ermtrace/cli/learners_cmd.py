"""`ermtrace learners`: the learner names `--learner` accepts, one line each."""

from __future__ import annotations

import typer


def register(app: typer.Typer) -> None:
    @app.command("learners")
    def learners_command() -> None:
        """List the base learners, one line each."""
        from ermtrace.learners import available

        rows = available()
        width = max(len(name) for name, _ in rows)
        for name, desc in rows:
            typer.echo(f"{name.ljust(width)}  {desc}")
