"""Observers: see every communication point, write nothing into the simulation.

The contract (libcosim's ``observer``, under this project's names), called by ``Execution``:
- ``start(execution)``: before setup (``execution.components``, ``.t0``, ``.t_end``, ``.h``);
- ``record(t, row)``: once per communication point t (s), after the step from t is done, with
  ``row``: component -> {variable: value at t} (see ``cosim.master.algorithms``), made afresh for every
  point, so an observer may keep it (the recorder copies its values at once) but never
  changes it; the last call is at the stop time, unless the run failed;
- ``finish(execution, summary)``: on every path, with the ``RunSummary`` (``summary.error`` set if
  the run failed).

- ``Recorder`` streams rows to ``results.csv`` (header ``time`` then ``component.variable``) in
  blocks: the rows since the last write are formatted together (in C, by a writer thread:
  ``cosim.master.csv_blocks``) and written whole at least every ``flush_s`` seconds of wall time and on
  every exit path (waiting for the writer), so a row is on disk within about ``flush_s``, the
  file never ends in part of a row, and a run that fails at t = 250 s keeps its 250 s.  It also
  keeps the rows in memory (float64 blocks) for metrics and plots.
- ``Progress`` draws a one-line progress bar on a terminal.
- ``Timing`` measures the wall time of each communication step (mean and maximum).
"""
from __future__ import annotations

import csv
import io
import os
import threading
import time as _time
from pathlib import Path

import numpy as np

from cosim.core.errors import DiskFull, SimulationError
from cosim.core.progress import Bar, phase
from cosim.master.csv_blocks import BlockWriter, write_whole_rows


