"""ermtrace's errors: one base class, and what the CLI turns them into.

- :class:`InputError`: bad input; the CLI prints ``error: <file>: <what is wrong>``
  and exits 2.
- :class:`AnalysisError`: the input was fine but the analysis failed; exit 1.
- :class:`LearnerError`: an unknown learner or learner parameter (a ``ValueError``
  too, as scikit-learn reports bad parameters); the CLI reports it as bad input.

``except ErmtraceError`` catches all three.
"""

from __future__ import annotations

import re
from pathlib import Path

MAX_MESSAGE = 4000
"""Longest message printed (a list of every mapping problem fits); a 10 MB value is cut."""
_CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f]")


def printable(text: str, limit: int = MAX_MESSAGE) -> str:
    """``text`` safe for a terminal line: control characters escaped, long text cut.

    A file or object name may hold a newline or an ANSI escape sequence; printed raw
    it would split the one-line message or restyle the user's terminal.
    """
    out = _CONTROL.sub(lambda m: "\\n" if m.group() == "\n" else f"\\x{ord(m.group()):02x}", text)
    if len(out) > limit:
        out = f"{out[: limit - 30]}... ({len(text):,} characters)"
    return out


def describe(exc: BaseException) -> str:
    """``Type: message`` of a library's exception, for the parenthesis of an error line;
    one raised without a message (a bare ``assert`` in a reader) says where it came from.
    On one line: a parser's message quoting a multi-line definition would otherwise split
    a warning (which, unlike an error line, is not escaped)."""
    text = " ".join(str(exc).split())
    if not text:
        return f"{type(exc).__name__} raised by the reading library, without a message"
    return f"{type(exc).__name__}: {text}"


class ErmtraceError(Exception):
    """Base of every error ermtrace raises on purpose."""


class InputError(ErmtraceError):
    """Bad input: a file that cannot be read as claimed, or an invalid option.

    The CLI prints ``error: <path>: <message>`` and exits with code 2.
    """

    def __init__(self, path: str | Path | None, message: str) -> None:
        self.path = None if path is None else str(path)
        self.message = message
        super().__init__(self.one_line())

    def one_line(self) -> str:
        """``<path>: <message>`` on one terminal-safe line."""
        text = printable(" ".join(self.message.split()))
        return f"{printable(self.path)}: {text}" if self.path else text


class AnalysisError(ErmtraceError):
    """The input was fine but the analysis could not be carried out (exit code 1)."""


class LearnerError(ErmtraceError, ValueError):
    """Unknown learner or parameter (the CLI reports it as bad input)."""
