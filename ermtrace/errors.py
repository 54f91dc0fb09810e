"""Errors that the CLI turns into one-line messages and exit codes."""

from __future__ import annotations

from pathlib import Path
from typing import Any


class InputError(Exception):
    """Bad input: a file that cannot be read as claimed, or an invalid option.

    The CLI prints ``error: <path>: <message>`` and exits with code 2.
    """

    def __init__(self, path: str | Path | None, message: str) -> None:
        self.path = None if path is None else str(path)
        self.message = message
        super().__init__(self.one_line())

    def one_line(self) -> str:
        text = " ".join(self.message.split())
        return f"{self.path}: {text}" if self.path else text


class AnalysisError(Exception):
    """The input was fine but the analysis could not be carried out (exit code 1)."""


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """Parse the TOML file ``path`` (a ``what``, e.g. "mapping file"), or raise InputError.

    One place for the messages a user sees for a missing, unreadable or malformed file.
    """
    import tomllib

    p = Path(path)
    try:
        return tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(p, f"{what} not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(p, f"cannot read {what}: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(p, f"malformed TOML: {exc}") from None
