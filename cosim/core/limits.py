"""Limits on what a user's input may make a run read, unpack or allocate; checked before reading.

Every limit is settable by an environment variable (a number of bytes, members or steps; ``k``,
``M``, ``G`` suffixes are powers of 1024), read when checked:

=============================  =========  ===================================================
variable                       default    limits
=============================  =========  ===================================================
``COSIM_MAX_ARCHIVE_BYTES``    2 GiB      size of an FMU or SSP file
``COSIM_MAX_MEMBER_BYTES``     1 GiB      unpacked size of one archive member
``COSIM_MAX_UNPACKED_BYTES``   2 GiB      unpacked size of all members of one archive
``COSIM_MAX_MEMBERS``          100000     number of members of one archive
``COSIM_MAX_XML_BYTES``        256 MiB    a model description or SSD (parsed in memory)
``COSIM_MAX_SCENARIO_BYTES``   16 MiB     a scenario or suite file (TOML)
``COSIM_MAX_STEPS``            1e9        communication steps of one run
``COSIM_FMU_CACHE_MAX_BYTES``  2 GiB      the FMU cache (``cosim.fmi.fmu_cache``: LRU eviction)
=============================  =========  ===================================================

- ``regular_file(path, what)``: the path names an existing regular file (not ``/dev/zero``, a
  FIFO, a socket or a directory), no larger than ``limit``; checked with ``os.stat``, which
  never blocks nor reads.
- ``archive_members(path, what)``: the members of a zip archive, checked from its central
  directory before anything is unpacked: count, sizes, and names (no absolute path, drive,
  backslash or ``..``).
- ``extract(path, dest, what)``: unpack those members, counting the bytes actually written, so an
  archive whose headers lie about the sizes stops at the limit too.

A breach is an ``InputError`` (exit code 2) naming the file and the variable that sets the limit.
"""
from __future__ import annotations

import os
import shutil
import stat
import zipfile
from pathlib import Path, PurePosixPath

from cosim.core.errors import InputError

DEFAULTS = {
    "COSIM_MAX_ARCHIVE_BYTES": 2 << 30,
    "COSIM_MAX_MEMBER_BYTES": 1 << 30,
    "COSIM_MAX_UNPACKED_BYTES": 2 << 30,
    "COSIM_MAX_MEMBERS": 100_000,
    "COSIM_MAX_XML_BYTES": 256 << 20,
    "COSIM_MAX_SCENARIO_BYTES": 16 << 20,
    "COSIM_MAX_STEPS": 10**9,
    "COSIM_FMU_CACHE_MAX_BYTES": 2 << 30,
}
_SUFFIX = {"k": 1 << 10, "m": 1 << 20, "g": 1 << 30}
_CHUNK = 1 << 20


def limit(name: str) -> int:
    """The limit of the environment variable ``name`` (its default when unset)."""
    raw = os.environ.get(name, "").strip()
    if not raw:
        return DEFAULTS[name]
    scale = _SUFFIX.get(raw[-1].lower(), 1)
    try:
        value = float(raw[:-1] if scale > 1 else raw) * scale
    except ValueError:
        value = -1.0
    if not value >= 0 or value == float("inf"):
        raise InputError(f"{name} must be a non-negative number (k, M, G suffixes allowed), "
                         f"got {raw!r}")
    return int(value)


