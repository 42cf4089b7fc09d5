"""Progress that tells the time, on stderr: what the setup is doing, a run's and a sweep's bars.

- ``announcing(enabled)`` (a context manager, entered by ``cosim run`` / ``cosim sweep`` unless
  ``--quiet``) turns the reports on for the code inside; the Python API leaves them off.
- ``phase(text)``: a setup step that may take a while (``building FMU pendulum``, ``setting up
  component 'ctrl'``, ``compiling the NLP functions``): one line when it starts and, when it took
  a second or more, one line with its wall time (s) when it ends.
- ``Bar(label, total, unit)``: ``update(done)`` with ``done`` in ``unit`` (simulated seconds,
  runs); on a terminal one line redrawn in place with the fraction, the rate and the ETA; when
  stderr is not a terminal (a log file, CI) a plain line at every tenth of the total.

No third-party bar: the core install has neither tqdm nor rich.
"""
from __future__ import annotations

import contextlib
import sys
import time as _time
from typing import IO, Iterator

#: where reports go while ``announcing`` is on (None: off)
_stream: IO[str] | None = None
_depth = 0


@contextlib.contextmanager
def announcing(enabled: bool = True, stream: IO[str] | None = None) -> Iterator[None]:
    """Turn ``phase`` reports (and the bars that ask ``enabled()``) on for the enclosed code."""
    global _stream
    before = _stream
    _stream = (stream or sys.stderr) if enabled else None
    try:
        yield
    finally:
        _stream = before


def enabled() -> bool:
    """True inside ``announcing(True)``."""
    return _stream is not None


def _terminal(stream: IO[str]) -> bool:
    isatty = getattr(stream, "isatty", None)
    return bool(isatty and isatty())


class phase:
    """Report the setup step ``text`` (nested steps indented); nothing when not announcing.

    A context manager (``with phase("building FMU x"):``), or ``begin()`` / ``end()`` for a step
    that starts and ends in different calls."""

    def __init__(self, text: str):
        self.text = text
        self._stream: IO[str] | None = None
        self._t0 = 0.0
        self._indent = ""

    def begin(self) -> phase:
        global _depth
        self._stream = _stream
        if self._stream is None:
            return self
        self._indent = "  " * _depth
        self._stream.write(f"cosim: {self._indent}{self.text} ...\n")
        self._stream.flush()
        self._t0 = _time.perf_counter()
        _depth += 1
        return self

    def end(self) -> None:
        global _depth
        stream, self._stream = self._stream, None
        if stream is None:
            return
        _depth = max(_depth - 1, 0)
        dt = _time.perf_counter() - self._t0
        if dt >= 1.0:
            stream.write(f"cosim: {self._indent}{self.text}: {dt:.1f} s\n")
            stream.flush()

    def __enter__(self) -> phase:
        return self.begin()

    def __exit__(self, *exc: object) -> None:
        self.end()


def clock(seconds: float) -> str:
    """A duration as ``m:ss`` (``h:mm:ss`` past an hour); ``?`` when unknown."""
    if not seconds >= 0 or seconds == float("inf"):
        return "?"
    s = int(round(seconds))
    h, rest = divmod(s, 3600)
    return f"{h}:{rest // 60:02d}:{rest % 60:02d}" if h else f"{rest // 60}:{rest % 60:02d}"


class Bar:
    """A bar over ``total`` units (``unit``: "s" of simulated time, "runs"); ``update(done)``.

    ``rate`` is units per wall second since the bar started; the ETA is the rest at that rate.
    ``stream`` defaults to stderr; ``terminal`` (default: whether the stream is a tty) chooses
    between the redrawn line and the plain lines."""

    def __init__(self, label: str, total: float, unit: str, stream: IO[str] | None = None,
                 terminal: bool | None = None, start: float = 0.0):
        self.label, self.total, self.unit, self.start = label, float(total), unit, float(start)
        self.stream = stream or sys.stderr
        self.terminal = _terminal(self.stream) if terminal is None else terminal
        self._t0: float | None = None  # the clock starts at the first update
        self._last_draw = 0.0
        self._next_tenth = 1
        self._open = False

    def begin(self) -> Bar:
        """Start the clock now (default: at the first ``update``)."""
        self._t0 = _time.perf_counter()
        return self

    def fraction(self, done: float) -> float:
        span = self.total - self.start
        return 1.0 if span <= 0 else min(max((done - self.start) / span, 0.0), 1.0)

    def text(self, done: float, elapsed: float) -> str:
        """The bar's line for ``done`` units after ``elapsed`` wall seconds."""
        frac = self.fraction(done)
        rate = (done - self.start) / elapsed if elapsed > 0 else float("nan")
        eta = (self.total - done) / rate if rate > 0 else float("nan")
        amount = (f"{done:.0f}/{self.total:.0f} {self.unit}" if self.unit == "runs"
                  else f"t = {done:.2f}/{self.total:.2f} {self.unit}")
        if rate != rate:
            rate_text = "rate ?"
        elif self.unit == "s":  # simulated seconds per wall second
            rate_text = f"{rate:.3g}x real time"
        else:
            rate_text = f"{60 * rate:.3g} {self.unit}/min"
        return (f"{self.label} {100 * frac:5.1f}% {amount}, {rate_text}, "
                f"elapsed {clock(elapsed)}, ETA {clock(eta)}")

    def update(self, done: float) -> None:
        now = _time.perf_counter()
        if self._t0 is None:
            self._t0 = now
        elapsed = now - self._t0
        frac = self.fraction(done)
        if self.terminal:
            if now - self._last_draw < 0.1 and frac < 1.0:
                return
            self._last_draw = now
            width = 24
            filled = "#" * int(width * frac)
            self.stream.write(f"\r[{filled:<{width}}] {self.text(done, elapsed)}\x1b[K")
            self._open = True
        else:
            if frac * 10 < self._next_tenth - 1e-9:
                return
            while self._next_tenth <= frac * 10 + 1e-9:
                self._next_tenth += 1
            self.stream.write(f"cosim: {self.text(done, elapsed)}\n")
        self.stream.flush()

    def close(self) -> None:
        """End the redrawn line (a terminal); nothing for plain lines."""
        if self._open:
            self.stream.write("\n")
            self.stream.flush()
            self._open = False
