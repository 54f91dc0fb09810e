"""Files: atomic output, content digests, regular-file checks, CSV and Parquet input, one implementation each.

Atomic output: each file or folder is written under a temporary name in its
target's folder (same file system, so the rename is atomic), flushed to disk, and
renamed onto the target only when everything succeeded; on any failure the
temporary names are removed and the targets are as they were. A reader therefore
sees the old complete file or the new complete file, never a half-written one, even
after a crash or a power cut (the data are fsynced before the rename, the folder
after it).

Used by the report writer, the sweep cache, ``ermtrace merge --json``, ``ermtrace
convert`` and every simgen writer. Option files (TOML) are read by
``ermtrace/parsing.py``, which builds on this module (never the reverse).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

from ermtrace.errors import InputError

if TYPE_CHECKING:
    import pandas as pd


@contextmanager
def atomic_paths(
    *targets: str | Path,
    parents: bool = False,
    keep_name: bool = False,
    replace_dir: bool = False,
) -> Iterator[list[Path]]:
    """Temporary paths for ``targets``, renamed onto them (in order) if the block succeeds.

    - ``parents``: create missing parent folders (else a missing one is an InputError).
    - ``keep_name``: the temporary path ends in the target's own name (inside a
      temporary folder), for writers that derive names from it or write a folder;
      otherwise it is a hidden ``.<name>.<random>.tmp`` file beside the target.
    - ``replace_dir``: a target that is a folder is replaced (the old one is moved
      aside first and removed only after the rename); otherwise a folder target is
      an InputError.

    The block writes each temporary path (a file, or a folder when ``keep_name``).
    """
    paths = [Path(t) for t in targets]
    scratch: list[Path] = []  # what to remove afterwards (files or folders)
    temps: list[Path] = []
    try:
        for target in paths:
            parent = _parent(target, parents)
            if target.is_dir() and not target.is_symlink() and not replace_dir:
                raise InputError(target, "output path is a folder")
            try:
                if keep_name:
                    holder = Path(
                        tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=parent)
                    )
                    scratch.append(holder)
                    temps.append(holder / target.name)
                else:
                    fd, name = tempfile.mkstemp(
                        prefix=f".{target.name}.", suffix=".tmp", dir=parent
                    )
                    os.close(fd)
                    os.chmod(name, 0o666 & ~_umask())  # mkstemp makes 0600: the usual mode
                    scratch.append(Path(name))
                    temps.append(Path(name))
            except OSError as exc:
                raise InputError(target, f"cannot write here: {exc.strerror or exc}") from None
        yield temps
        for tmp in temps:
            _fsync_tree(tmp)
        for tmp, target in zip(temps, paths, strict=True):
            if tmp.is_dir():
                os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes 0700
            _replace(tmp, target)
            _fsync_dir(target.parent)
    finally:
        for path in scratch:
            if path.is_dir() and not path.is_symlink():
                shutil.rmtree(path, ignore_errors=True)
            else:
                path.unlink(missing_ok=True)


@contextmanager
def atomic_path(target: str | Path, **options: bool) -> Iterator[Path]:
    """:func:`atomic_paths` for one target."""
    with atomic_paths(target, **options) as (tmp,):
        yield tmp


def write_text(target: str | Path, text: str, parents: bool = False) -> Path:
    """Write ``text`` (UTF-8) to ``target`` atomically."""
    with atomic_path(target, parents=parents) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(target)


def write_bytes(target: str | Path, data: bytes, parents: bool = False) -> Path:
    """Write ``data`` to ``target`` atomically."""
    with atomic_path(target, parents=parents) as tmp:
        tmp.write_bytes(data)
    return Path(target)


def sha256_file(path: str | Path) -> tuple[str, int]:
    """SHA-256 hex digest and size in bytes of a file, or of every file under a folder.

    A folder (a ROS 2 bag) hashes its files' relative names and contents in name
    order, so the digest identifies the whole bag. An unreadable file is an InputError.
    """
    path = Path(path)
    digest = hashlib.sha256()
    size = 0
    files = sorted(p for p in path.rglob("*") if p.is_file()) if path.is_dir() else [path]
    for file in files:
        if path.is_dir():
            digest.update(str(file.relative_to(path)).encode("utf-8") + b"\0")
        try:
            with file.open("rb") as handle:
                while chunk := handle.read(1 << 20):
                    digest.update(chunk)
                    size += len(chunk)
        except OSError as exc:
            raise InputError(file, f"cannot read: {exc.strerror or exc}") from None
    return digest.hexdigest(), size


# --------------------------------------------------------------------------- reading


def require_regular_file(path: str | Path, what: str = "file") -> Path:
    """``path`` if it is a regular file (through symlinks), else InputError.

    Checked before anything opens it: reading a named pipe blocks until a writer
    appears, a device such as /dev/zero never ends, a symlink loop is not "missing".
    """
    import stat

    p = Path(path)
    try:
        mode = p.stat().st_mode
    except FileNotFoundError:
        if p.is_symlink():
            raise InputError(p, f"{what} is a broken symbolic link") from None
        raise InputError(p, f"{what} not found") from None
    except OSError as exc:
        if exc.errno == 40:  # ELOOP
            raise InputError(p, "symbolic link loop") from None
        raise InputError(p, f"cannot read {what}: {exc.strerror or exc}") from None
    if stat.S_ISREG(mode):
        return p
    kind = special_kind(mode)
    raise InputError(p, f"{what} is {kind}, not a regular file")


def special_kind(mode: int) -> str:
    """What a non-regular file is, in words ("a named pipe", "a device", ...)."""
    import stat

    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a named pipe"
    if stat.S_ISSOCK(mode):
        return "a socket"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    return "a special file"


# --------------------------------------------------------------------------- helpers


def read_csv(source: str | Path | IO[bytes], **options: Any) -> pd.DataFrame:
    """``pandas.read_csv`` with every float parsed exactly (correctly rounded).

    Before pandas 3 the default parser can be one unit off in the last bit, so a CSV
    log would not give the observations of the same run in another format bit for
    bit; pandas 3 always parses exactly (and deprecates the option)."""
    import pandas as pd

    if int(pd.__version__.split(".")[0]) < 3:
        options.setdefault("float_precision", "round_trip")
    return pd.read_csv(source, **options)


PARQUET_MAGIC = b"PAR1"


def read_table(path: str | Path, text_columns: tuple[str, ...] = ()) -> pd.DataFrame:
    """A CSV or Parquet table: Parquet by suffix (``.parquet``, ``.pq``) or by its magic
    bytes, else CSV (:func:`read_csv`, ``text_columns`` read as text so that ids such
    as ``007`` stay as written). Raises :class:`InputError` naming the file."""
    import pandas as pd

    path = Path(path)
    if not path.exists():
        raise InputError(path, "no such file")
    if path.is_dir():
        raise InputError(path, "is a folder, expected a CSV or Parquet file")
    try:
        with path.open("rb") as fh:
            magic = fh.read(len(PARQUET_MAGIC))
    except OSError as exc:
        raise InputError(path, f"cannot read: {exc.strerror}") from None
    parquet = path.suffix.lower() in (".parquet", ".pq") or magic == PARQUET_MAGIC
    try:
        if parquet:
            return pd.read_parquet(path)
        return read_csv(path, dtype={c: str for c in text_columns})
    except Exception as exc:  # pandas/pyarrow raise many types for damaged files
        raise InputError(path, f"cannot read as {'Parquet' if parquet else 'CSV'}: {exc}") from None


def _parent(target: Path, create: bool) -> Path:
    parent = target.parent if str(target.parent) else Path(".")
    if create:
        try:
            parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(
                target, f"cannot create folder {parent}: {exc.strerror or exc}"
            ) from None
    elif not parent.is_dir():
        raise InputError(target, f"output folder {parent} does not exist")
    return parent


def _replace(tmp: Path, target: Path) -> None:
    """Rename ``tmp`` onto ``target``; an existing folder is moved aside first, so a
    failure between the two renames leaves a complete one under one of the names."""
    if not (target.is_dir() and not target.is_symlink()):
        os.replace(tmp, target)
        return
    old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=target.parent))
    os.rmdir(old)
    os.rename(target, old)
    try:
        os.rename(tmp, target)
    except BaseException:
        os.rename(old, target)
        raise
    shutil.rmtree(old, ignore_errors=True)


def _fsync_tree(path: Path) -> None:
    """Flush a file, or every file and folder under a folder, to disk."""
    if path.is_dir():
        for root, _, names in os.walk(path):
            for name in names:
                _fsync_file(Path(root) / name)
            _fsync_dir(Path(root))
    elif path.exists():
        _fsync_file(path)


def _fsync_file(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path if str(path) else ".", os.O_RDONLY)
    except OSError:  # a platform without folder handles (Windows): the rename is enough
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _read_umask() -> int:
    mask = os.umask(0o022)  # the only way to read it; set back at once, at import
    os.umask(mask)
    return mask


_UMASK = _read_umask()


def _umask() -> int:
    return _UMASK
