"""The FMU cache within a size budget: entries evicted least-recently-used, never one in use.

An entry is a top-level ``*.fmu`` file of ``$COSIM_FMU_CACHE`` (an FMU built from this project's
sources or wrapped from a MuJoCo model) or a folder ``ssp/<name>-<digest>`` (an unpacked SSP).
Only entries that were checked go in: a built FMU whose binary is there, an SSP whose
``SystemStructure.ssd`` parsed and validated (``cosim.ssp.reader.read_ssp`` removes one that
failed).

- ``use(path)``: this process uses the entry: its modification time becomes now (the cache's
  "last used" clock) and a shared ``flock`` on it is held until the process ends.  False when
  the entry was evicted meanwhile (the caller builds or unpacks it again).
- ``evict()``: while the entries total more than ``COSIM_FMU_CACHE_MAX_BYTES`` (default 2 GiB,
  ``cosim.core.limits``), the least recently used one that no process holds (an exclusive
  ``flock`` without waiting succeeds) is removed.  Called after each new entry, which its
  maker holds first, so a new entry is never the one evicted.  The partial entries of a
  process killed while it built or unpacked one (hidden, owner-tagged: ``cosim.core.scratch``) go
  first.
"""
from __future__ import annotations

import fcntl
import os
import shutil
from pathlib import Path

from cosim.core.cache_dirs import cache_dir as project_cache_dir
from cosim.core.limits import limit
from cosim.core.scratch import owner_tag, sweep


def cache_dir() -> Path:
    """The FMU cache directory (created on demand)."""
    root = project_cache_dir("fmus").expanduser()
    root.mkdir(parents=True, exist_ok=True)
    return root

#: the entries this process holds: path -> open descriptor (with its shared lock)
_held: dict[str, int] = {}


def _open(path: Path) -> int | None:
    try:
        return os.open(path, os.O_RDONLY | (os.O_DIRECTORY if path.is_dir() else 0))
    except OSError:
        return None


def _same(fd: int, path: Path) -> bool:
    """Whether ``path`` still names the file or folder open as ``fd`` (not evicted)."""
    try:
        a, b = os.fstat(fd), os.stat(path)
    except OSError:
        return False
    return (a.st_dev, a.st_ino) == (b.st_dev, b.st_ino)


def use(path: str | Path) -> bool:
    """Hold the entry ``path`` for this process and mark it used now; False if it is gone."""
    path = Path(path)
    key = str(path)
    if key in _held and _same(_held[key], path):
        _touch(path)
        return True
    fd = _open(path)
    if fd is None:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_SH)  # waits only while an evictor removes it
    except OSError:  # a file system without locks: the entry is used unprotected
        pass
    if not _same(fd, path):
        os.close(fd)
        return False
    old = _held.pop(key, None)
    if old is not None:
        os.close(old)
    _held[key] = fd
    _touch(path)
    return True


def _touch(path: Path) -> None:
    """The entry's modification time -> now (a cache this user may not write keeps its times)."""
    try:
        os.utime(path)
    except OSError:
        pass


def entries(root: Path) -> list[Path]:
    """The cache's entries (not the partial ones being written: their names start with '.')."""
    found = [p for p in root.glob("*.fmu") if p.is_file()]
    ssp = root / "ssp"
    if ssp.is_dir():
        found += [p for p in ssp.iterdir() if p.is_dir() and not p.name.startswith(".")]
    return [p for p in found if not p.name.startswith(".")]


def size(path: Path) -> int:
    """Bytes of a file, or of every file under a folder."""
    if path.is_file():
        return path.stat().st_size
    return sum(f.stat().st_size for f in path.rglob("*") if f.is_file() and not f.is_symlink())


def _remove(path: Path) -> bool:
    """Remove the entry if no process holds it; True when removed."""
    fd = _open(path)
    if fd is None:
        return False
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return False  # in use (or a file system without locks: nothing is evicted)
        if not _same(fd, path):
            return False
        if path.is_dir():
            gone = path.with_name(f".evicted-{path.name}-{owner_tag()}-0")
            os.replace(path, gone)  # readers see the entry or nothing, never half of it
            shutil.rmtree(gone, ignore_errors=True)
        else:
            path.unlink()
        return True
    finally:
        os.close(fd)


def evict(root: Path | None = None) -> list[Path]:
    """Remove least-recently-used entries that no process holds until the cache fits its budget
    (``COSIM_FMU_CACHE_MAX_BYTES``); return the removed ones."""
    root = cache_dir() if root is None else root
    for folder in (root, root / "ssp"):  # partial entries of killed processes
        if folder.is_dir():
            sweep(folder)
    budget = limit("COSIM_FMU_CACHE_MAX_BYTES")
    sized = []
    for p in entries(root):
        try:
            sized.append((p.stat().st_mtime, p, size(p)))
        except OSError:  # removed by another process meanwhile
            continue
    total = sum(s for _, _, s in sized)
    removed = []
    for _, path, nbytes in sorted(sized, key=lambda e: e[0]):
        if total <= budget:
            break
        if str(path) not in _held and _remove(path):
            total -= nbytes
            removed.append(path)
    return removed
