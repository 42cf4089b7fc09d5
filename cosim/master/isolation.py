"""Out-of-process components: a proxy that runs a component in a child process.

``ProcessComponent(inner, step_timeout=None)`` takes a component that is built but not set up
(for an FMU: its model description read and its parameters checked, no native code loaded yet),
sends it to a child process (``python -m cosim.master.isolation FD``: a fresh interpreter that shares
nothing with the master, started with ``subprocess`` so that it also works inside daemonic
processes such as Dask workers) and forwards the life cycle over a socket pair wrapped in
``multiprocessing.connection.Connection``.  One round trip per step carries the step's inputs out
and its outputs back, so the master's semantics are unchanged: the real-valued ones through a
block of shared memory with a one-byte wake-up each way, anything else as a pickled message
(``cosim.master.isolation_channel``).

What can go wrong in the child becomes a ``ComponentError`` (the execution adds the component and
the time): a crash ("segmentation fault (SIGSEGV)"), an exit ("exited with status 3"), a broken
channel, or a step slower than ``step_timeout`` seconds of wall time, after which the child is
killed.  Exceptions raised by the component travel back with their type and message.  The child
runs in a process group of its own (a terminal's Ctrl-C reaches only the master, which decides
when to stop; it also ignores SIGINT), with its own temporary folder; when it ends, its group is
killed (nothing an FMU forked outlives the run) and the folder removed.  It also ends when the
master's end of the pipe closes, and, on Linux, when the master dies.

When every component of a run is isolated, or a Python component that can travel with them
(``cosim.master.isolation_riders``), and the observers allow it, the run is not stepped through these
proxies: ``cosim.master.isolation_group`` takes it whole in one child hosting them all.
"""
from __future__ import annotations

import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from multiprocessing.connection import Connection
from typing import Any

from cosim.core.component import Component
from cosim.core.errors import ComponentError, InputError
from cosim.core.interrupts import pending_interrupt
from cosim.core.scratch import scratch_dir
from cosim.master.child_limits import apply_limits, limit_note, limits_env, scenario_limits
from cosim.master.isolation_channel import (
    KINDS,
    WITH_INPUTS,
    ChildEnd,
    Layout,
    ParentEnd,
    serve,
)

#: how long a child may take to terminate its component before it is killed, s
TERMINATE_TIMEOUT_S = 10.0
#: default ``setup_timeout``: the wall-time limit of every call but a step (instantiating and
#: initialising, the initial outputs, a parameter, the metrics, a saved state), s
SETUP_TIMEOUT_S = 600.0
#: how often a wait for the child looks at the clock and for an interrupt, s
_POLL_S = 0.25

_SIGNAL_NAMES = {
    signal.SIGSEGV: "segmentation fault", signal.SIGABRT: "aborted", signal.SIGBUS: "bus error",
    signal.SIGFPE: "floating-point exception", signal.SIGILL: "illegal instruction",
    signal.SIGKILL: "killed", signal.SIGTERM: "terminated",
    signal.SIGXCPU: "CPU time limit exceeded",
}


def describe_exit(code: int) -> str:
    """What a child's return code (negative: the signal that ended it) means, in words."""
    if code < 0:
        sig = signal.Signals(-code)
        return f"{_SIGNAL_NAMES.get(sig, 'killed by a signal')} ({sig.name})"
    return f"exited with status {code}"


#: values of a component's ``isolation`` key
MODES = ("process", "none")


def default_isolation(spec: dict) -> str:
    """"process" for an FMU given by path (foreign native code: a crash must not take the master
    down), "none" for bundled plants (built from this project's sources by pythonfmu) and Python
    components (controllers and sources: the project's or the user's own Python)."""
    return "process" if "fmu" in spec else "none"


#: the longest time-out a wait can hold (poll(2) takes milliseconds as a C int: 24.8 days)
MAX_TIMEOUT_S = 1e6


