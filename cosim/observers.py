"""Observers: see every communication point, write nothing into the simulation.

The contract (libcosim's ``observer``, under this project's names), called by ``Execution``:
- ``start(execution)``: before setup (``execution.components``, ``.t0``, ``.t_end``, ``.h``);
- ``record(t, row)``: once per communication point t (s), after the step from t is done, with
  ``row``: component -> {variable: value at t} (see ``cosim.algorithms``), made afresh for every
  point, so an observer may keep it (the recorder does, until it extracts a block) but never
  changes it; the last call is at the stop time, unless the run failed;
- ``finish(execution, summary)``: on every path, with the ``RunSummary`` (``summary.error`` set if
  the run failed).

- ``Recorder`` streams rows to ``results.csv`` (header ``time`` then ``component.variable``) in
  blocks: the rows since the last write are formatted together (in C, by a writer thread:
  ``cosim.csv_blocks``) and written whole at least every ``flush_s`` seconds of wall time and on
  every exit path (waiting for the writer), so a row is on disk within about ``flush_s``, the
  file never ends in part of a row, and a run that fails at t = 250 s keeps its 250 s.  It also keeps the rows in memory for metrics and plots.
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
from operator import itemgetter
from pathlib import Path

import numpy as np

from cosim.csv_blocks import BlockWriter, write_all



class Recorder:
    """Streams the chosen variables to a CSV file and keeps them as arrays.

    Per communication point it keeps the row (a fresh dict per point, see ``cosim.algorithms``)
    and the recorded inputs' values; the columns are extracted block-wise (C-level ``map`` over
    the rows) when a block is written, or every ``BLOCK`` rows, and kept column by column.
    A block is handed to a writer thread (``cosim.csv_blocks.BlockWriter``: formatted by Arrow,
    written with ``os.write`` in whole rows) at least every ``flush_s`` seconds of wall time
    (``flush_s = 0``: every row, waiting until it is on disk), at the end and on ``abort`` (both
    wait for the writer), so a process killed at any moment leaves a file of complete rows."""

    #: rows kept as row dicts at most (then extracted into columns), bounding the memory
    BLOCK = 256
    #: rows handed to the writer thread at most (so that it formats while the master steps,
    #: rather than all at the end of a short run)
    WRITE_ROWS = 4096

    def __init__(self, path: Path | None, variables: list[tuple[str, str]], flush_s: float = 1.0):
        self.path = Path(path) if path is not None else None
        self.variables = list(variables)
        self.columns = ["time"] + [f"{c}.{v}" for c, v in self.variables]
        self.flush_s = flush_s
        #: recorded values column by column ("time" first); rows [:_n_written] are in the file
        self._cols: list[list] = [[] for _ in self.columns]
        self._n_written = 0
        #: (t, row, recorded input values) since the last extraction
        self._pending: list[tuple[float, dict, tuple]] = []
        self._writer: BlockWriter | None = None
        self._last_flush = 0.0
        self._master = None
        #: per recorded variable: (column, component, variable, from the row (an output) or
        #: the index among the recorded inputs)
        self._sources: list[tuple[int, str, str, int | None]] = []
        self._inputs = lambda: ()
        self._lock = threading.Lock()  # abort() may run in the interrupt watchdog's thread

    def start(self, master) -> None:
        self._master = master
        self._sources, self._inputs = _compile_columns(master.components, self.variables)
        self._cols, self._n_written, self._pending = [[] for _ in self.columns], 0, []
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
            header = io.StringIO()
            csv.writer(header).writerow(self.columns)
            write_all(fd, header.getvalue().encode())
            self._writer = BlockWriter(fd)
            self._last_flush = _clock()

    def record(self, t: float, row: dict[str, dict[str, float]]) -> None:
        pending = self._pending
        pending.append((t, row, self._inputs()))
        if self._writer is not None:
            now = _clock()
            if now - self._last_flush > self.flush_s:
                self._write_block(wait=self.flush_s <= 0)  # 0: each row on disk before going on
                self._last_flush = now
                return
        if len(pending) >= self.BLOCK:
            with self._lock:
                self._extract()
            if self._writer is not None and len(self._cols[0]) - self._n_written >= self.WRITE_ROWS:
                self._write_block()  # formatted by the writer while the run goes on

    def _extract(self) -> None:
        """Move the pending rows into the columns."""
        pending, self._pending = self._pending, []
        if not pending:
            return
        cols = self._cols
        cols[0].extend(map(itemgetter(0), pending))
        rows = list(map(itemgetter(1), pending))
        inputs = None
        for j, comp, var, k in self._sources:
            if k is None:
                cols[j].extend(map(itemgetter(var), map(itemgetter(comp), rows)))
            else:
                inputs = inputs or list(map(itemgetter(2), pending))
                cols[j].extend(map(itemgetter(k), inputs))

    def _write_block(self, wait: bool = False) -> None:
        """Queue the rows recorded since the last block as one piece (whole rows) for the
        writer thread (``cosim.csv_blocks``); wait: until it is on disk."""
        with self._lock:
            if self._writer is None:
                return
            self._extract()
            n0 = self._n_written
            columns = [col[n0:] for col in self._cols]
            if columns[0]:
                self._n_written += len(columns[0])
                for j, col in enumerate(columns):  # plain floats and ints print as they are
                    if not set(map(type, col)) <= _PLAIN:
                        columns[j] = list(map(_cell, col))
                self._writer.submit(columns)
            if wait:
                self._writer.drain()

    def flush(self) -> None:
        """Write the rows recorded so far (whole rows only) to the file."""
        self._write_block(wait=True)
        self._last_flush = _clock()

    def abort(self) -> None:
        """The process is about to end at once: write what is recorded."""
        self._write_block(wait=True)

    def finish(self, master, summary) -> None:
        if self._writer is not None:
            try:
                self._write_block()
            finally:
                writer, self._writer = self._writer, None
                try:
                    writer.close()
                finally:
                    os.close(writer.fd)
        self._extract()

    # ------------------------------------------------------------------ access for metrics
    def array(self) -> np.ndarray:
        """(n_rows, 1 + n_variables) array of what was recorded."""
        self._extract()
        if not self._cols[0]:
            return np.zeros((0, len(self.columns)))
        try:
            return np.asarray(self._cols, dtype=float).T
        except (TypeError, ValueError):  # String/Binary columns: NaN in the numeric view
            return np.asarray([[_number(x) for x in col] for col in self._cols], dtype=float).T

    def series(self) -> dict[str, np.ndarray]:
        a = self.array()
        return {name: a[:, i] for i, name in enumerate(self.columns)}


_clock = _time.perf_counter
#: the types a CSV cell takes as they are (every other value goes through ``_cell``)
_PLAIN = {float, int}


def _compile_columns(components: dict, variables: list[tuple[str, str]]):
    """(sources, inputs): per recorded variable (column, component, variable, None for an output
    -- read from the row -- or its index among the recorded inputs), and a function returning
    the recorded inputs' current values as a tuple."""
    sources, inputs = [], []
    for j, (c, v) in enumerate(variables, start=1):
        if v in components[c].outputs:
            sources.append((j, c, v, None))
        else:
            sources.append((j, c, v, len(inputs)))
            inputs.append((components[c], v))
    if not inputs:
        return sources, tuple
    return sources, lambda: tuple(comp.inputs[v] for comp, v in inputs)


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
        now = _clock()
        last, self._last = self._last, now
        if last is None:  # the first interval is setup, not a step
            return
        dt = now - last
        self._n += 1
        self._sum += dt
        if dt > self._max:
            self._max = dt

    def finish(self, master, summary) -> None:
        pass

    def figures(self) -> dict[str, float]:
        if not self._n:
            return {}
        return {"step_wall_time_mean_s": self._sum / self._n, "step_wall_time_max_s": self._max}
