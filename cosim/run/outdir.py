"""Results directories: one run at a time, never over a user's files.

``claim(out, force, option)`` is a context manager around one run:
- it creates ``out`` and holds an exclusive lock (``fcntl.flock``) on ``out/.cosim.lock``, which
  names its holder (pid, host, start time); a second run into the directory gets an
  ``InputError`` naming the holder; the lock file is removed when the run ends;
- ``out/.cosim-manifest.json`` lists what the run wrote (paths relative to ``out``; a directory
  ends in ``/``): written when the run starts with the names it will write (so a run killed by
  SIGKILL is still known) and rewritten at its end with every file it made;
- ``force=None`` (library callers that own the directory, e.g. sweeps and suites) takes the
  directory as it is (files there before the run are not listed); ``force=False`` refuses a
  directory that holds an earlier run (a manifest, a lock file, or a ``scenario.toml`` written by
  cosim) and one that holds any other file (such as the user's own scenario); ``force=True``
  deletes exactly what the earlier run's manifest lists, and refuses (deleting nothing) when the
  directory holds anything else.
``option`` is how the caller spells "force" in messages: ``--force`` (the CLI) or
``force=True`` (the Python API).
"""
from __future__ import annotations

import contextlib
import datetime as _dt
import fcntl
import fnmatch
import json
import os
import socket
from pathlib import Path
from typing import Iterator

from cosim.core.errors import InputError

LOCK = ".cosim.lock"
MANIFEST = ".cosim-manifest.json"
#: the first line of a scenario.toml written by ``cosim.run.scenario_runner``
SCENARIO_MARK = "# resolved scenario, written by cosim"
#: what a run writes, declared when it starts (and assumed for a run of an older version)
RUN_FILES = ("scenario.toml", "results.csv", "metrics.json", "results.parquet", "results.mat",
             "units.json", "report.html", "plots/", "plots/*.png")


def _files(out: Path) -> list[str]:
    """Every entry under ``out`` (relative, POSIX; directories end in '/'; symbolic links are
    entries, never followed), without the lock and the manifest."""
    found = []
    for root, dirs, files in os.walk(out):
        rel = Path(root).relative_to(out)
        for d in list(dirs):
            if os.path.islink(os.path.join(root, d)):
                dirs.remove(d)
                files.append(d)
            else:
                found.append(f"{(rel / d).as_posix()}/")
        found += [(rel / f).as_posix() for f in files]
    return sorted(f for f in found if f not in (LOCK, MANIFEST))


