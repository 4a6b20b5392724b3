"""Writing a run's outputs safely: temporary names renamed when complete, no silent overwrite,
one writer per folder.

The lock: every command that writes into an output folder holds ``DIR/.ppfc-mj.lock`` while it
runs (:func:`lock_out_dir`; :func:`prepare_out_dir` takes it, and so does a sweep's store). The
file names its owner (PID, host, command, start time) and is held with ``flock``: a second
``ppfc-mj`` process given the same folder is refused in one line naming the owner. The kernel
drops the ``flock`` of a process that dies, even by SIGKILL, so a lock file left behind by a
killed process is stale: the next command takes it over and says so on stderr. The lock is
released (and the file removed) when the command ends (:func:`release_out_dirs`, which
``ppfc-mj`` calls on every exit) or, at the latest, when the process exits.
"""

from __future__ import annotations

import atexit
import errno
import fcntl
import json
import math
import os
import socket
import sys
import time
from pathlib import Path
from typing import Any

from ppfc_mj.errors import PpfcError

__all__ = [
    "OutputError",
    "OutLock",
    "LOCK_FILE",
    "lock_out_dir",
    "refuse_in_use",
    "release_out_dirs",
    "prepare_out_dir",
    "holds_run",
    "default_out_dir",
    "write_json_atomic",
    "write_text_atomic",
    "json_safe",
    "OUTPUT_FILES",
    "COMPARE_FILES",
    "CLAIMS_FILES",
]

COMPARE_FILES = ("compare.json", "compare.csv", "compare.rrd")  # what `ppfc-mj compare` writes
CLAIMS_FILES = ("claims.json", "claims.md")  # what `ppfc-mj claims` writes
OUTPUT_FILES = ("summary.json", "recording.rrd", "error.txt", "scenario.yaml", *COMPARE_FILES,
                *CLAIMS_FILES)  # fmt: skip
"""Files that mark a folder as holding an earlier run's (or comparison's) outputs."""


class OutputError(PpfcError):
    """The output folder cannot be used (it holds an earlier run, or is not writable)."""


def holds_run(out: Path) -> list[str]:
    """The run outputs already in ``out`` (empty: it holds no earlier run)."""
    return [name for name in OUTPUT_FILES if (out / name).exists()]


LOCK_FILE = ".ppfc-mj.lock"
"""The lock file of an output folder (see the module docstring)."""
_HELD: dict[str, OutLock] = {}  # the folders this process holds, by resolved path


class OutLock:
    """This process's hold on an output folder (:func:`lock_out_dir`); a context manager.

    Attributes:
        path: the lock file; stale: the owner line of a killed process whose lock was taken
            over (``None`` when the folder was free).
    """

    def __init__(self, path: Path, fd: int, stale: str | None) -> None:
        self.path, self.fd, self.stale, self.pid = path, fd, stale, os.getpid()
        self._depth = 1

    def release(self) -> None:
        """Remove the lock file and drop the lock (only in the process that took it)."""
        if self.fd < 0 or os.getpid() != self.pid:
            return
        _HELD.pop(str(self.path.parent.resolve()), None)
        try:
            if os.path.samestat(os.fstat(self.fd), os.stat(self.path)):
                self.path.unlink()
        except OSError:
            pass
        os.close(self.fd)
        self.fd = -1

    def __enter__(self) -> OutLock:
        return self

    def __exit__(self, *exc: object) -> None:
        self._depth -= 1
        if self._depth <= 0:
            self.release()


def _owner_line() -> str:
    command = " ".join(["ppfc-mj", *sys.argv[1:]]) if sys.argv else "ppfc-mj"
    started = time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime())
    return f"pid {os.getpid()} on {socket.gethostname()}, {command[:200]}, since {started}"