class Recorder:
    """Streams the chosen variables to a CSV file and keeps them as arrays.

    Per communication point one generated function (``_Layout.recorder``, the instance's
    ``record``) copies the row's values: the
    time and every output a component declares a float (``Component.float_outputs``: an FMU's
    Real/Float64 outputs) go into one flat list, the other values (other outputs, recorded
    inputs, read from the component) into a tuple per row.  Every ``WRITE_ROWS`` rows, or when a
    block is written, the flat list becomes one float64 array (a block, column by column) and
    the tuples columns.  A block is handed to a writer thread (``cosim.master.csv_blocks.BlockWriter``:
    formatted by Arrow, written with ``os.write`` in whole rows) at least every ``flush_s``
    seconds of wall time (``flush_s = 0``: every row, waiting until it is on disk), at the end
    and on ``abort`` (both wait for the writer), so a process killed at any moment leaves a file
    of complete rows."""

    #: rows gathered at most before they become a block (so that the writer formats while the
    #: master steps, rather than all at the end of a short run; and memory stays float64)
    WRITE_ROWS = 4096

    def __init__(self, path: Path | None, variables: list[tuple[str, str]], flush_s: float = 1.0):
        self.path = Path(path) if path is not None else None
        self.variables = list(variables)
        self.columns = ["time"] + [f"{c}.{v}" for c, v in self.variables]
        self.flush_s = flush_s
        self._writer: BlockWriter | None = None
        #: set by the writer thread every ``flush_s`` seconds: a block is due at the next row
        self._flush_due = False
        self._lock = threading.Lock()  # abort() may run in the interrupt watchdog's thread
        self._layout = _Layout(None, self.variables)
        #: the execution (for the time of a failed write) and the failure of a write, if any
        self._master, self._failed = None, None
        self._clear()

    def _clear(self) -> None:
        layout = self._layout
        #: the values of the float columns since the last block, row after row
        self._flat: list[float] = []
        #: per row since the last block: the values of the other columns
        self._rows: list[tuple] = []
        #: float blocks, (number of float columns, rows) each; and the other columns
        self._blocks: list[np.ndarray] = []
        self._other: list[list] = [[] for _ in layout.other]
        self._n_rows = 0
        #: rows in the file, and the blocks they fill
        self._n_written, self._blocks_written = 0, 0
        #: blocks before this one were merged (flush_s = 0 writes a block of each row)
        self._merged = 0
        self._flat_max = self.WRITE_ROWS * len(layout.floats)
        self.record = layout.recorder(self)

    def start(self, master) -> None:
        self._layout = _Layout(master.components, self.variables)
        self._clear()
        self._master, self._failed = master, None
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
            header = io.StringIO()
            csv.writer(header).writerow(self.columns)
            try:
                write_whole_rows(fd, header.getvalue().encode())
            except OSError as exc:
                os.close(fd)
                raise self._failure(exc) from None
            self._flush_due = False
            self._writer = BlockWriter(fd, tick_s=self.flush_s if self.flush_s > 0 else None,
                                       on_tick=self._tick)
            self.record = self._layout.recorder(self)  # with the flush check

    def record(self, t: float, row: dict[str, dict[str, float]]) -> None:
        self.record(t, row)  # the instance's own, made at start (``_Layout.recorder``)

    def record_block(self, block: np.ndarray) -> None:
        """Rows given as one (n, 1 + number of float columns) array, the time first
        (``cosim.master.isolation_group``: every column a float one)."""
        with self._lock:
            self._extract()
            self._blocks.append(np.array(block.T))
            self._n_rows += len(block)
        if self._writer is not None and (self._flush_due or self.flush_s <= 0):
            self._flush_due = False
            self._write_block()

    def _tick(self) -> None:
        """The flush interval has passed (called from the writer thread)."""
        self._flush_due = True

    def _row_added(self) -> None:
        """After a row: a block is due when the flush interval has passed (``flush_s = 0``:
        at every row) or ``WRITE_ROWS`` rows are gathered."""
        if self._writer is not None and (self._flush_due or self.flush_s <= 0):
            self._flush_due = False
            self._write_block(wait=self.flush_s <= 0)  # 0: each row on disk before going on
        elif len(self._flat) >= self._flat_max:
            if self._writer is not None:
                self._write_block()  # formatted by the writer while the run goes on
            else:
                with self._lock:
                    self._extract()

    def _extract(self) -> None:
        """Move the rows gathered since the last block into a float block and the columns."""
        flat, rows, layout = self._flat, self._rows, self._layout
        n = len(flat) // len(layout.floats)
        if layout.other:
            n = min(n, len(rows))  # abort() from another thread: only whole rows
        if not n:
            return
        k = n * len(layout.floats)
        block = np.array(flat[:k] if k < len(flat) else flat, dtype=float)
        del flat[:k]
        self._blocks.append(block.reshape(n, -1).T.copy())
        if layout.other:
            done, rows[:n] = rows[:n], []
            for col, values in zip(self._other, zip(*done)):
                col.extend(values)
        self._n_rows += n

    def _write_block(self, wait: bool = False) -> None:
        """Queue the rows recorded since the last block as one piece (whole rows) for the
        writer thread (``cosim.master.csv_blocks``); wait: until it is on disk."""
        with self._lock:
            if self._writer is None or self._failed is not None:
                return
            try:
                self._submit(wait)
            except OSError as exc:  # a full disk: no more writes, the rows before are whole
                raise self._failure(exc) from None

    def _failure(self, exc: OSError) -> Exception:
        """The error a failed write of results.csv ends the run with (``DiskFull`` for no
        space, a file-size limit or a quota), remembered: nothing more is written."""
        t = getattr(self._master, "time", float("nan"))
        self._failed = DiskFull(self.path, t, exc) if DiskFull.is_full(exc) else \
            SimulationError("results", t, f"cannot write {self.path}: {exc.strerror or exc}")
        return self._failed

    def _submit(self, wait: bool) -> None:
        """Queue the rows since the last block (under the lock); wait: until written."""
        self._extract()
        if self._n_rows > self._n_written:
            blocks = self._blocks[self._blocks_written:]
            floats = blocks[0] if len(blocks) == 1 else np.concatenate(blocks, axis=1)
            columns: list = [None] * len(self.columns)
            for j, values in zip(self._layout.floats, floats):
                columns[j] = values
            n0 = self._n_written
            for j, col in zip(self._layout.other, self._other):
                col = col[n0:]  # plain floats and ints print as they are
                columns[j] = col if set(map(type, col)) <= _PLAIN else list(map(_cell, col))
            self._writer.submit(columns)
            if len(self._blocks) - self._merged >= 64:  # a few small blocks become one
                self._blocks[self._merged:] = [np.concatenate(self._blocks[self._merged:], axis=1)]
                self._merged = len(self._blocks)
            self._n_written, self._blocks_written = self._n_rows, len(self._blocks)
        if wait:
            self._writer.drain()

    def flush(self) -> None:
        """Write the rows recorded so far (whole rows only) to the file."""
        self._write_block(wait=True)
        self._flush_due = False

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
                except OSError as exc:
                    if self._failed is None:
                        raise self._failure(exc) from None
                finally:
                    os.close(writer.fd)
        self._extract()

    # ------------------------------------------------------------------ access for metrics
    def array(self) -> np.ndarray:
        """(n_rows, 1 + n_variables) array of what was recorded."""
        with self._lock:
            self._extract()
        out = np.empty((self._n_rows, len(self.columns)))
        if self._blocks:
            out[:, self._layout.floats] = np.concatenate(self._blocks, axis=1).T
        for j, col in zip(self._layout.other, self._other):
            try:
                out[:, j] = np.asarray(col, dtype=float)
            except (TypeError, ValueError):  # String/Binary columns: NaN in the numeric view
                out[:, j] = [_number(x) for x in col]
        return out

    def series(self) -> dict[str, np.ndarray]:
        a = self.array()
        return {name: a[:, i] for i, name in enumerate(self.columns)}


_clock = _time.perf_counter
#: the types a CSV cell takes as they are (every other value goes through ``_cell``)
_PLAIN = {float, int}