def _size(n: int) -> str:
    for unit, scale in (("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n} bytes"


def regular_file(path: str | Path, what: str, limit_name: str | None = None) -> int:
    """The size (bytes) of the regular file ``path``; InputError if it is missing, not a regular
    file, or larger than the limit ``limit_name``."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        noun = what if what.endswith("file") else f"{what} file"
        raise InputError(f"{noun} not found: {path}") from None
    except OSError as exc:
        raise InputError(f"cannot read {what} {path}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(st.st_mode):
        kind = ("a directory" if stat.S_ISDIR(st.st_mode) else "a FIFO" if stat.S_ISFIFO(st.st_mode)
                else "a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode)
                else "a socket" if stat.S_ISSOCK(st.st_mode) else "not a file")
        raise InputError(f"{what} {path} is {kind}, not a regular file")
    if limit_name is not None and st.st_size > limit(limit_name):
        raise InputError(f"{what} {path} is {_size(st.st_size)}, more than the limit of "
                         f"{_size(limit(limit_name))} ({limit_name})")
    return st.st_size


def _entries(path: Path) -> int | None:
    """The member count the end-of-central-directory record declares (read before zipfile
    builds its member list, which takes memory per member); None if it has none."""
    try:
        with open(path, "rb") as fh:
            end = zipfile._EndRecData(fh)  # the stdlib's own reader of that record
    except (OSError, AttributeError):
        return None
    return None if not end else int(end[zipfile._ECD_ENTRIES_TOTAL])


def unsafe_name(name: str) -> bool:
    """True for a member name that could land outside the folder it is unpacked into."""
    p = PurePosixPath(name)
    return ("\\" in name or ":" in name or "\0" in name or p.is_absolute()
            or ".." in p.parts or not p.parts)


def archive_members(path: str | Path, what: str) -> list[zipfile.ZipInfo]:
    """The members of the zip archive ``path`` after the checks of the module docstring."""
    path = Path(path)
    regular_file(path, what, "COSIM_MAX_ARCHIVE_BYTES")
    n = _entries(path)
    if n is None:
        article = "an" if what[0] in "AEFHILMNORSX" else "a"  # an FMU, an SSP
        raise InputError(f"not {article} {what} (not a zip archive): {path}")
    max_members = limit("COSIM_MAX_MEMBERS")
    if n > max_members:
        raise InputError(f"{what} {path} has {n} members, more than the limit of {max_members} "
                         "(COSIM_MAX_MEMBERS)")
    try:
        with zipfile.ZipFile(path) as z:
            members = z.infolist()
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as exc:
        raise InputError(f"corrupt {what} {path}: {exc}") from None
    if len(members) > max_members:
        raise InputError(f"{what} {path} has {len(members)} members, more than the limit of "
                         f"{max_members} (COSIM_MAX_MEMBERS)")
    max_member, total = limit("COSIM_MAX_MEMBER_BYTES"), 0
    for m in members:
        if unsafe_name(m.filename):
            raise InputError(f"{what} {path}: illegal member path '{m.filename}' (absolute, "
                             "a drive, a backslash, '..' or empty)")
        if m.file_size > max_member:
            raise InputError(f"{what} {path}: member '{m.filename}' unpacks to "
                             f"{_size(m.file_size)}, more than the limit of {_size(max_member)} "
                             "(COSIM_MAX_MEMBER_BYTES)")
        total += m.file_size
    _check_total(total, path, what)
    return members


def _check_total(total: int, path: Path, what: str) -> None:
    max_total = limit("COSIM_MAX_UNPACKED_BYTES")
    if total > max_total:
        raise InputError(f"{what} {path} unpacks to more than {_size(max_total)} "
                         f"(COSIM_MAX_UNPACKED_BYTES)")


def read_member(path: str | Path, name: str, what: str) -> bytes:
    """One member of a checked archive, at most ``COSIM_MAX_XML_BYTES`` long (model
    descriptions and SSDs are parsed in memory)."""
    max_xml = limit("COSIM_MAX_XML_BYTES")
    members = {m.filename: m for m in archive_members(path, what)}
    if name not in members:
        raise InputError(f"{what} {path} has no {name}")
    if members[name].file_size > max_xml:
        raise InputError(f"{what} {path}: {name} is {_size(members[name].file_size)}, more "
                         f"than the limit of {_size(max_xml)} (COSIM_MAX_XML_BYTES)")
    try:
        with zipfile.ZipFile(path) as z, z.open(members[name]) as fh:
            data = fh.read(max_xml + 1)
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as exc:
        raise InputError(f"corrupt {what} {path}: {exc}") from None
    if len(data) > max_xml:
        raise InputError(f"{what} {path}: {name} is larger than its header says")
    return data


def extract(path: str | Path, dest: str | Path, what: str) -> None:
    """Unpack the checked archive ``path`` into the existing folder ``dest``, stopping with an
    InputError when the bytes written pass a member's or the total limit (a lying header) or a
    member is corrupt.  The caller removes ``dest`` on failure."""
    path, dest = Path(path), Path(dest)
    members = archive_members(path, what)
    max_member, max_total = limit("COSIM_MAX_MEMBER_BYTES"), limit("COSIM_MAX_UNPACKED_BYTES")
    total = 0
    try:
        with zipfile.ZipFile(path) as z:
            for m in members:
                target = dest.joinpath(*PurePosixPath(m.filename).parts)
                if m.is_dir():
                    target.mkdir(parents=True, exist_ok=True)
                    continue
                target.parent.mkdir(parents=True, exist_ok=True)
                written = 0
                with z.open(m) as src, open(target, "wb") as out:
                    while chunk := src.read(_CHUNK):
                        written += len(chunk)
                        total += len(chunk)
                        if written > min(max_member, m.file_size) or total > max_total:
                            raise InputError(f"{what} {path}: member '{m.filename}' unpacks to "
                                             "more than its header or the limits say "
                                             "(COSIM_MAX_MEMBER_BYTES, COSIM_MAX_UNPACKED_BYTES)")
                        out.write(chunk)
                mode = (m.external_attr >> 16) & 0o777
                if mode & 0o111:
                    os.chmod(target, 0o755)
    except (zipfile.BadZipFile, ValueError, EOFError, NotImplementedError) as exc:
        raise InputError(f"corrupt {what} {path}: {exc}") from None
    except (IsADirectoryError, NotADirectoryError, FileExistsError) as exc:
        raise InputError(f"{what} {path}: a member is both a file and a folder "
                         f"({Path(exc.filename or '?').name})") from None


def remove_tree(folder: str | Path | None) -> None:
    """Delete a folder made for an unpacked archive (nothing when None or gone)."""
    if folder:
        shutil.rmtree(folder, ignore_errors=True)


def check_steps(duration: float, step: float, where: str) -> int:
    """The number of steps of ``step`` s in ``duration`` s; InputError when it is not a finite
    number within ``COSIM_MAX_STEPS``."""
    max_steps = limit("COSIM_MAX_STEPS")
    try:
        n = duration / step
    except (OverflowError, ZeroDivisionError):
        n = float("inf")
    if not n <= max_steps:
        raise InputError(f"{where}: {duration:g} s in steps of {step:g} s is more than "
                         f"{max_steps:g} steps (COSIM_MAX_STEPS)")
    return round(n)


def plain_name(name: str) -> None:
    """A scenario name names its results folder (``results/<name>``): no path in it."""
    if (not name or name in (".", "..") or any(c in name for c in "/\\\0")
            or not name.isprintable()):
        shown = name.encode("unicode_escape").decode()
        raise InputError(f"name = '{shown}' must be a plain name (no '/', '\\', '..' or control "
                         "characters): it names the results folder")
