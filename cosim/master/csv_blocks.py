"""Blocks of results.csv rows: formatted in C, written whole, off the master's thread.

- ``format_block(columns)``: the rows of equal-length columns as CSV bytes (no header).
  float64 numpy arrays (taken without a copy) and columns of plain floats and integers are formatted by Apache Arrow's CSV writer (C++; shortest
  round-trip form of each float: ``0.1``, ``1e-7``, ``1`` for 1.0, ``nan``, ``inf``; integers
  exact), about ten times faster than Python's ``repr``; anything else (Booleans, Strings,
  Binary, integers beyond 64 bits, a column mixing integers and floats) goes through the
  ``csv`` module (floats as ``repr``, text quoted), as a row must never lose a digit.
- ``BlockWriter(fd)``: converts a block to Arrow in the caller's thread (fast, but it holds the
  GIL: done in a thread it would stall every FMI call of the master, which releases the GIL, for
  a switch interval) and writes it to a file descriptor from one background thread, in the
  order submitted, each with as many ``os.write`` calls as the kernel needs for the whole block
  (the file never ends in part of a row; a write that fails part-way, on a full disk, is cut
  back to the last complete row: ``write_whole_rows``).  Arrow formats without holding the GIL, so on a
  machine with a second core the master goes on stepping while a block is formatted.
  ``drain()`` waits for every block and raises the first write error (a full disk); the master
  drains on flush, finish and abort.  ``BlockWriter(fd, tick_s, on_tick)`` also calls ``on_tick()`` from
  that thread every ``tick_s`` seconds: the recorder's flush interval, so that the master reads
  no clock per row.
"""
from __future__ import annotations

import csv
import io
import os
import threading
import time
from collections import deque
from typing import Sequence

import numpy as np
import pyarrow as pa
import pyarrow.csv as pa_csv

#: rows end in CRLF, as the csv module (and RFC 4180) end them
_OPTIONS = pa_csv.WriteOptions(include_header=False, eol="\r\n")
_FLOAT64 = pa.float64()
_ARROW_TYPES = {frozenset({float}): _FLOAT64, frozenset({int}): pa.int64()}


def _arrow_array(col, t):
    """The Arrow array of one column (float64 or int64) from its buffer: ``pa.array`` would
    import pandas (seconds on a loaded machine) to look at a numpy array or a list."""
    values = np.ascontiguousarray(col, dtype=np.float64 if t is _FLOAT64 else np.int64)
    return pa.Array.from_buffers(t, len(values), [None, pa.py_buffer(values)])


def prepare_block(columns: Sequence):
    """What the writer thread writes for the rows ``zip(*columns)``: an Arrow table (float64
    numpy arrays, taken as they are, and plain float and integer lists, converted here, in the
    caller's thread, as the conversion holds the GIL) or the CSV bytes of the ``csv`` module
    (every other column; see the module docstring)."""
    if not len(columns) or not len(columns[0]):
        return b""
    types = [_FLOAT64 if isinstance(col, np.ndarray) and col.dtype == np.float64
             else _ARROW_TYPES.get(frozenset(map(type, col))) for col in columns]
    if all(t is not None for t in types):
        try:
            return pa.Table.from_arrays([_arrow_array(col, t) for col, t in zip(columns, types)],
                                        names=[f"c{j}" for j in range(len(columns))])
        except (OverflowError, pa.ArrowException):  # an integer beyond 64 bits
            pass
    columns = [col.tolist() if isinstance(col, np.ndarray) else col for col in columns]
    text = io.StringIO()
    # numbers unquoted (floats as repr, integers exact), String and Binary quoted text
    csv.writer(text, quoting=csv.QUOTE_NONNUMERIC, lineterminator="\r\n").writerows(zip(*columns))
    return text.getvalue().encode()


