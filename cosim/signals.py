"""Signal sources: Python components with no inputs and one output ``value``.

constant (value), step (initial, final, time), ramp (start_value, slope, start_time, end_time),
sine (amplitude, frequency_hz, phase_deg, offset), table (CSV file: first column time in s,
other columns named signals, linear interpolation, held constant outside the table).
Each source's output at a communication point t is the signal at t.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from cosim.component import PythonComponent


class _Source(PythonComponent):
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


class Constant(_Source):
    PARAMETERS = {"value": 0.0}

    def value(self, t):
        return float(self.p("value"))


class Step(_Source):
    PARAMETERS = {"initial": 0.0, "final": 1.0, "time": 0.0}

    def value(self, t):
        return float(self.p("final") if t >= self.p("time") - 1e-12 else self.p("initial"))


class Ramp(_Source):
    PARAMETERS = {"start_value": 0.0, "slope": 1.0, "start_time": 0.0, "end_time": math.inf}

    def value(self, t):
        tt = min(max(t, self.p("start_time")), self.p("end_time"))
        return float(self.p("start_value") + self.p("slope") * (tt - self.p("start_time")))


class Sine(_Source):
    PARAMETERS = {"amplitude": 1.0, "frequency_hz": 1.0, "phase_deg": 0.0, "offset": 0.0}

    def value(self, t):
        w = 2 * math.pi * self.p("frequency_hz")
        return float(self.p("offset") + self.p("amplitude") * math.sin(w * t + math.radians(self.p("phase_deg"))))


class Table(PythonComponent):
    """Columns of a CSV file as outputs (header: ``time,<name>,...``), linearly interpolated."""

    PARAMETERS = {"file": ""}

    def __init__(self, name: str, **parameters):
        super().__init__(name, **parameters)
        path = Path(self.p("file"))
        if not path.is_file():
            raise ValueError(f"component '{name}': table file not found: {path}")
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
        if len(rows) < 2:
            raise ValueError(f"component '{name}': table {path} needs a header and at least one row")
        header = [h.strip() for h in rows[0]]
        try:
            data = np.array([[float(x) for x in r] for r in rows[1:] if r], dtype=float)
        except ValueError as exc:
            raise ValueError(f"component '{name}': table {path}: {exc}") from None
        if data.shape[1] != len(header) or len(header) < 2:
            raise ValueError(f"component '{name}': table {path}: every row needs {len(header)} columns")
        if np.any(np.diff(data[:, 0]) < 0):
            raise ValueError(f"component '{name}': table {path}: time column must not decrease")
        self._t = data[:, 0]
        self._cols = {h: data[:, i + 1] for i, h in enumerate(header[1:])}
        self.outputs = {h: float(c[0]) for h, c in self._cols.items()}

    def _at(self, t):
        for h, c in self._cols.items():
            self.outputs[h] = float(np.interp(t, self._t, c))

    def init_outputs(self, t0):
        self._at(t0)

    def step(self, t, h):
        self._at(t)
