"""Parsing untrusted text (JSON, TOML) with limits, errors naming the file.

Logs, sidecars and option files come from anywhere: a metadata record can nest
100,000 arrays deep (``json``/``tomllib`` then raise RecursionError, and code that
walks the result would too), a mapping value can be 10 MB. Every parse of such text
goes through here: the size is bounded before parsing, recursion is caught, the
result's nesting depth is bounded after, and every failure is an
:class:`~ermtrace.errors.InputError` naming the file and what was being read.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ermtrace.errors import InputError
from ermtrace.files import require_regular_file

MAX_DEPTH = 32
"""Deepest nesting of arrays/objects accepted in any parsed document."""
MAX_TEXT_BYTES = 64 * 1024 * 1024
"""Largest document parsed (metadata records, sidecars); option files are far smaller."""
MAX_OPTION_FILE_BYTES = 1024 * 1024
"""Largest mapping, behaviours or scenario file."""


def nesting_depth(value: Any) -> int:
    """How deep lists/dicts nest in ``value`` (a scalar is 0), without recursion."""
    deepest = 0
    stack: list[tuple[Any, int]] = [(value, 0)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, dict):
            children: Any = item.values()
        elif isinstance(item, list | tuple):
            children = item
        else:
            continue
        depth += 1
        if depth > deepest:
            deepest = depth
            if deepest > MAX_DEPTH:
                return deepest
        stack.extend((c, depth) for c in children)
    return deepest


def _check(value: Any, source: str | Path | None, what: str) -> Any:
    if nesting_depth(value) > MAX_DEPTH:
        raise InputError(source, f"{what} nests deeper than {MAX_DEPTH} levels")
    return value


def _size(text: str | bytes, source: str | Path | None, what: str, limit: int) -> None:
    if len(text) > limit:
        raise InputError(source, f"{what} is too large ({len(text):,} bytes; at most {limit:,})")


def loads_json(
    text: str | bytes, source: str | Path | None, what: str, limit: int = MAX_TEXT_BYTES
) -> Any:
    """``json.loads`` with the limits; ``what`` names the document in messages."""
    _size(text, source, what, limit)
    try:
        value = json.loads(text)
    except RecursionError:
        raise InputError(source, f"{what} nests deeper than {MAX_DEPTH} levels") from None
    except (ValueError, TypeError) as exc:
        raise InputError(source, f"{what} is not valid JSON: {exc}") from None
    return _check(value, source, what)


def loads_toml(
    text: str, source: str | Path | None, what: str, limit: int = MAX_OPTION_FILE_BYTES
) -> dict[str, Any]:
    """``tomllib.loads`` with the limits."""
    import tomllib

    _size(text, source, what, limit)
    try:
        value = tomllib.loads(text)
    except RecursionError:
        raise InputError(source, f"{what} nests deeper than {MAX_DEPTH} levels") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(source, f"malformed TOML: {exc}") from None
    return _check(value, source, what)


def read_text(path: Path, what: str, limit: int = MAX_OPTION_FILE_BYTES) -> str:
    """A small UTF-8 text file (an option file), refusing special files and huge ones."""
    require_regular_file(path, what)
    try:
        size = path.stat().st_size
        if size > limit:
            raise InputError(path, f"{what} is too large ({size:,} bytes; at most {limit:,})")
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(path, f"{what} not found") from None
    except UnicodeDecodeError as exc:
        raise InputError(path, f"{what} is not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise InputError(path, f"cannot read {what}: {exc.strerror or exc}") from None


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """Parse the TOML file ``path`` (a ``what``, e.g. "mapping file"), or raise InputError.

    One place for the messages a user sees for a missing, unreadable or malformed file.
    """
    p = Path(path)
    return loads_toml(read_text(p, what), p, what)
