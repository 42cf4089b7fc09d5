"""Interrupts: SIGINT and SIGTERM end a run at the next step boundary.

``catch_interrupts(on_second)`` is a context manager installed by ``Execution.run`` for the
duration of one run (main thread only; elsewhere it does nothing) and restores the previous
handlers afterwards.  The first SIGINT or SIGTERM only sets ``Interrupts.signum``: nothing is
raised inside a component (an FMU written in Python would report a KeyboardInterrupt raised in its
callback as an FMU error), and the execution stops at the next communication point with an
``Interrupted`` error (exit code 130 for SIGINT, 143 for SIGTERM).

A second signal ends the process at once with the same exit code, after ``on_second(signum)``
(which writes the rows recorded so far).  It is seen by a watchdog thread reading the
interpreter's signal wake-up fd (``signal.set_wakeup_fd``), so it works even while the main thread
is stuck in a component's native code (an FMU step that never returns).

``ending_after_interrupt()`` is for a process that ends when its run ends (the ``cosim`` command):
once a run has been interrupted, a further SIGINT/SIGTERM -- after that run's handlers are gone,
while the results are written or the interpreter shuts down -- also ends the process at once
with 128 + signum, instead of a traceback or death by the signal (exit -2).  Before any
interrupt, signals keep their previous meaning (a KeyboardInterrupt for SIGINT).
"""
from __future__ import annotations

import contextlib
import os
import signal
import socket
import sys
import threading
from typing import Callable, Iterator

SIGNALS = (signal.SIGINT, signal.SIGTERM)

#: set when a run in this process receives its first SIGINT/SIGTERM
_interrupted = threading.Event()


def process_interrupted() -> bool:
    """True once a run in this process has been interrupted."""
    return _interrupted.is_set()


class Interrupts:
    """The first signal received during a run (None until one arrives)."""

    def __init__(self, on_second: Callable[[int], None] | None = None):
        self.signum: int | None = None
        self._on_second = on_second
        self._seen = 0

    def handler(self, signum, frame) -> None:
        """The Python-level handler (main thread): remember the signal, raise nothing."""
        if self.signum is None:
            self.signum = signum
        _interrupted.set()

    def install(self) -> None:
        """(Re-)install the handlers, e.g. after a component's library replaced them."""
        if threading.current_thread() is threading.main_thread():
            for s in SIGNALS:
                signal.signal(s, self.handler)

    def _watch(self, sock: socket.socket) -> None:
        """The watchdog: every byte is a signal number written by the C-level handler."""
        while True:
            try:
                data = sock.recv(64)
            except OSError:
                return
            if not data:
                return
            for signum in data:
                if signum not in SIGNALS:
                    continue
                self._seen += 1
                _interrupted.set()
                if self.signum is None:
                    self.signum = signum
                if self._seen >= 2:
                    try:
                        if self._on_second is not None:
                            self._on_second(signum)
                    finally:
                        os._exit(128 + signum)


#: the interrupts of the run in progress in this process (main thread), None between runs
_active: "Interrupts | None" = None


def pending_interrupt() -> int | None:
    """The signal that interrupted the run in progress (None: none, or no run): for a wait that
    must not outlast an interrupt (a child stuck in its setup)."""
    return _active.signum if _active is not None else None


@contextlib.contextmanager
def catch_interrupts(on_second: Callable[[int], None] | None = None) -> Iterator[Interrupts]:
    """Handle SIGINT/SIGTERM as described above while the block runs (main thread only)."""
    state = Interrupts(on_second)
    if threading.current_thread() is not threading.main_thread():
        yield state
        return
    previous = {s: signal.getsignal(s) for s in SIGNALS}
    reader, writer = socket.socketpair()
    writer.setblocking(False)
    old_fd = signal.set_wakeup_fd(writer.fileno(), warn_on_full_buffer=False)
    watchdog = threading.Thread(target=state._watch, args=(reader,), daemon=True,
                                name="cosim-interrupts")
    watchdog.start()
    state.install()
    global _active
    outer, _active = _active, state
    try:
        yield state
    finally:
        _active = outer
        for s, h in previous.items():
            signal.signal(s, h if h is not None else signal.SIG_DFL)
        signal.set_wakeup_fd(old_fd)
        writer.close()  # the watchdog reads EOF and ends
        watchdog.join(1.0)
        reader.close()


def _exit_now(signum: int) -> None:
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except Exception:  # a closed pipe: nothing more can be said
            pass
    os._exit(128 + signum)


@contextlib.contextmanager
def ending_after_interrupt() -> Iterator[None]:
    """While the block runs (main thread), and after it if a run was interrupted: a SIGINT/SIGTERM
    that arrives once a run has been interrupted ends the process at once (128 + signum); any
    other keeps its previous handler's meaning.  Handlers are restored at the end only if no run
    was interrupted (otherwise the process is ending and a signal must not turn into a traceback)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.getsignal(s) for s in SIGNALS}

    def handler(signum, frame):
        if _interrupted.is_set():
            _exit_now(signum)
        before = previous[signum]
        if callable(before):
            return before(signum, frame)
        if before == signal.SIG_IGN:
            return None
        signal.signal(signum, signal.SIG_DFL)  # the default action, as without this handler
        os.kill(os.getpid(), signum)

    for s in SIGNALS:
        signal.signal(s, handler)
    try:
        yield
    finally:
        if not _interrupted.is_set():
            for s, h in previous.items():
                signal.signal(s, h if h is not None else signal.SIG_DFL)
