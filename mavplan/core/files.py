"""Files: reading inputs with one-line errors, and writing a command's outputs all together or not at all.

Reading: ``read_text`` (UTF-8, a BOM dropped) and ``read_json`` (also: nesting too deep, integers too long
for Python, integers too large for a float — all ``InputError`` naming the file).

Writing: ``OutputSet`` is the one way a command writes files::

    outs = OutputSet(force=args.force)
    outs.claim("out/p.json")            # before the long work: refuse an existing file (without --force)
    ...                                 # solve, build, render
    outs.add("out/p.json", text)
    outs.commit()                       # every file appears, or none does

``commit`` writes each output to a temporary file beside it (SIGINT/SIGTERM/SIGHUP remove them), checks
every path again, then renames them all with those signals held back, so a signal cannot leave some
outputs written and others not; an error while renaming puts back what was there before.  Missing
folders are created (and removed again if nothing could be written).
"""

from __future__ import annotations

import json
import os
import signal
import tempfile
import threading
from pathlib import Path
from types import TracebackType
from typing import Any

from mavplan.errors import InputError

_SIGNALS = tuple(s for s in (signal.SIGINT, signal.SIGTERM, getattr(signal, "SIGHUP", None)) if s is not None)
READ_MAX_BYTES = 128 << 20
"""The largest input file read (128 MiB)."""
_INT_DIGITS = 300  # a JSON integer with more digits is read as a float (10**309 and beyond: inf, refused later)


def read_text(path: str | Path, what: str) -> str:
    """The UTF-8 text of an input file (a BOM is dropped); ``InputError`` names the file and what it should be."""
    path = Path(path)
    try:
        with path.open("rb") as f:
            raw = f.read(READ_MAX_BYTES + 1)  # bounded: /dev/zero or an endless pipe is no input file
        if len(raw) > READ_MAX_BYTES:
            raise InputError(f"{path}: larger than {READ_MAX_BYTES >> 20} MiB, not a {what} file")
        return raw.decode("utf-8-sig")
    except FileNotFoundError:
        raise InputError(f"{path}: no such {what} file") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a directory, not a {what} file") from None
    except UnicodeDecodeError as exc:
        raise InputError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror}") from None


def _parse_int(text: str) -> int | float:
    # Python refuses int() of more than 4,300 digits (a ValueError deep inside json), and a huge int makes
    # float()/numpy raise OverflowError later: a long integer is read as the float it denotes instead, so
    # the field's own check says "not finite" or "expected an integer" with the field's name.
    return int(text) if len(text) <= _INT_DIGITS else float(text)


def read_json(path: str | Path, what: str) -> Any:
    """Parse a JSON input file; every malformed file (syntax, nesting, numbers) is one ``InputError``."""
    text = read_text(path, what)
    try:
        return json.loads(text, parse_int=_parse_int)
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: malformed JSON at line {exc.lineno}: {exc.msg}") from None
    except RecursionError:
        raise InputError(f"{path}: JSON nested too deeply (not a valid {what} file)") from None
    except ValueError as exc:  # e.g. a number the float parser refuses
        raise InputError(f"{path}: malformed JSON: {exc}") from None


def check_writable(path: str | Path, force: bool) -> Path:
    """Refuse an output that exists without ``force``, is a folder, a symbolic link or not a regular file
    (``/dev/null``, ``/dev/stdout``: the rename would replace the node or the link), or cannot be created;
    returns it as a Path.

    A missing folder is fine when it can be created (``OutputSet.commit`` creates it): the nearest
    existing ancestor must be a writable folder.
    """
    path = Path(path)
    try:
        return _check_writable(path, force)
    except OSError as exc:  # a name too long for the filesystem, a loop of links: one line, not exit 1
        raise InputError(f"{str(path)[:80]}{'...' if len(str(path)) > 80 else ''}: cannot write: "
                         f"{exc.strerror or exc}") from None


