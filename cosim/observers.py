"""Observers: see every communication point, write nothing into the simulation.

The contract (libcosim's ``observer``, under this project's names), called by ``Execution``:
- ``start(execution)``: before setup (``execution.components``, ``.t0``, ``.t_end``, ``.h``);
- ``record(t, row)``: once per communication point t (s), after the step from t is done, with
  ``row``: component -> {variable: value at t} (see ``cosim.algorithms``); the last call is at the
  stop time, unless the run failed;
- ``finish(execution, summary)``: on every path, with the ``RunSummary`` (``summary.error`` set if
  the run failed).

- ``Recorder`` streams rows to ``results.csv`` (header ``time`` then ``component.variable``) in
  blocks: the rows since the last write are formatted together and written whole (one write, then
  a flush) at least every ``flush_s`` seconds of wall time and on every exit path, so a row is on
  disk within ``flush_s``, the file never ends in part of a row, and a run that fails at
  t = 250 s keeps its 250 s.  It also keeps the rows in memory for metrics and plots.
- ``Progress`` draws a one-line progress bar on a terminal.
- ``Timing`` measures the wall time of each communication step (mean and maximum).
"""
from __future__ import annotations

import csv
import io
import sys
import time as _time
from pathlib import Path
from typing import Any

import numpy as np

from cosim.system import tuple_getter


class Recorder:
    """Streams the chosen variables to a CSV file and keeps them as arrays."""

    def __init__(self, path: Path | None, variables: list[tuple[str, str]], flush_s: float = 1.0):
        self.path = Path(path) if path is not None else None
        self.variables = list(variables)
        self.columns = ["time"] + [f"{c}.{v}" for c, v in self.variables]
        self.flush_s = flush_s
        self._rows: list[list[float]] = []
        #: rows[:_n_written] are in the file
        self._n_written = 0
        self._fh = None
        self._last_flush = 0.0
        self._master = None
        #: the columns compiled at start: (component, from the row (outputs) or its inputs,
        #: getter of a tuple of values), one entry per run of consecutive columns of one source
        self._plan: list[tuple[str, bool, Any]] = []

    def start(self, master) -> None:
        self._master = master
        self._plan = _compile_columns(master.components, self.variables)
        self._rows, self._n_written = [], 0
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._fh = open(self.path, "w", newline="")
            csv.writer(self._fh).writerow(self.columns)
            self._fh.flush()
            self._last_flush = _clock()

    def record(self, t: float, row: dict[str, dict[str, float]]) -> None:
        comps = self._master.components
        values = [t]
        try:
            for c, from_row, get in self._plan:
                values.extend(get(row[c] if from_row else comps[c].inputs))
        except KeyError:  # a component changed its variables: look each one up
            values = [t] + [row[c][v] if v in row[c] else comps[c].inputs[v] for c, v in self.variables]
        self._rows.append(values)
        if self._fh is not None:
            now = _clock()
            if now - self._last_flush > self.flush_s:
                self._write_block()
                self._last_flush = now

    def _write_block(self) -> None:
        """Write the rows recorded since the last block in one piece and flush it."""
        block = self._rows[self._n_written:]
        if not block:
            return
        self._n_written += len(block)
        columns = list(zip(*block))
        for j, col in enumerate(columns):  # plain floats and ints print as they are
            if not set(map(type, col)) <= _PLAIN:
                columns[j] = tuple(map(_cell, col))
        text = io.StringIO()
        # numbers unquoted (floats as repr, integers exact), String and Binary quoted text
        csv.writer(text, quoting=csv.QUOTE_NONNUMERIC).writerows(zip(*columns))
        self._fh.write(text.getvalue())
        self._fh.flush()

    def finish(self, master, summary) -> None:
        if self._fh is not None:
            try:
                self._write_block()
            finally:
                self._fh.close()
                self._fh = None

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


_clock = _time.perf_counter
#: the types a CSV cell takes as they are (every other value goes through ``_cell``)
_PLAIN = {float, int}


def _compile_columns(components: dict, variables: list[tuple[str, str]]) -> list[tuple[str, bool, Any]]:
    """Group consecutive recorded variables of one component and one source (its outputs as in
    the row, or its inputs) into (component, from_row, getter) entries."""
    runs: list[tuple[str, bool, list[str]]] = []
    for c, v in variables:
        from_row = v in components[c].outputs
        if runs and runs[-1][0] == c and runs[-1][1] == from_row:
            runs[-1][2].append(v)
        else:
            runs.append((c, from_row, [v]))
    return [(c, from_row, tuple_getter(vs)) for c, from_row, vs in runs]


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
