"""Owning an output folder (``--out``): checked before anything is written, locked while written.

The rules every command that writes a folder follows (``run``, ``paper``, ``sweep``):

- the folder is checked first, without writing: an empty name, an existing file, or an
  output file that would replace one of the run's own input files (the scenario, the
  URDF) is an :class:`~stickslip.exceptions.OutputError` naming it;
- a command with named outputs (``run``) writes into a new folder, an empty one or one of
  its previous outputs (a folder holding one of those names), never among other files;
- nothing in it is touched until the run has validated and can start (:class:`Claim`);
- while a run writes it, it holds a lock file (:data:`LOCK_NAME`, an ``flock`` released
  by the kernel when the process dies): a second run into the same folder fails with a
  message naming the folder and the first run's process id;
- once the lock is held, temporary files that killed runs left behind (``.NAME.*.tmp``
  of :func:`~stickslip.results.io.atomic_path`, for the command's own output names
  ``NAME`` only) are removed.
"""

from __future__ import annotations

import fnmatch
import os
from collections.abc import Iterable
from pathlib import Path

from .exceptions import OutputError

LOCK_NAME = ".stickslip.lock"


def temp_patterns(names: Iterable[str]) -> tuple[str, ...]:
    """Glob patterns of the temporary files :func:`~stickslip.results.io.atomic_path`
    makes for outputs named ``names`` (themselves glob patterns, e.g. ``"*.npz"``)."""
    return tuple(f".{name}.*.tmp" for name in names)


def check_out(out: str | os.PathLike | None, outputs: Iterable[str] = (),
              inputs: Iterable[str | os.PathLike | None] = (), what: str = "--out", *,
              own_only: bool = False) -> Path:
    """Check that ``out`` can be a folder of outputs named ``outputs``; write nothing.

    Args:
        out: the folder (need not exist).
        outputs: the file names the command writes into it.
        inputs: files the command reads (None entries are ignored); none may be replaced.
        what: how the folder is named in messages.
        own_only: refuse an existing folder that holds files but none of ``outputs``
            (not a previous output folder of the command: the user's own files).

    Raises:
        OutputError: ``out`` is empty, is (or lies under) a file, an output would
            replace an input file, or (``own_only``) it is someone else's folder.
    """
    outputs = tuple(outputs)
    if out is None or not str(out).strip():
        raise OutputError(f"{what} is empty: name an output folder (e.g. {what} runs/a)")
    path = Path(out)
    for parent in (path, *path.parents):
        if parent.exists() and not parent.is_dir():
            raise OutputError(f"cannot write the output folder {path} ({what}): {parent} is "
                              "a file, not a folder")
        if parent.exists():
            break
    mine = {str(Path(p).resolve()): Path(p) for p in inputs if p is not None}
    for name in outputs:
        target = str((path / name).resolve())
        if target in mine:
            also = "" if Path(mine[target]).name == name else f" (as its {name})"
            raise OutputError(f"{what} {path}: the run would overwrite its own input file "
                              f"{mine[target]}{also}; choose another folder")
    if own_only and path.is_dir():
        _check_own(path, outputs, what)
    return path


def _check_own(path: Path, outputs: tuple[str, ...], what: str) -> None:
    """Refuse a folder with visible files none of which is one of ``outputs``."""
    others = []
    try:
        for entry in os.scandir(path):
            if any(fnmatch.fnmatchcase(entry.name, name) for name in outputs):
                return  # a previous output folder: written over as before
            if not entry.name.startswith("."):  # a lock, temporaries, .DS_Store
                others.append(entry.name)
    except OSError as exc:
        raise OutputError(f"cannot read the output folder {path} ({what}): "
                          f"{exc.strerror or exc}") from None
    if others:
        shown = ", ".join(sorted(others)[:3]) + (", ..." if len(others) > 3 else "")
        raise OutputError(f"{what} {path} is a folder of other files ({shown}), not a previous "
                          f"run's: name a new or empty folder (e.g. {what} "
                          f"{path / 'run1'}) so that {', '.join(outputs)} are not written "
                          "among them")


class OutLock:
    """An exclusive lock on an output folder, held from :meth:`acquire` to :meth:`release`."""

    def __init__(self, out: Path, stale: Iterable[str] = ()) -> None:
        self.out = Path(out)
        self.file = self.out / LOCK_NAME
        self.stale = tuple(stale)  # glob patterns of temporary files to clean
        self.fd: int | None = None

    def acquire(self) -> OutLock:
        """Create the folder, take its lock, then clean stale temporary files.

        Raises:
            OutputError: another live process holds the lock, or the folder cannot be
                written.
        """
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX: no locking there
            return self
        try:
            self.out.mkdir(parents=True, exist_ok=True)
            while True:
                fd = os.open(self.file, os.O_RDWR | os.O_CREAT, 0o666)
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    owner = os.read(fd, 32).decode(errors="replace").strip() or "?"
                    os.close(fd)
                    raise OutputError(f"{self.out} is busy: another stickslip run (process "
                                      f"{owner}) is writing to it; wait for it or choose "
                                      "another folder") from None
                try:  # the holder before us may have removed the file meanwhile
                    same = os.path.samestat(os.fstat(fd), os.stat(self.file))
                except FileNotFoundError:
                    same = False
                if same:
                    break
                os.close(fd)
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
            self.fd = fd
            clean_stale(self.out, self.stale)
        except OSError as exc:
            raise OutputError(f"cannot write the output folder {self.out}: "
                              f"{exc.strerror or exc}") from None
        return self

    def release(self) -> None:
        """Remove the lock file and let go of the lock (idempotent)."""
        if self.fd is None:
            return
        self.file.unlink(missing_ok=True)
        os.close(self.fd)
        self.fd = None

    def __enter__(self) -> OutLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def clean_stale(out: Path, patterns: Iterable[str]) -> list[Path]:
    """Remove the temporary files of killed runs that match ``patterns`` from ``out``
    (call with its lock held)."""
    removed = []
    for pattern in patterns:
        for tmp in Path(out).glob(pattern):
            if tmp.is_file():
                tmp.unlink(missing_ok=True)
                removed.append(tmp)
    return removed


class Claim:
    """An observer that takes the folder when the simulation starts (after validation).

    Passed to :func:`~stickslip.simulation.simulate` among its observers: its
    ``on_start`` runs once the run has been validated (options, budgets, guards) and is
    about to start, so an input rejected before that leaves the folder as it was.
    """

    def __init__(self, out: Path, stale: Iterable[str] = ()) -> None:
        self.lock = OutLock(out, stale)

    def on_start(self, robot, options) -> None:
        self.lock.acquire()

    def release(self) -> None:
        self.lock.release()
