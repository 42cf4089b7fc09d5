"""Signal sources: Python components with no inputs and one output ``value``.

constant (value), step (initial, final, time), ramp (start_value, slope, start_time, end_time),
sine (amplitude, frequency_hz, phase_deg, offset), table (CSV file: first column time in s,
other columns named signals; ``interpolation`` "linear" or "hold", integer and Boolean columns held
by default; held constant outside the table).
Each source's output at a communication point t is the signal at t.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim.core.component import PythonComponent
from cosim.core.settings import setting


class _Source(PythonComponent):
    """A signal source: one output ``value``, the signal at t held over [t, t + h)."""

    OUTPUTS = {"value": 0.0}

    def value(self, t: float) -> float:
        raise NotImplementedError

    def setup(self, t0: float) -> None:
        self.outputs["value"] = self.value(t0)

    def step(self, t: float, h: float) -> None:
        # the value held over [t, t + h) is the signal at t (zero-order hold, like a sampler)
        self.outputs["value"] = self.value(t)

    def init_outputs(self, t0: float) -> None:
        self.outputs["value"] = self.value(t0)


@dataclass
class ConstantSettings:
    """Settings of ``constant``."""

    value: float = setting(0.0, doc="the output, in the unit of the input it drives")


@dataclass
class StepSettings:
    """Settings of ``step``."""

    initial: float = setting(0.0, doc="output before ``time``")
    final: float = setting(1.0, doc="output from ``time`` on")
    time: float = setting(0.0, unit="s", doc="time of the step")


@dataclass
class RampSettings:
    """Settings of ``ramp``."""

    start_value: float = setting(0.0, doc="output until ``start_time``")
    slope: float = setting(1.0, doc="rate of change between start_time and end_time, per second")
    start_time: float = setting(0.0, unit="s", doc="start of the ramp")
    end_time: float = setting(math.inf, unit="s", doc="end of the ramp (held after; default never)")


@dataclass
class SineSettings:
    """Settings of ``sine``: offset + amplitude sin(2 pi f t + phase)."""

    amplitude: float = setting(1.0, doc="amplitude")
    frequency_hz: float = setting(1.0, unit="Hz", min=0.0, doc="frequency f")
    phase_deg: float = setting(0.0, unit="deg", doc="phase at t = 0")
    offset: float = setting(0.0, doc="mean value")


@dataclass
class TableSettings:
    """Settings of ``table``."""

    file: str = setting("", path=True, doc="CSV file: header time,<name>,...; first column time in s")
    interpolation: str = setting("", doc="'linear', 'hold' or '' (integer and Boolean columns "
                                         "held, others linear)")


class Constant(_Source):
    """A constant: output ``value`` = ``value``."""

    Settings = ConstantSettings

    def value(self, t):
        return float(self.p("value"))


class Step(_Source):
    """A step: output ``value`` = ``initial`` before ``time`` (s), ``final`` from it on."""

    Settings = StepSettings

    def value(self, t):
        return float(self.p("final") if t >= self.p("time") - 1e-12 else self.p("initial"))


class Ramp(_Source):
    """A ramp: output ``value`` from ``start_value`` with ``slope`` between ``start_time`` and ``end_time`` (s), held outside."""

    Settings = RampSettings

    def value(self, t):
        tt = min(max(t, self.p("start_time")), self.p("end_time"))
        return float(self.p("start_value") + self.p("slope") * (tt - self.p("start_time")))


class Sine(_Source):
    """A sine: output ``value`` = offset + amplitude sin(2 pi frequency_hz t + phase_deg)."""

    Settings = SineSettings

    def value(self, t):
        w = 2 * math.pi * self.p("frequency_hz")
        return float(self.p("offset") + self.p("amplitude") * math.sin(w * t + math.radians(self.p("phase_deg"))))


class Table(PythonComponent):
    """Columns of a CSV file as outputs (header: ``time,<name>,...``).

    ``interpolation``: "linear" (between rows) or "hold" (the value of the last row at or before
    t, as fmpy treats discrete inputs); by default integer columns (every cell an integer) and
    Boolean columns (true/false) are held, published as int/bool, and the others are linear.
    Values are held constant outside the table."""

    Settings = TableSettings

    def __init__(self, name: str, **parameters):
        super().__init__(name, **parameters)
        path = Path(self.p("file"))
        mode = self.p("interpolation")
        if mode not in ("", "linear", "hold"):
            raise ValueError(f"component '{name}': interpolation must be 'linear' or 'hold', got '{mode}'")
        if not path.is_file():
            raise ValueError(f"component '{name}': table file not found: {path}")
        with open(path, newline="") as fh:
            rows = [r for r in csv.reader(fh) if r]
        if len(rows) < 2:
            raise ValueError(f"component '{name}': table {path} needs a header and at least one row")
        header = [h.strip() for h in rows[0]]
        if any(len(r) != len(header) for r in rows[1:]) or len(header) < 2:
            raise ValueError(f"component '{name}': table {path}: every row needs {len(header)} columns")
        try:
            self._t = np.array([float(r[0]) for r in rows[1:]])
            cols = {h: _column([r[i + 1].strip() for r in rows[1:]]) for i, h in enumerate(header[1:])}
        except ValueError as exc:
            raise ValueError(f"component '{name}': table {path}: {exc}") from None
        if np.any(np.diff(self._t) < 0):
            raise ValueError(f"component '{name}': table {path}: time column must not decrease")
        #: name -> (values, the same as floats, kind 'float'/'int'/'bool', held)
        self._cols = {h: (v, np.asarray(v, dtype=float), k, mode == "hold" or (mode == "" and k != "float"))
                      for h, (v, k) in cols.items()}
        self.outputs = {h: _as(k, v[0]) for h, (v, _, k, _) in self._cols.items()}

    def _at(self, t):
        i = max(int(np.searchsorted(self._t, t + 1e-12 * max(1.0, abs(t)), side="right")) - 1, 0)
        for h, (v, vf, k, held) in self._cols.items():
            self.outputs[h] = _as(k, v[i]) if held else float(np.interp(t, self._t, vf))

    def init_outputs(self, t0):
        self._at(t0)

    def step(self, t, h):
        self._at(t)


def _column(cells: list[str]) -> tuple[np.ndarray, str]:
    """A CSV column's values and kind: 'bool' (true/false), 'int' (every cell an integer) or
    'float'."""
    low = [c.lower() for c in cells]
    if all(c in ("true", "false") for c in low):
        return np.array([c == "true" for c in low], dtype=float), "bool"
    try:
        return np.array([int(c) for c in cells], dtype=object), "int"
    except ValueError:
        return np.array([float(c) for c in cells], dtype=float), "float"


def _as(kind: str, value):
    return {"bool": bool, "int": int, "float": float}[kind](value)
