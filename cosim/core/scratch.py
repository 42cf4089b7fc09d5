"""Scratch folders (an unpacked FMU, an isolated child's TMPDIR, a worker's run): named by the
process that owns them, so that those of a process killed outright are found and removed.

``scratch_dir(label)`` makes ``<tmp>/cosim-<uid>-<ns>/cosim-<label>-<pid>.<start>-XXXXXXXX``: one
root per user and PID namespace (``root_name``; mode 0700, owned by the user, never a symbolic
link), the owner's process id and
its start time (clock ticks since boot, ``/proc/<pid>/stat``; 0 where there is no ``/proc``).
The caller removes the folder when it is done.  A master ended by SIGKILL cannot: the first
``scratch_dir`` of every later process removes each folder of that pattern in the root whose
owner no longer runs (no such process, or one that started at another time: a reused id).
Nothing else is deleted: not a file, not a folder of another pattern, not a live process's.
Partial cache entries (an FMU being built, an SSP being unpacked) carry the same owner tag in a
hidden name (``scratch_dir(label, where=cache folder)``) and are swept with the cache.
"""
from __future__ import annotations

import os
import re
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

#: a scratch folder's name: cosim-<label>-<pid>.<start>-<mkdtemp's random suffix>, or
#: .<label>-<pid>.<start>-<suffix> for a partial entry inside a cache folder
_NAME = re.compile(r"^(?:cosim-|\.).+-(\d+)\.(\d+)-\w+$")
_swept: set[str] = set()


def start_time(pid: int) -> int | None:
    """The process's start time in clock ticks since boot (0 without ``/proc``), None when no
    process has that id."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            return int(fh.read().rsplit(b")", 1)[1].split()[19])
    except FileNotFoundError:
        return None if os.path.isdir("/proc/self") else (0 if _exists(pid) else None)
    except (OSError, ValueError, IndexError):
        return 0


def _exists(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def root_name() -> str:
    """``cosim-<uid>``, with ``-<pid namespace>`` on Linux: processes of another PID namespace
    (another container sharing the temporary folder) have roots of their own, so that no process
    takes a live process it cannot see for a dead one."""
    try:
        ns = os.readlink("/proc/self/ns/pid").split("[", 1)[1].rstrip("]")
    except (OSError, IndexError):
        return f"cosim-{os.getuid()}"
    return f"cosim-{os.getuid()}-{ns}"


def root() -> Path | None:
    """``<tmp>/<root_name()>`` (created 0700), or None when that name is taken by something that
    is not this user's own folder (then scratch folders go into the temporary directory)."""
    path = Path(tempfile.gettempdir()) / root_name()
    try:
        path.mkdir(mode=0o700, exist_ok=True)
        st = os.lstat(path)
    except OSError:
        return None
    if not os.path.isdir(path) or os.path.islink(path) or st.st_uid != os.getuid():
        return None
    return path


def stale(folder: Path) -> list[Path]:
    """The scratch folders in ``folder`` whose owner no longer runs."""
    found = []
    for entry in os.scandir(folder):
        m = _NAME.match(entry.name)
        if m is None or not entry.is_dir(follow_symlinks=False):
            continue
        pid, start = int(m.group(1)), int(m.group(2))
        alive = start_time(pid)
        if alive is None or (start and alive and alive != start):
            found.append(Path(entry.path))
    return found


def sweep(folder: Path) -> list[Path]:
    """Remove the stale scratch folders in ``folder``; return them."""
    gone = stale(folder)
    for path in gone:
        shutil.rmtree(path, ignore_errors=True)
    return gone


def owner_tag() -> str:
    """``<pid>.<start>`` of this process, as scratch folder names carry it."""
    pid = os.getpid()
    return f"{pid}.{start_time(pid) or 0}"


def scratch_dir(label: str, where: Path | None = None) -> str:
    """A new scratch folder for ``label`` (its owner: this process); the stale folders of
    killed processes are removed first, once per process and root.  ``where``: a cache folder
    instead of the root, for a partial entry (a hidden name, ``.<label>-<owner>-XXXXXXXX``,
    swept by ``cosim.fmi.fmu_cache.evict``)."""
    if where is not None:
        return tempfile.mkdtemp(prefix=f".{label}-{owner_tag()}-", dir=where)
    folder = root()
    if folder is not None and str(folder) not in _swept:
        _swept.add(str(folder))
        sweep(folder)
    return tempfile.mkdtemp(prefix=f"cosim-{label}-{owner_tag()}-", dir=folder)


@contextmanager
def scratch_tree(label: str, where: Path | None = None) -> Iterator[Path]:
    """``scratch_dir`` as a context: the folder, removed at the end."""
    path = Path(scratch_dir(label, where))
    try:
        yield path
    finally:
        shutil.rmtree(path, ignore_errors=True)