def isolate(components: dict[str, Component], scenario: dict) -> None:
    """Apply the scenario's ``isolation``, ``step_timeout``, ``setup_timeout``,
    ``memory_limit_mib`` and ``cpu_limit_s`` keys (per component, all but the first with a
    ``[simulation]`` default) to ``components`` in place; InputError on bad values."""
    default_timeout = _timeout(scenario["simulation"].get("step_timeout"), "simulation.step_timeout")
    default_setup = _timeout(scenario["simulation"].get("setup_timeout"), "simulation.setup_timeout")
    for name, comp in list(components.items()):
        spec = scenario["components"][name]
        clocked = getattr(comp, "is_clocked", False)  # its clock phase runs in the master
        mode = spec.get("isolation", "none" if clocked else default_isolation(spec))
        if mode not in MODES:
            raise InputError(f"components.{name}.isolation must be 'process' or 'none', got {mode!r}")
        if clocked and mode == "process":
            raise InputError(f"components.{name}.isolation: an FMU with clocks runs in the "
                             "master's process (isolation = 'none')")
        timeout = _timeout(spec.get("step_timeout"), f"components.{name}.step_timeout")
        comp.step_timeout = default_timeout if timeout is None else timeout
        setup = _timeout(spec.get("setup_timeout"), f"components.{name}.setup_timeout")
        setup = setup or default_setup or SETUP_TIMEOUT_S
        memory, cpu = scenario_limits(spec, scenario["simulation"], name, mode == "process")
        if mode == "process":
            components[name] = ProcessComponent(comp, comp.step_timeout, setup, memory, cpu)


def _timeout(value, where: str) -> float | None:
    if value is None:
        return None
    if not (isinstance(value, (int, float)) and math.isfinite(value)
            and 0 < value <= MAX_TIMEOUT_S):
        raise InputError(f"{where} must be a positive number of seconds up to "
                         f"{MAX_TIMEOUT_S:g}, got {value!r}")
    return float(value)


class EndRequested(ComponentError):
    """The isolated component asked to end the run at ``time`` (s): a normal end (``ends_run``,
    as ``cosim.master.execution`` reads it), carried over the channel with the child's message."""

    ends_run = True

    def __init__(self, time: float, message: str):
        self.time = float(time)
        super().__init__(message)