class _Layout:
    """Where the recorder finds each column and the function that copies one row.

    ``floats``: the column indices (time, 0, first) whose values are Python floats by
    construction (the outputs named in the component's ``float_outputs``); ``other``: the
    rest (other outputs, read from the row, and recorded inputs, read from the component at the
    point, as they hold after the step's routing).  ``recorder(rec)`` makes the recorder's
    per-row function: it extends ``rec``'s flat list with the float values of the row, in
    column order, and appends the tuple of the other values (generated code, one subscript per
    value, no loop).  ``components`` None (before the run): every column an output of the row,
    none known to be a float."""

    def __init__(self, components: dict | None, variables: list[tuple[str, str]]):
        self.floats, self.other = [0], []
        #: (component, variable) of each float column after the time; (component, variable)
        #: of each other output, (None, source code) of each recorded input
        self._float_src: list[tuple[str, str]] = []
        self._other_src: list[tuple[str | None, str]] = []
        #: the components whose rows are read, and those whose inputs are read
        self._components: list[tuple[str, str]] = []
        self._env: dict = {}
        for j, (c, v) in enumerate(variables, start=1):
            comp = components[c] if components is not None else None
            if comp is None or v in comp.outputs:
                self._components.append((c, v))
                if v in getattr(comp, "float_outputs", ()):
                    self.floats.append(j)
                    self._float_src.append((c, v))
                else:
                    self.other.append(j)
                    self._other_src.append((c, v))
            else:
                name = f"c{len(self._env)}"
                self._env[name] = comp
                self.other.append(j)
                self._other_src.append((None, f"{name}.inputs[{v!r}]"))

    def recorder(self, rec: "Recorder"):
        """The function ``(t, row)`` that copies the row into ``rec``'s lists and checks
        whether a block is due (``rec._row_added``: only when the interval has passed -- a
        flag the writer thread sets, no clock read per row -- or the
        list is full)."""
        comps = list(dict.fromkeys(c for c, _ in self._components))
        code = ["def record(t, row):"]
        code += [f"    r{k} = row[{c!r}]" for k, c in enumerate(comps)]
        local = {c: f"r{k}" for k, c in enumerate(comps)}
        floats = ["t"] + [f"{local[c]}[{v!r}]" for c, v in self._float_src]
        code.append(f"    extend(({', '.join(floats)},))")
        if self._other_src:
            others = [src if c is None else f"{local[c]}[{src!r}]" for c, src in self._other_src]
            code.append(f"    append(({', '.join(others)},))")
        if rec._writer is not None and rec.flush_s <= 0:
            code.append("    rec._row_added()")
        elif rec._writer is not None:
            code += ["    if rec._flush_due or len(flat) >= flat_max:", "        rec._row_added()"]
        else:
            code += ["    if len(flat) >= flat_max:", "        rec._row_added()"]
        env = dict(self._env, extend=rec._flat.extend, append=rec._rows.append, rec=rec,
                   flat=rec._flat, flat_max=rec._flat_max)
        exec("\n".join(code), env)
        return env["record"]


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
    """The run's bar on stderr (``cosim.core.progress.Bar`` over simulated seconds): redrawn in place
    with rate and ETA on a terminal, a plain line at every tenth of the run otherwise."""

    def __init__(self, label: str, stream=None):
        self.label = label
        self.stream = stream
        self.bar = None
        self._setup = None

    def start(self, master) -> None:
        self.bar = Bar(self.label, master.t_end, "s", stream=self.stream, start=master.t0)
        names = ", ".join(f"'{n}'" for n in master.components)
        self._setup = phase(f"setting up {names} (instantiating FMUs, building NLPs)").begin()

    def record(self, t: float, row) -> None:
        if self.bar is not None:
            if self._setup is not None:  # the first row: the setup is over
                self._setup, setup = None, self._setup
                setup.end()
            self.bar.update(t)

    def finish(self, master, summary) -> None:
        if self.bar is not None:
            self.bar.close()


class Timing:
    """Wall time between consecutive communication points (one step of every component plus the
    observers before it), in s; ``figures()`` gives the mean and the maximum.  Per point: one
    clock read, one subtraction and one comparison (the mean comes from the first and the last
    point)."""

    def __init__(self):
        self._first: float | None = None
        self._last, self._n, self._max = 0.0, 0, 0.0
        #: wall time before the execution: loading the scenario, building FMUs and components, s
        #: (set by ``cosim.run.scenario_runner``)
        self.build_time_s = 0.0

    def start(self, master) -> None:
        self._first, self._n, self._max = None, 0, 0.0

    def record(self, t: float, row) -> None:
        now = _clock()
        if self._first is None:  # the first interval is setup, not a step
            self._first = now
        elif now - self._last > self._max:
            self._max = now - self._last
        self._last = now
        self._n += 1

    def record_block(self, first: float, last: float, n: int, largest: float) -> None:
        """Take over ``n`` points timed elsewhere (a child process, same clock): the first and
        the last point's clock and the largest interval between two, s."""
        if n < 1:
            return
        if self._first is None:
            self._first = first
        else:
            self._max = max(self._max, first - self._last)
        self._last, self._n, self._max = last, self._n + n, max(self._max, largest)

    def finish(self, master, summary) -> None:
        pass

    def figures(self) -> dict[str, float]:
        if self._n < 2:
            return {}
        return {"step_wall_time_mean_s": (self._last - self._first) / (self._n - 1),
                "step_wall_time_max_s": self._max}
