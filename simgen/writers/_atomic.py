"""Write files under temporary names next to their targets, rename all at the end."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from ermtrace.errors import InputError


@contextmanager
def atomic_files(*targets: Path) -> Iterator[list[Path]]:
    """Temporary paths in each target's directory; renamed onto the targets (in the
    order given) only if the block succeeds, removed otherwise."""
    temps: list[Path] = []
    try:
        for target in targets:
            parent = target.parent if str(target.parent) else Path(".")
            if target.is_dir():
                raise InputError(target, "output path is a directory")
            try:
                fd, name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=parent)
            except FileNotFoundError:
                raise InputError(target, f"output directory {parent} does not exist") from None
            except OSError as exc:
                raise InputError(target, f"cannot write here: {exc.strerror or exc}") from None
            os.close(fd)
            os.chmod(name, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual mode
            temps.append(Path(name))
        yield temps
        for tmp, target in zip(temps, targets, strict=True):
            os.replace(tmp, target)
    finally:
        for tmp in temps:
            if tmp.exists():
                tmp.unlink()


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
