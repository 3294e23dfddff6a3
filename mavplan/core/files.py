"""Files: reading inputs with one-line errors, writing outputs atomically without overwriting what the user had."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from mavplan.errors import InputError


def read_text(path: str | Path, what: str) -> str:
    """The UTF-8 text of an input file (a BOM is dropped); ``InputError`` names the file and what it should be."""
    path = Path(path)
    try:
        return path.read_bytes().decode("utf-8-sig")
    except FileNotFoundError:
        raise InputError(f"{path}: no such {what} file") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a directory, not a {what} file") from None
    except UnicodeDecodeError as exc:
        raise InputError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror}") from None


def check_writable(path: str | Path, force: bool) -> Path:
    """Refuse early (before long work) an output that exists without ``force`` or whose folder is missing."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{path}: is a directory, not an output file")
    if path.exists() and not force:
        raise InputError(f"{path}: already exists; pass --force to overwrite it")
    if not path.parent.is_dir() and str(path.parent) != "":
        raise InputError(f"{path}: folder {path.parent} does not exist")
    return path


def _mode_for(path: Path) -> int:
    """An existing file keeps its permissions; a new one gets the usual 0666 less the umask."""
    try:
        return path.stat().st_mode & 0o7777
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def write_atomic(path: str | Path, data: str | bytes, force: bool = False) -> None:
    """Write ``data`` to ``path`` via a temporary file in the same folder and an atomic rename.

    A crash or error never leaves a half-written file, and an existing file is replaced only with ``force``.
    """
    path = check_writable(path, force)
    raw = data.encode("utf-8") if isinstance(data, str) else data
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent or ".")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(raw)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, _mode_for(path))
        if not force and path.exists():
            raise InputError(f"{path}: appeared while writing; pass --force to overwrite it")
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
