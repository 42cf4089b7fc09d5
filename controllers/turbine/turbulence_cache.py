"""Generated turbulence kept across runs: a sweep's runs that share a wind (the same mean speed,
class, seed, duration, step, grid, ...) generate it once per machine.

``cached_turbulence(**arguments)`` returns what ``models.turbine.wind.generate_turbulence`` returns
for those arguments -- the same numbers bit for bit (float64 arrays stored as they are) -- from
this process's memory (the last ``MEMORY_ENTRIES`` fields), else from the worker cache folder
(``cosim.core.cache_dirs.cache_dir("worker") / "turbulence"``, one ``.npz`` per field, named by the SHA-256
of the arguments and the pyconturb version; written to a temporary name and renamed, so that two
workers generating the same field at once leave one whole file; at most ``DISK_ENTRIES`` files,
the oldest removed), else generated and stored.  Each caller gets its own copy of the arrays.
"""
from __future__ import annotations

import hashlib
import json
import os
from collections import OrderedDict
from pathlib import Path

import numpy as np

from cosim.core.cache_dirs import cache_dir
from cosim.models.turbine import wind

#: fields kept in this process's memory (a 300 s hub series at 0.05 s is 48 kB)
MEMORY_ENTRIES = 16
#: files kept in the cache folder
DISK_ENTRIES = 400

_memory: "OrderedDict[str, wind.WindField]" = OrderedDict()


def _key(arguments: dict) -> str:
    from importlib.metadata import version

    text = json.dumps({"arguments": arguments, "pyconturb": version("pyconturb")}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _copy(f: wind.WindField) -> wind.WindField:
    return wind.WindField(t=f.t.copy(), u=f.u.copy(), y=f.y.copy(), z=f.z.copy(),
                          hub_index=f.hub_index, periodic=f.periodic)


def _read(path: Path) -> wind.WindField | None:
    try:
        with np.load(path) as d:
            return wind.WindField(t=d["t"], u=d["u"], y=d["y"], z=d["z"],
                                  hub_index=int(d["hub_index"]), periodic=bool(d["periodic"]))
    except (OSError, KeyError, ValueError):  # absent, or a damaged file: generate again
        return None


def _write(path: Path, f: wind.WindField) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.npz")
        np.savez(tmp, t=f.t, u=f.u, y=f.y, z=f.z, hub_index=f.hub_index, periodic=f.periodic)
        os.replace(tmp, path)
        files = sorted(path.parent.glob("*.npz"), key=lambda p: p.stat().st_mtime)
        for old in files[:max(len(files) - DISK_ENTRIES, 0)]:
            old.unlink(missing_ok=True)
    except OSError:  # a read-only or full cache folder: the run goes on without it
        pass


def cached_turbulence(**arguments) -> wind.WindField:
    """``wind.generate_turbulence(**arguments)``, generated once per machine (module docstring)."""
    key = _key(arguments)
    field = _memory.get(key)
    if field is not None:
        _memory.move_to_end(key)
        return _copy(field)
    path = cache_dir("worker") / "turbulence" / f"{key}.npz"
    field = _read(path)
    if field is None:
        field = wind.generate_turbulence(**arguments)
        _write(path, field)
    _memory[key] = field
    while len(_memory) > MEMORY_ENTRIES:
        _memory.popitem(last=False)
    return _copy(field)
