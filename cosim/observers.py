"""Observers: see every communication point, write nothing into the simulation.

The contract (libcosim's ``observer``, under this project's names), called by ``Execution``:
- ``start(execution)``: before setup (``execution.components``, ``.t0``, ``.t_end``, ``.h``);
- ``record(t, row)``: once per communication point t (s), after the step from t is done, with
  ``row``: component -> {variable: value at t} (see ``cosim.algorithms``); the last call is at the
  stop time, unless the run failed;
- ``finish(execution, summary)``: on every path, with the ``RunSummary`` (``summary.error`` set if
  the run failed).

- ``Recorder`` streams rows to ``results.csv`` (header ``time`` then ``component.variable``),
  flushing at least every ``flush_s`` seconds of wall time and on every exit path, so a run that
  fails at t = 250 s keeps its 250 s.  It also keeps the rows in memory for metrics and plots.
- ``Progress`` draws a one-line progress bar on a terminal.
- ``Timing`` measures the wall time of each communication step (mean and maximum).
"""
from __future__ import annotations

import csv
import io
import os
import sys
import threading
import time as _time
from pathlib import Path

import numpy as np


class Recorder:
    """Streams the chosen variables to a CSV file and keeps them as arrays.

    Rows are formatted into a memory buffer and written to the file with ``os.write`` in whole
    rows (at least every ``flush_s`` seconds of wall time, at the end, and on ``abort``), so a
    process killed at any moment leaves a file of complete rows."""

    def __init__(self, path: Path | None, variables: list[tuple[str, str]], flush_s: float = 1.0):
        self.path = Path(path) if path is not None else None
        self.variables = list(variables)
        self.columns = ["time"] + [f"{c}.{v}" for c, v in self.variables]
        self.flush_s = flush_s
        self._rows: list[list[float]] = []
        self._fd: int | None = None
        self._buf = io.StringIO()
        self._writer = None
        self._last_flush = 0.0
        self._master = None
        self._lock = threading.Lock()  # abort() may run in the interrupt watchdog's thread

    def start(self, master) -> None:
        self._master = master
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
            self._buf = io.StringIO()
            csv.writer(self._buf).writerow(self.columns)
            # numbers unquoted (floats as repr, integers exact), String and Binary quoted text
            self._writer = csv.writer(self._buf, quoting=csv.QUOTE_NONNUMERIC)
            self.flush()

    def record(self, t: float, row: dict[str, dict[str, float]]) -> None:
        comps = self._master.components
        values = [t]
        for c, v in self.variables:
            out = row[c]
            values.append(out[v] if v in out else comps[c].inputs[v])
        self._rows.append(values)
        if self._writer is not None:
            with self._lock:
                self._writer.writerow([_cell(x) for x in values])
            now = _time.perf_counter()
            if now - self._last_flush > self.flush_s:
                self.flush()

    def flush(self) -> None:
        """Write the buffered rows (whole rows only) to the file."""
        with self._lock:
            if self._fd is None:
                return
            data = self._buf.getvalue().encode()
            self._buf.seek(0)
            self._buf.truncate()
            self._write(data)
        self._last_flush = _time.perf_counter()

    def _write(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            view = view[os.write(self._fd, view):]

    def abort(self) -> None:
        """The process is about to end at once: write what is buffered."""
        self.flush()

    def finish(self, master, summary) -> None:
        if self._fd is not None:
            try:
                self.flush()
            finally:
                os.close(self._fd)
                self._fd = None

    # ------------------------------------------------------------------ access for metrics
    def array(self) -> np.ndarray:
        """(n_rows, 1 + n_variables) array of what was recorded."""
        if not self._rows:
            return np.zeros((0, len(self.columns)))
        try:
            return np.asarray(self._rows, dtype=float)
        except (TypeError, ValueError):  # String/Binary columns: NaN in the numeric view
            return np.asarray([[_number(x) for x in r] for r in self._rows], dtype=float)

    def series(self) -> dict[str, np.ndarray]:
        a = self.array()
        return {name: a[:, i] for i, name in enumerate(self.columns)}


def _cell(x):
    """One CSV cell: a float as its repr, an integer exact (64 bits and beyond), a Boolean as
    1/0, a String as text (quoted), Binary as hex text (quoted)."""
    if isinstance(x, bool):
        return int(x)
    if isinstance(x, (int, str)):
        return x
    if isinstance(x, bytes):
        return x.hex()
    if isinstance(x, np.generic):
        return _cell(x.item())
    return float(x)


def _number(x) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return float("nan")


class Progress:
    """A progress bar on stderr when it is a terminal (nothing otherwise)."""

    def __init__(self, label: str, stream=None):
        self.label = label
        self.stream = stream or sys.stderr
        self.enabled = hasattr(self.stream, "isatty") and self.stream.isatty()
        self._last = 0.0

    def start(self, master) -> None:
        self._t0, self._t1 = master.t0, master.t_end

    def record(self, t: float, row) -> None:
        if not self.enabled:
            return
        now = _time.perf_counter()
        if now - self._last < 0.1 and t < self._t1:
            return
        self._last = now
        frac = (t - self._t0) / (self._t1 - self._t0)
        bar = "#" * int(30 * frac)
        self.stream.write(f"\r{self.label} [{bar:<30}] {100 * frac:5.1f}%  t = {t:.2f} s")
        self.stream.flush()

    def finish(self, master, summary) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()


class Timing:
    """Wall time between consecutive communication points (one step of every component plus the
    observers before it), in s; ``figures()`` gives the mean and the maximum."""

    def __init__(self):
        self._last: float | None = None
        self._n, self._sum, self._max = 0, 0.0, 0.0

    def start(self, master) -> None:
        self._last = None

    def record(self, t: float, row) -> None:
        now = _time.perf_counter()
        if self._last is not None:  # the first interval is setup, not a step
            dt = now - self._last
            self._n, self._sum, self._max = self._n + 1, self._sum + dt, max(self._max, dt)
        self._last = now

    def finish(self, master, summary) -> None:
        pass

    def figures(self) -> dict[str, float]:
        if not self._n:
            return {}
        return {"step_wall_time_mean_s": self._sum / self._n, "step_wall_time_max_s": self._max}