def read_manifest(out: Path) -> list[str] | None:
    """The entries the manifest of ``out`` lists; None without a (readable) manifest."""
    try:
        data = json.loads((out / MANIFEST).read_text(encoding="utf-8"))
        files = data["files"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return [f for f in files if isinstance(f, str)] if isinstance(files, list) else None


def write_manifest(out: Path, files: list[str], complete: bool) -> None:
    """Write the manifest (whole: a temporary file renamed over it)."""
    tmp = out / f"{MANIFEST}.tmp"
    text = json.dumps({"written_by": "cosim", "complete": complete, "files": sorted(set(files))},
                      indent=1)
    tmp.write_text(text + "\n", encoding="utf-8")
    os.replace(tmp, out / MANIFEST)


def _marked(out: Path) -> bool:
    """True when ``out/scenario.toml`` was written by cosim (a run of an older version)."""
    try:
        with open(out / "scenario.toml", encoding="utf-8", errors="replace") as fh:
            return fh.readline().startswith(SCENARIO_MARK)
    except OSError:
        return False


def _listed(entry: str, listed: list[str]) -> bool:
    return any(fnmatch.fnmatchcase(entry, pattern) for pattern in listed)


def _shown(entries: list[str]) -> str:
    return ", ".join(entries[:3]) + (", ..." if len(entries) > 3 else "")


def _check(out: Path, force: bool, locked_before: bool, option: str) -> None:
    """Refuse or clear ``out`` (see the module docstring)."""
    entries = _files(out)
    listed = read_manifest(out)
    if listed is None and (locked_before or _marked(out)):
        listed = list(RUN_FILES)
    if not entries and listed is None:
        return
    out_option = "--out" if option.startswith("--") else "out="
    if listed is None:
        raise InputError(f"results directory {out} holds other files ({_shown(entries)}); "
                         f"choose a new or empty directory with {out_option}")
    if not force:
        hint = f"use {option}" if option.startswith("--") else f"pass {option}"
        raise InputError(f"results directory {out} holds an earlier run; {hint} to replace "
                         f"it or choose another directory with {out_option}")
    others = [e for e in entries if not _listed(e, listed)]
    if others:
        raise InputError(f"results directory {out} holds files the earlier run did not write "
                         f"({_shown(others)}); {option} replaces only a run's own files: move "
                         "them or choose another directory")
    for entry in sorted(entries, key=lambda e: e.count("/") - e.endswith("/"), reverse=True):
        p = out / entry.rstrip("/")
        p.rmdir() if entry.endswith("/") else p.unlink()
    (out / MANIFEST).unlink(missing_ok=True)


#: directories this process holds now: a run nested in a procedure that holds the directory
#: (e.g. the twin procedure's main run) writes into it under the outer claim
_held: set[Path] = set()


def _lock(out: Path) -> tuple[int, bool]:
    """(descriptor, whether a lock file was there before) of ``out``'s lock, held exclusively.
    A lock file removed by its last holder between our open and our lock is opened again."""
    for _ in range(10):
        locked_before = (out / LOCK).exists()
        fd = os.open(out / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 200, 0).decode("utf-8", "replace").strip() or "another process"
            os.close(fd)
            raise InputError(f"results directory {out} is in use by another run ({holder})") from None
        try:
            same = os.fstat(fd).st_ino == os.stat(out / LOCK).st_ino
        except FileNotFoundError:
            same = False
        if same:
            return fd, locked_before
        os.close(fd)
    raise InputError(f"results directory {out}: its lock file keeps changing")


@contextlib.contextmanager
def claim(out: str | Path, force: bool | None = None, option: str = "--force") -> Iterator[Path]:
    """Hold ``out`` for one run (see the module docstring); yields it as a Path."""
    out = Path(out)
    key = out.resolve()
    if key in _held:  # already held by an enclosing run of this process
        yield out
        return
    try:
        out.mkdir(parents=True, exist_ok=True)
        fd, locked_before = _lock(out)
    except OSError as exc:
        raise InputError(f"cannot write the results directory {out}: {exc.strerror or exc}") from None
    try:
        if force is not None:
            try:
                _check(out, force, locked_before, option)
            except OSError as exc:
                raise InputError(f"cannot clear the results directory {out}: {exc}") from None
        before = set(_files(out))
        kept = [f for f in read_manifest(out) or [] if f in before]
        stamp = _dt.datetime.now().isoformat(timespec="seconds")
        with contextlib.suppress(OSError):  # the holder's name only informs (a full disk)
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"pid {os.getpid()} on {socket.gethostname()}, since {stamp}\n".encode(), 0)
        _manifest(out, kept + list(RUN_FILES), False)
        _held.add(key)
        try:
            yield out
        finally:
            _held.discard(key)
            _manifest(out, kept + [f for f in _files(out) if f not in before], True)
    finally:
        with contextlib.suppress(OSError):
            os.unlink(out / LOCK)  # while still held: no other run can hold this file
        os.close(fd)  # releases the lock


def _manifest(out: Path, files: list[str], complete: bool) -> None:
    """Write the manifest; a full disk is reported by the run's own writes, not here."""
    try:
        write_manifest(out, files, complete)
    except OSError:
        with contextlib.suppress(OSError):
            (out / f"{MANIFEST}.tmp").unlink()