def _check_writable(path: Path, force: bool) -> Path:
    if path.is_dir():
        raise InputError(f"{path}: is a directory, not an output file")
    if path.is_symlink():  # the rename would replace the link (/dev/stdout), not write where it points
        raise InputError(f"{path}: is a symbolic link; give the path of the file itself")
    if path.exists() and not path.is_file():  # the rename would replace the device node or pipe itself
        raise InputError(f"{path}: is not a regular file (a device, pipe or socket); give a file path")
    if path.exists() and not force:
        raise InputError(f"{path}: already exists; pass --force to overwrite it")
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise InputError(f"{path}: {parent} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(f"{path}: folder {parent} is not writable")
    return path


def _mode_for(path: Path) -> int:
    """An existing file keeps its permissions; a new one gets the usual 0666 less the umask."""
    try:
        return path.stat().st_mode & 0o7777
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


class _Signalled(BaseException):
    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


class OutputSet:
    """A command's output files, written together or not at all (see the module docstring).

    Use as a context manager: leaving the block without ``commit()`` (an error, Ctrl-C) writes nothing.
    """

    def __init__(self, *, force: bool = False) -> None:
        self.force = force
        self._claimed: dict[Path, str] = {}
        self._data: dict[Path, bytes] = {}
        self._temps: list[str] = []
        self._made_dirs: list[Path] = []

    def __enter__(self) -> "OutputSet":
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self._discard()

    def claim(self, path: str | Path) -> Path:
        """Check now (before long work) that ``path`` may be written; two outputs naming one file are refused."""
        p = check_writable(path, self.force)
        key = p.resolve()
        if key in self._claimed:
            raise InputError(f"two outputs name the same file: {self._claimed[key]}, {path}")
        self._claimed[key] = str(path)
        return p

    def add(self, path: str | Path, data: str | bytes) -> None:
        """Register ``data`` (text is written as UTF-8) for ``path``; nothing is written before ``commit``."""
        p = Path(path)
        if p.resolve() not in self._claimed:
            self.claim(p)
        self._data[p] = data.encode("utf-8") if isinstance(data, str) else bytes(data)

    @property
    def paths(self) -> list[Path]:
        return list(self._data)

    def commit(self) -> list[Path]:
        """Write every output added; returns their paths.  Raises ``InputError`` and writes nothing when a
        path became unwritable (a file appeared, without ``force``) since it was claimed."""
        handlers = self._install_handlers()
        try:
            for p in self._data:  # again: another process may have created a file during the long work
                check_writable(p, self.force)
            staged = []
            for p, raw in self._data.items():
                try:
                    staged.append((self._write_temp(p, raw), p))
                except OSError as exc:  # a full disk, a read-only folder: name the output, not the temp
                    raise InputError(f"{p}: cannot write: {exc.strerror or exc}") from None
            self._rename_all(staged)
        except _Signalled as sig:
            self._discard()
            self._restore_handlers(handlers)
            signal.raise_signal(sig.signum)  # the signal's own ending (KeyboardInterrupt for SIGINT)
            raise InputError(f"interrupted by signal {sig.signum}; nothing was written") from None
        except OSError as exc:  # a full disk, a read-only folder: one line, and nothing written
            self._discard()
            raise InputError(f"{exc.filename or 'output'}: cannot write: {exc.strerror or exc}") from None
        except BaseException:
            self._discard()
            raise
        finally:
            self._restore_handlers(handlers)
        written = list(self._data)
        self._data.clear()
        self._made_dirs.clear()
        return written

    # ------------------------------------------------------------------------------------------ inner

    def _write_temp(self, path: Path, raw: bytes) -> str:
        parent = path.parent if str(path.parent) else Path(".")
        self._make_dirs(parent)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=parent)
        self._temps.append(tmp)
        with os.fdopen(fd, "wb") as f:
            f.write(raw)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, _mode_for(path))
        return tmp

    def _make_dirs(self, folder: Path) -> None:
        missing = []
        while not folder.exists() and folder != folder.parent:
            missing.append(folder)
            folder = folder.parent
        for d in reversed(missing):
            try:
                d.mkdir()
            except FileExistsError:
                continue
            except OSError as exc:
                raise InputError(f"{d}: cannot create the output folder: {exc.strerror}") from None
            self._made_dirs.append(d)

    def _rename_all(self, staged: list[tuple[str, Path]]) -> None:
        """Rename every temp onto its path with the signals held back; on an error put the old files back."""
        blocked = _block_signals()
        done: list[tuple[Path, str | None]] = []  # (path, backup of the file it replaced)
        try:
            for _, path in staged:
                if path.exists() and not self.force:
                    raise InputError(f"{path}: appeared while writing; pass --force to overwrite it")
            for tmp, path in staged:
                backup = None
                if path.exists():
                    backup = tempfile.mktemp(prefix=f".{path.name}.", suffix=".old", dir=path.parent or ".")
                    try:
                        os.link(path, backup)  # the old file stays in place until the rename replaces it
                    except OSError:
                        os.replace(path, backup)  # a filesystem without hard links
                try:
                    os.replace(tmp, path)
                except OSError as exc:
                    raise InputError(f"{path}: cannot write: {exc.strerror or exc}") from None
                self._temps.remove(tmp)
                done.append((path, backup))
        except BaseException:
            for path, backup in reversed(done):
                if backup is not None:
                    os.replace(backup, path)
                else:
                    _unlink(path)
            raise
        finally:
            for _, backup in done:
                if backup is not None:
                    _unlink(backup)
            _unblock_signals(blocked)

    def _discard(self) -> None:
        for tmp in self._temps:
            _unlink(tmp)
        self._temps.clear()
        for d in reversed(self._made_dirs):
            try:
                d.rmdir()
            except OSError:
                pass
        self._made_dirs.clear()

    def _install_handlers(self) -> dict[int, Any] | None:
        if threading.current_thread() is not threading.main_thread():
            return None  # signal handlers can only be set from the main thread

        def on_signal(signum: int, frame: Any) -> None:
            raise _Signalled(signum)

        old = {}
        for s in _SIGNALS:
            old[s] = signal.signal(s, on_signal)
        return old

    @staticmethod
    def _restore_handlers(old: dict[int, Any] | None) -> None:
        for s, h in (old or {}).items():
            signal.signal(s, h if h is not None else signal.SIG_DFL)


def _block_signals() -> bool:
    if threading.current_thread() is not threading.main_thread():
        return False
    signal.pthread_sigmask(signal.SIG_BLOCK, _SIGNALS)
    return True


def _unblock_signals(blocked: bool) -> None:
    if blocked:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, _SIGNALS)


def _unlink(path: str | Path) -> None:
    try:
        os.unlink(path)
    except FileNotFoundError:
        pass


def write_atomic(path: str | Path, data: str | bytes, force: bool = False) -> None:
    """Write one file through ``OutputSet``: complete or not at all, an existing file only with ``force``."""
    with OutputSet(force=force) as outs:
        outs.add(path, data)
        outs.commit()