# -------------------------------------------------------------------------------- the proxy
class ProcessComponent(Component):
    """``inner`` run in a child process; its variables and flags are mirrored here."""

    def __init__(self, inner: Component, step_timeout: float | None = None,
                 setup_timeout: float = SETUP_TIMEOUT_S, memory_limit_mib: float | None = None,
                 cpu_limit_s: float | None = None, shared_memory: bool = True):
        super().__init__(inner.name)
        self.inner_type = type(inner).__name__
        self.inputs, self.outputs = dict(inner.inputs), dict(inner.outputs)
        self.parameters = dict(inner.parameters)
        self.float_outputs = inner.float_outputs
        self.feedthrough, self.samples_at_step_start = inner.feedthrough, inner.samples_at_step_start
        self.rate, self.run_dir = inner.rate, inner.run_dir
        #: mirrored for step control and input extrapolation (``cosim.master.step_control``)
        saves = getattr(inner, "can_save_state", None)
        self._saves_state = bool(saves()) if callable(saves) else type(inner).get_state is not Component.get_state
        self.interpolates_inputs = bool(getattr(inner, "interpolates_inputs", False))
        #: wall-time limit of one step, s (past it the child is killed); None: no limit
        self.step_timeout = step_timeout
        #: wall-time limit of every other call, s (``setup_timeout``)
        self.setup_timeout = setup_timeout
        #: the child's address-space limit (RLIMIT_AS), MiB; None: none
        self.memory_limit_mib = memory_limit_mib
        #: the child's CPU-time limit (RLIMIT_CPU), s; None: none
        self.cpu_limit_s = cpu_limit_s
        self._inner: Component | None = inner
        self._proc = None
        self._conn = None
        #: the child's temporary folder (removed when it has ended)
        self._tmp: str | None = None
        #: a request was sent and its answer not received (the child may be stuck in it)
        self._busy = False
        #: the per-step calls through shared memory (``cosim.master.isolation_channel``); False:
        #: every call a pickled message (as before it; kept for the benchmarks)
        self._layout = Layout.of(inner) if shared_memory else None
        self._end: ParentEnd | None = None
        #: the calls made so far: through the shared block, as pickled messages
        self.round_trips = {"shared": 0, "pickled": 0}
        #: how the per-step calls travel (set at setup): "shared memory" or "pickled messages"
        self.channel = "pickled messages"

    # ------------------------------------------------------------------ life cycle
    def setup(self, t0: float) -> None:
        ours, theirs = socket.socketpair()
        # the child's temporary folder (its unpacked FMU): removed by the master when the child
        # has ended, however it ended (a crash, a kill at a time-out)
        self._tmp = scratch_dir(f"child-{self.name}")
        end, fds = self._open_end()
        fds = (theirs.fileno(), *fds)
        try:
            self._proc = subprocess.Popen(
                [sys.executable, "-m", "cosim.master.isolation", *map(str, fds)],
                pass_fds=fds, stdin=subprocess.DEVNULL,
                env=self._child_env(), start_new_session=True)
        except OSError as exc:
            ours.close()
            if end is not None:
                end.close()
            self._remove_tmp()
            raise ComponentError(f"cannot start its process: {exc}") from None
        finally:
            theirs.close()
            for fd in fds[1:]:
                os.close(fd)
        self._conn = Connection(ours.detach())
        self._inner.run_dir = self.run_dir
        inner, self._inner = self._inner, None
        if end is not None:  # (closed by terminate, whatever happens next)
            end.conn, self._end, self.channel = self._conn, end, "shared memory"
        try:
            self._conn.send(inner)
            if end is not None:
                self._conn.send(self._layout)
        except (OSError, EOFError):
            raise ComponentError(f"setup: its process died: {self._died()}") from None
        self._call("setup", (t0,), "setup")

    def init_outputs(self, t0: float) -> None:
        self._call("init_outputs", (t0,), "initial outputs")

    def end_initialization(self, t0: float) -> None:
        self._call("end_initialization", (t0,), "leaving initialization")

    def step(self, t: float, h: float) -> None:
        self._call("step", (t, h), f"step at t = {t:g} s", self.step_timeout)

    def set_parameter(self, name: str, value: Any) -> None:
        self._call("set_parameter", (name, value), f"setting '{name}'")
        self.parameters[name] = value

    def metrics(self) -> dict[str, Any]:
        return self._call("metrics", (), "metrics") if self._conn is not None else {}

    def can_save_state(self) -> bool:
        return self._saves_state

    def set_input_derivatives(self, derivatives: dict[str, list[float]]) -> None:
        """The inner FMU's ``set_input_derivatives`` (one round trip before its step)."""
        self._call("set_input_derivatives", (derivatives,), "setting input derivatives")

    def get_state(self) -> Any:
        return self._call("get_state", (), "saving its state")

    def set_state(self, state: Any) -> None:
        self._call("set_state", (state,), "restoring its state")

    def free_state(self, state: Any) -> None:
        if self._conn is not None:
            self._call("free_state", (state,), "freeing a saved state")

    def terminate(self) -> None:
        conn, proc, self._conn, self._proc = self._conn, self._proc, None, None
        end, self._end = self._end, None
        if proc is None:
            return
        try:
            if self._busy:  # stuck in a request (e.g. interrupted while a step hangs)
                proc.kill()
            elif proc.poll() is None:
                _ask_to_terminate(conn, end)
        except (EOFError, OSError):
            pass
        finally:
            conn.close()
            if end is not None:
                end.close()
            try:
                proc.wait(TERMINATE_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            _kill_group(proc.pid)  # what the FMU forked ends with it
            self._remove_tmp()

    def _open_end(self) -> tuple[ParentEnd | None, tuple[int, ...]]:
        """The shared block's end and the descriptors the child takes (none without one)."""
        if self._layout is not None:
            try:
                return ParentEnd.open(self._layout, str(self._tmp))
            except OSError:  # no shared memory: every call a pickled message
                pass
        return None, ()

    def _child_env(self) -> dict:
        return dict(os.environ, TMPDIR=self._tmp,
                    **limits_env(self.memory_limit_mib, self.cpu_limit_s))

    def _limit_note(self) -> str:
        """The limit the child died of, if any (``cosim.master.child_limits.limit_note``)."""
        if self._proc is None:
            return ""
        return limit_note(self._proc.pid, self._proc.poll(), self.memory_limit_mib,
                          self.cpu_limit_s)

    def _remove_tmp(self) -> None:
        tmp, self._tmp = self._tmp, None
        if tmp:
            shutil.rmtree(tmp, ignore_errors=True)

    # --------------------------------------------------------------------- channel
    def _call(self, op: str, args: tuple, what: str, timeout: float | None = None):
        """One round trip: send the inputs and the request, wait for the outputs (through the
        shared block when the call and its values allow, ``cosim.master.isolation_channel``)."""
        if self._conn is None:
            raise ComponentError(f"{what}: its process is not running")
        end = self._end
        try:
            self._busy = True
            if end is None:
                self._conn.send((op, self.inputs if op in WITH_INPUTS else None, args))
                shared = False
            else:
                shared = end.send(op, args, self.inputs)
            self.round_trips["shared" if shared else "pickled"] += 1
            self._wait(op, what, timeout)
            if end is not None and end.receive(self.outputs):
                self._busy = False
                return None
            status, outputs, value = self._conn.recv()
            self._busy = False
        except (EOFError, OSError):
            raise ComponentError(f"{what}: its process died: {self._died()}") from None
        if status == "err":
            value = (value if outputs in KINDS else f"{outputs}: {value}") + self._limit_note()
            raise KINDS.get(outputs, RuntimeError)(value)
        self.outputs.update(outputs)
        if status == "end":
            raise EndRequested(*value)
        return value

    def _wait(self, op: str, what: str, timeout: float | None) -> None:
        """Wait for the child's answer: a step at most ``timeout`` (``step_timeout``, None: no
        limit), any other call at most ``setup_timeout``, setup and the initial outputs only
        until an interrupt (a child stuck in its instantiation must not outlive a Ctrl-C; later
        calls end at the next communication point as before); past it the child is killed."""
        if op == "step":  # one wait, as short as it can be
            if not self._ready(timeout):
                self._kill()
                raise ComponentError(f"{what}: no answer within step_timeout = {timeout:g} s; "
                                     "its process was killed")
            return
        deadline = time.monotonic() + self.setup_timeout
        while not self._ready(max(0.0, min(_POLL_S, deadline - time.monotonic()))):
            if time.monotonic() >= deadline:
                self._kill()
                raise ComponentError(f"{what}: no answer within setup_timeout = "
                                     f"{self.setup_timeout:g} s; its process was killed")
            if op in ("setup", "init_outputs", "end_initialization") and pending_interrupt() is not None:
                self._kill()
                raise ComponentError(f"{what}: interrupted; its process was killed")

    def _ready(self, timeout: float | None) -> bool:
        """The child's answer is there within ``timeout`` s (None: no limit)."""
        return self._end.ready(timeout) if self._end is not None else self._conn.poll(timeout)

    def _died(self) -> str:
        try:
            return describe_exit(self._proc.wait(2.0)) + self._limit_note()
        except subprocess.TimeoutExpired:
            self._kill()
            return "its channel broke while it still ran (it was killed)"

    def _kill(self) -> None:
        self._proc.kill()
        self._proc.wait()
        _kill_group(self._proc.pid)

    def abort(self) -> None:
        """The master is about to exit at once: end the child (and its group) now."""
        if self._proc is not None:
            self._proc.kill()
            _kill_group(self._proc.pid)
            try:
                self._proc.wait(2.0)
            except subprocess.TimeoutExpired:
                return
            self._remove_tmp()


def _ask_to_terminate(conn: Connection, end: ParentEnd | None) -> None:
    """Ask the child to terminate its component; wait for its answer up to TERMINATE_TIMEOUT_S."""
    if end is None:
        conn.send(("terminate", None, ()))
        if conn.poll(TERMINATE_TIMEOUT_S):
            conn.recv()
    else:
        end.send("terminate", (), {})
        if end.ready(TERMINATE_TIMEOUT_S) and not end.receive({}):
            conn.recv()


def _kill_group(pgid: int) -> None:
    """SIGKILL to the process group the child leads (``start_new_session``): processes the FMU
    started must not outlive the run."""
    try:
        os.killpg(pgid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def _die_with_parent() -> None:
    """Linux: the kernel kills this process when the master dies, even by SIGKILL (a child
    stuck in a step never reads the closed pipe)."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def main(argv: list[str]) -> None:
    """The child: ``python -m cosim.master.isolation FD [MEMFD WAKE ANSWER]`` (FD: its end of the
    socket pair; the shared block and pipes of ``cosim.master.isolation_channel``, its layout sent
    after the component)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _die_with_parent()
    apply_limits()  # memory_limit_mib, cpu_limit_s
    conn = Connection(int(argv[1]))
    try:
        comp = conn.recv()
        end = ChildEnd(conn, [int(a) for a in argv[2:5]], conn.recv()) if len(argv) > 2 else None
    except (EOFError, OSError):
        return
    serve(conn, comp, end)


if __name__ == "__main__":
    main(sys.argv)
