"""Results directories: one run at a time, never over a user's files.

``claim(out, force)`` is a context manager around one run:
- it creates ``out`` and holds an exclusive lock (``fcntl.flock``) on ``out/.cosim.lock``, which
  names its holder (pid, host, start time); a second run into the directory gets an
  ``InputError`` naming the holder;
- ``force=None`` (library callers that own the directory, e.g. sweeps and suites) takes the
  directory as it is; ``force=False`` refuses a directory that holds an earlier run (a lock file,
  or a ``scenario.toml`` written by cosim) and one that holds
  any other file (such as the user's own scenario); ``force=True`` first deletes what an earlier
  run left there (the lock stays), but still refuses a directory that is not a run's.
"""
from __future__ import annotations

import contextlib
import datetime as _dt
import fcntl
import os
import shutil
import socket
from pathlib import Path
from typing import Iterator

from cosim.errors import InputError

LOCK = ".cosim.lock"
#: the first line of a scenario.toml written by ``cosim.runner``
SCENARIO_MARK = "# resolved scenario, written by cosim"


def is_run_directory(out: Path, locked_before: bool) -> bool:
    """True when ``out`` holds what a cosim run leaves (``locked_before``: it had a lock file)."""
    if locked_before:
        return True
    sc = out / "scenario.toml"
    try:
        with open(sc, encoding="utf-8", errors="replace") as fh:
            marked = fh.readline().startswith(SCENARIO_MARK)
    except OSError:
        marked = False
    return marked


def _check(out: Path, force: bool, locked_before: bool) -> None:
    entries = sorted(p.name for p in out.iterdir() if p.name != LOCK)
    if not entries:
        return
    if not is_run_directory(out, locked_before):
        shown = ", ".join(entries[:3]) + (", ..." if len(entries) > 3 else "")
        raise InputError(f"results directory {out} holds other files ({shown}); "
                         "choose a new or empty directory with --out")
    if not force:
        raise InputError(f"results directory {out} holds an earlier run; use --force to replace "
                         "it or choose another directory with --out")
    for name in entries:
        p = out / name
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
        else:
            p.unlink()


#: directories this process holds now: a run nested in a procedure that holds the directory
#: (e.g. the twin procedure's main run) writes into it under the outer claim
_held: set[Path] = set()


@contextlib.contextmanager
def claim(out: str | Path, force: bool | None = None) -> Iterator[Path]:
    """Hold ``out`` for one run (see the module docstring); yields it as a Path."""
    out = Path(out)
    key = out.resolve()
    if key in _held:  # already held by an enclosing run of this process
        yield out
        return
    try:
        out.mkdir(parents=True, exist_ok=True)
        locked_before = (out / LOCK).exists()
        fd = os.open(out / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise InputError(f"cannot write the results directory {out}: {exc.strerror or exc}") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 200, 0).decode("utf-8", "replace").strip() or "another process"
            raise InputError(f"results directory {out} is in use by another run ({holder})") from None
        if force is not None:
            try:
                _check(out, force, locked_before)
            except OSError as exc:
                raise InputError(f"cannot clear the results directory {out}: {exc}") from None
            except InputError:
                if not locked_before:  # leave a user's directory as it was
                    (out / LOCK).unlink(missing_ok=True)
                raise
        stamp = _dt.datetime.now().isoformat(timespec="seconds")
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"pid {os.getpid()} on {socket.gethostname()}, since {stamp}\n".encode(), 0)
        _held.add(key)
        try:
            yield out
        finally:
            _held.discard(key)
    finally:
        os.close(fd)  # releases the lock