def block_bytes(block) -> memoryview:
    """The CSV text of a prepared block (Arrow formats without the GIL)."""
    if isinstance(block, bytes):
        return memoryview(block)
    sink = pa.BufferOutputStream()
    pa_csv.write_csv(block, sink, _OPTIONS)
    return memoryview(sink.getvalue())


def format_block(columns: Sequence[list]) -> bytes:
    """CSV text (bytes) of the rows ``zip(*columns)``; see the module docstring."""
    return bytes(block_bytes(prepare_block(columns)))


def write_all(fd: int, data) -> None:
    """Write every byte of ``data`` to ``fd`` (``os.write`` may write less than asked)."""
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]


def write_whole_rows(fd: int, data) -> None:
    """``write_all``; when a write fails part-way (a full disk), the file is cut back to the last
    complete row it received (the file never ends in a torn row) and the error raised."""
    start = os.lseek(fd, 0, os.SEEK_CUR)
    try:
        write_all(fd, data)
    except OSError:
        try:
            written = os.lseek(fd, 0, os.SEEK_CUR) - start
            keep = start + bytes(memoryview(data)[:written]).rfind(b"\n") + 1
            os.ftruncate(fd, keep)
            os.lseek(fd, keep, os.SEEK_SET)
        except OSError:
            pass
        raise


class BlockWriter:
    """Formats and writes blocks of columns to ``fd`` from one background thread (in order)."""

    def __init__(self, fd: int, tick_s: float | None = None, on_tick=None):
        """``on_tick()`` is called from the thread every ``tick_s`` seconds (wall time) while it
        runs (the recorder's flush interval: no clock read on the master's side)."""
        self.fd = fd
        self._tick_s, self._on_tick = tick_s, on_tick
        self._queue: deque = deque()
        self._cv = threading.Condition()
        self._busy = False
        self._error: BaseException | None = None
        #: a write failed: later blocks are dropped
        self._broken = False
        self._closed = False
        self._thread = threading.Thread(target=self._run, name="cosim-results-writer", daemon=True)
        self._thread.start()

    def submit(self, columns: list[list]) -> None:
        """Queue a block (converted here: ``prepare_block``); raise an earlier write error."""
        block = prepare_block(columns)
        with self._cv:
            self._raise()
            self._queue.append(block)
            self._cv.notify_all()

    def drain(self, timeout: float | None = None) -> None:
        """Wait until every queued block is on disk (at most ``timeout`` s); raise a write error."""
        with self._cv:
            self._cv.wait_for(lambda: not self._queue and not self._busy, timeout)
            self._raise()

    def close(self) -> None:
        """Drain, then stop the thread."""
        try:
            self.drain()
        finally:
            with self._cv:
                self._closed = True
                self._cv.notify_all()
            self._thread.join()

    def _raise(self) -> None:
        if self._error is not None:
            error, self._error = self._error, None
            raise error

    def _run(self) -> None:
        ticking = self._tick_s is not None and self._on_tick is not None
        next_tick = time.monotonic() + self._tick_s if ticking else None
        while True:
            with self._cv:
                timeout = max(0.0, next_tick - time.monotonic()) if ticking else None
                if not self._cv.wait_for(lambda: self._queue or self._closed, timeout):
                    block = None  # the interval passed with nothing to write
                elif not self._queue:
                    return
                else:
                    block = self._queue.popleft()
                    self._busy = True
            if ticking and time.monotonic() >= next_tick:
                next_tick += self._tick_s
                if next_tick <= time.monotonic():  # late by more than an interval
                    next_tick = time.monotonic() + self._tick_s
                self._on_tick()
            if block is None:
                continue
            try:
                if not self._broken:  # after a failed write nothing more: no gap in the rows
                    write_whole_rows(self.fd, block_bytes(block))
            except BaseException as exc:  # reported to the master by submit/drain
                self._error, self._broken = exc, True
            finally:
                with self._cv:
                    self._busy = False
                    self._cv.notify_all()