def lock_out_dir(out: Path, *, nest: bool = True) -> OutLock:
    """Hold ``out`` (created if missing) for this process: refused while another process holds
    it, a stale lock of a killed process taken over (see the module docstring). Taking a folder
    this process already holds again is allowed (the outermost ``with`` releases it; with
    ``nest=False`` it is only looked up, which is how :func:`prepare_out_dir` holds a folder).

    Usage, for a command that writes into a folder of its own::

        with lock_out_dir(out):
            ...  # write the files

    Raises:
        OutputError: another process holds ``out``; or ``out`` cannot be created or written.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise OutputError(f"{out}: exists and is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{out}: cannot create the output folder: {exc.strerror}") from None
    held = _HELD.get(str(out.resolve()))
    if held is not None and held.fd >= 0:
        held._depth += 1 if nest else 0
        return held
    path = out / LOCK_FILE
    for _ in range(10):  # another process may remove the file between our open and our flock
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise OutputError(f"{out}: cannot write in the output folder: {exc.strerror}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            owner = _read_owner(fd)
            os.close(fd)
            if exc.errno not in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                raise OutputError(f"{out}: cannot lock the output folder: {exc.strerror}") from None
            raise OutputError(_in_use(out, owner)) from None
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(path))
        except OSError:
            same = False
        if same:
            break
        os.close(fd)  # we locked a file its owner had just removed: take the new one
    else:
        raise OutputError(f"{out}: cannot lock the output folder (it keeps changing)")
    stale = _read_owner(fd) or None
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, (_owner_line() + "\n").encode(), 0)
    except OSError as exc:
        os.close(fd)
        raise OutputError(f"{out}: cannot write in the output folder: {exc.strerror}") from None
    if stale:
        print(f"ppfc-mj: note: {out}: took over the stale lock of a process that no longer runs "
              f"({stale})", file=sys.stderr)  # fmt: skip
    lock = OutLock(path, fd, stale)
    _HELD[str(out.resolve())] = lock
    return lock


def _read_owner(fd: int) -> str:
    try:
        return os.pread(fd, 1000, 0).decode(errors="replace").strip()
    except OSError:
        return ""


def release_out_dirs() -> None:
    """Release every output folder this process holds (``ppfc-mj`` calls it on every exit)."""
    for lock in list(_HELD.values()):
        lock.release()


atexit.register(release_out_dirs)


def prepare_out_dir(out: Path, force: bool) -> None:
    """Create ``out`` and hold it (:func:`lock_out_dir`, until :func:`release_out_dirs` or the
    process exits, or within a ``with lock_out_dir(out)`` until its end); refuse when it already
    holds a run's outputs unless ``force``.

    Raises:
        OutputError: an earlier run's outputs (without ``force``), another process writing
            there, a folder that cannot be created or written.
    """
    _refuse(out, force)  # before the lock: a refusal touches nothing, not even the mtime
    held = str(out.resolve()) in _HELD
    lock = lock_out_dir(out, nest=False)
    try:
        _refuse(out, force)  # once held, again: another process may have written meanwhile
        if not os.access(out, os.W_OK):
            raise OutputError(f"{out}: the output folder is not writable")
    except OutputError:
        if not held:
            lock.release()
        raise


def _refuse(out: Path, force: bool) -> None:
    if out.exists() and not out.is_dir():
        raise OutputError(f"{out}: exists and is not a directory")
    refuse_in_use(out)
    existing = holds_run(out)
    if existing and not force:
        raise OutputError(
            f"{out}: already holds an earlier run ({', '.join(existing)}); "
            "choose another --out or pass --force to overwrite"
        )


def refuse_in_use(out: Path) -> None:
    """Raise the "in use" :class:`OutputError` when another process holds ``out``; change
    nothing (no file made, none locked for longer than the look).

    Raises:
        OutputError: another process holds ``out`` (its owner named).
    """
    held = _HELD.get(str(Path(out).resolve()))
    if held is not None and held.fd >= 0:
        return
    try:
        fd = os.open(Path(out) / LOCK_FILE, os.O_RDONLY)
    except OSError:
        return  # no lock file: free
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except OSError:
        owner = _read_owner(fd)
        raise OutputError(_in_use(out, owner)) from None
    finally:
        os.close(fd)


def _in_use(out: Path, owner: str) -> str:
    return (f"{out}: in use by another ppfc-mj process ({owner or 'owner unknown'}); wait for "
            "it to end, or choose another --out")  # fmt: skip


def default_out_dir(base: Path, stem: str) -> Path:
    """``base/stem``, or ``base/stem-2``, ``-3``... if an earlier run already used that name."""
    out = base / stem
    k = 2
    while out.exists() and holds_run(out):
        out = base / f"{stem}-{k}"
        k += 1
    return out


def json_safe(value: Any) -> Any:
    """``value`` with every NaN or infinite float replaced by ``None`` (JSON has no NaN)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def write_json_atomic(path: Path, data: dict[str, Any]) -> None:
    """Write JSON to ``path.tmp`` and rename it over ``path`` once complete.

    Non-finite floats (a diverged run) are written as ``null``. An error or Ctrl-C part-way
    leaves ``path`` as it was and no temporary file behind.
    """
    write_text_atomic(path, json.dumps(json_safe(data), indent=2, allow_nan=False) + "\n")


def write_text_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path.tmp`` and rename it over ``path`` once complete (an error or
    Ctrl-C part-way leaves ``path`` as it was and no temporary file behind)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    except BaseException as exc:
        tmp.unlink(missing_ok=True)
        if isinstance(exc, OSError):
            raise OutputError(f"{path}: cannot write: {exc.strerror or exc}") from None
        raise
