"""The turbine NMPC's operating points: ``OperatingTable`` (rotor speed, pitch and generator torque
of ``cosim.models.turbine.operating.OperatingPoints`` on a wind grid, cached on disk by the
digest of the turbine's parameters) and ``operating_reference(turbine, wind)``.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
from pathlib import Path

import numpy as np

from cosim.controllers.mpc.jit import jit_cache_dir
from cosim.models.turbine import bem, operating
from cosim.models.turbine.operating import OperatingPoints
from cosim.models.turbine.params import turbine_params

#: wind-speed grid step of the operating-point table (m/s)
OP_GRID = 0.5
#: wind range of the operating-point table (m/s)
OP_RANGE = (3.0, 30.0)


class OperatingTable:
    """(rotor speed rad/s, pitch rad, gen torque N m HSS) of ``OperatingPoints`` on a 0.5 m/s
    wind grid, linearly interpolated between nodes (exact on them); wind clipped to 3-30 m/s.
    Nodes are computed on first use, or all at once by ``fill()`` (cached on disk by content)."""

    def __init__(self, turbine: str):
        self._points: OperatingPoints | None = None
        self.turbine = turbine
        self._nodes: dict[float, tuple[float, float, float]] = {}

    def _node(self, wind: float) -> tuple[float, float, float]:
        if wind not in self._nodes:
            if self._points is None:
                self._points = OperatingPoints(self.turbine)
            op = self._points(wind)
            self._nodes[wind] = (op["rotor_speed"], op["pitch"], op["gen_torque"])
        return self._nodes[wind]

    def fill(self) -> None:
        """Every node, read from the cache file ``table_cache_path()`` when it exists (the
        nodes were computed by this code from these turbine parameters), else computed (about
        55 steady BEM balances, seconds) and written there."""
        path = self.table_cache_path()
        try:
            self._nodes.update({float(v): tuple(n) for v, n in json.loads(path.read_text())})
        except (OSError, ValueError, TypeError):
            pass
        missing = [round(k * OP_GRID, 6) for k in range(round(OP_RANGE[0] / OP_GRID),
                                                         round(OP_RANGE[1] / OP_GRID) + 1)
                   if round(k * OP_GRID, 6) not in self._nodes]
        for v in missing:
            self._node(v)
        if missing:
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
                tmp = path.with_suffix(f".{os.getpid()}.tmp")
                tmp.write_text(json.dumps(sorted(self._nodes.items())))
                os.replace(tmp, path)        # atomic: a concurrent run reads whole files only
            except OSError:                  # a read-only cache: computed again next time
                pass

    def table_cache_path(self) -> Path:
        """operating-<sha256>.json in ``jit_cache_dir()``: the digest of the turbine's parameters
        (every field, arrays by their bytes), the grid, and the source of the modules that
        compute the nodes (steady BEM, operating points), so that a change to either is a new
        file."""
        h = hashlib.sha256()
        _digest(h, turbine_params(self.turbine))
        h.update(repr((OP_GRID, OP_RANGE)).encode())
        for mod in (bem, operating):
            h.update(Path(mod.__file__).read_bytes())
        return jit_cache_dir() / f"operating-{self.turbine}-{h.hexdigest()[:32]}.json"

    def __call__(self, wind: float) -> tuple[float, float, float]:
        v = min(max(float(wind), OP_RANGE[0]), OP_RANGE[1])
        k = math.floor(v / OP_GRID + 1e-9)
        v0 = k * OP_GRID
        a = (v - v0) / OP_GRID
        lo = self._node(round(v0, 6))
        if a < 1e-9:
            return lo
        hi = self._node(round(v0 + OP_GRID, 6))
        return tuple((1 - a) * l + a * h for l, h in zip(lo, hi))


def _digest(h, obj) -> None:
    """Feed ``obj`` (dataclasses, arrays, sequences, dicts, scalars) into the hash ``h``."""
    if dataclasses.is_dataclass(obj):
        h.update(type(obj).__name__.encode())
        for f in dataclasses.fields(obj):
            h.update(f.name.encode())
            _digest(h, getattr(obj, f.name))
    elif isinstance(obj, np.ndarray):
        h.update(f"{obj.dtype}{obj.shape}".encode())
        h.update(np.ascontiguousarray(obj).tobytes())
    elif isinstance(obj, (list, tuple)):
        h.update(f"{type(obj).__name__}{len(obj)}".encode())
        for o in obj:
            _digest(h, o)
    elif isinstance(obj, dict):
        for k in sorted(obj, key=repr):
            h.update(repr(k).encode())
            _digest(h, obj[k])
    else:
        h.update(repr(obj).encode())


def operating_reference(turbine: str, wind: float) -> tuple[float, float, float]:
    """(rotor speed rad/s, pitch rad, gen torque N m HSS) at ``wind`` (m/s), interpolated on
    the 0.5 m/s grid of ``OperatingTable`` (build one of those for many calls)."""
    return OperatingTable(turbine)(wind)
