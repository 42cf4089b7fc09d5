"""A whole run of isolated components in one child process, its rows streamed back in shared memory.

When every component of an execution is isolated (``isolation = "process"``, the default for an
FMU given by path) or a Python component that can travel with them (``cosim.master.isolation_riders``)
and nothing in the parent needs them between steps (the observers are the
recorder with float columns only, the step timing and the progress bar; the manipulators only
the scenario's events; no ``memory_limit_mib`` or ``cpu_limit_s``, no step-size control or input extrapolation), ``plan_group`` returns a ``GroupRun``: one child
(``python -m cosim.master.isolation_child FD MEMFD``) hosts all the components and runs the same
``Execution`` on them (same algorithm, routing, events, rollback: the same rows, bit for bit),
writing every row into a ring of float64 rows in shared memory (``os.memfd_create``, ``ROWS``
rows) as it is computed.  The parent copies the rows to its recorder a block at a time, so a run
costs what an in-process one does, and nothing crosses the process boundary per step.

Containment is that of ``cosim.master.isolation``: the child runs in a session of its own, ignores
SIGINT, dies with the parent, keeps its own temporary folder; a crash, an exit, a step slower
than its component's ``step_timeout`` (the child marks each call in the shared header; the
parent watches it move) or a setup slower than ``setup_timeout`` ends the run with the
component named (the one the header says was being called), the time, the reason, and every row
computed before it kept (they are in shared memory already).  An interrupt in the parent sets a
flag the child reads at the next row.
"""
from __future__ import annotations

import os
import socket
import subprocess
import sys
import threading
import time
from multiprocessing.connection import Connection

import numpy as np

from cosim.core.errors import InputError, Interrupted, SimulationError
from cosim.core.scratch import scratch_dir
from cosim.master.isolation import (
    TERMINATE_TIMEOUT_S,
    ProcessComponent,
    _kill_group,
    describe_exit,
)
from cosim.master.isolation_channel import create_block
from cosim.master.isolation_riders import can_ride, child_paths, take_back
from cosim.master.observers import Progress, Recorder, Timing, _Layout

#: rows the ring holds; the child tells the parent every ``NOTIFY`` rows and waits when full
ROWS, NOTIFY = 8192, 2048
#: the shared header (int64): rows written, rows consumed, stop signal, phase (0 setup,
#: 1 stepping), the component being called, calls made, the child waits for room
_W, _C, _STOP, _PHASE, _COMP, _CALLS, _WAIT = range(7)
_HEADER = 8
#: how often the parent looks at the header while it waits, s
_POLL_S = 0.05


def plan_group(execution) -> "GroupRun | None":
    """A ``GroupRun`` for ``execution`` when its whole run can be taken in one child, else None."""
    comps = execution.components
    isolated = [c for c in comps.values() if type(c) is ProcessComponent]
    if not isolated or not all(c._inner is not None and c.memory_limit_mib is None
                               and c.cpu_limit_s is None for c in isolated):
        return None
    if len(isolated) < len(comps) and not all(type(c) is ProcessComponent or can_ride(c)
                                              for c in comps.values()):
        return None  # Python components that cannot travel (``cosim.master.isolation_riders``)
    if execution.algorithm_name is None or len(execution.manipulators) != 1:
        return None
    if execution.step_controller is not None or execution.algorithm.extrapolation is not None:
        return None  # step-size control and input extrapolation: the loop in the parent
    recorders = [o for o in execution.observers if type(o) is Recorder]
    if len(recorders) != 1 or not all(type(o) in (Recorder, Timing, Progress)
                                      for o in execution.observers):
        return None
    if _Layout(comps, recorders[0].variables).other:  # a non-float column: the rows path
        return None
    return GroupRun(execution, recorders[0])


class GroupRun:
    """The parent's side: start the child, stream its rows to the observers, report its end."""

    def __init__(self, execution, recorder: Recorder):
        self.ex, self.recorder = execution, recorder
        self.names = list(execution.components)
        #: float64 values per row: the time and the recorder's float columns
        self.width = len(_Layout(execution.components, recorder.variables).floats)
        self._proc: subprocess.Popen | None = None
        self._conn: Connection | None = None
        self._tmp: str | None = None
        self._consumed = 0
        #: the child sent its summary (it ends by itself; else it is killed at the end)
        self._done = False
        #: abort() may run in the interrupt watchdog's thread while the loop copies rows
        self._lock = threading.Lock()

    # ------------------------------------------------------------------------- the run
    def simulate(self, summary, wall0: float, interrupts) -> None:
        """What ``Execution._simulate`` does, with the loop in the child."""
        ex = self.ex
        for obs in ex.observers:
            obs.start(ex)
        self._start()
        try:
            done = self._follow(interrupts)
        finally:
            self._consume()
        self._finish(done, summary, wall0)

    def _spec(self) -> dict:
        ex = self.ex
        inner = {}
        for name, proxy in ex.components.items():
            if type(proxy) is not ProcessComponent:  # a Python component riding along
                inner[name] = proxy
                continue
            proxy._inner.run_dir = proxy.run_dir
            inner[name], proxy._inner = proxy._inner, None
        riders = [n for n, c in ex.components.items() if type(c) is not ProcessComponent]
        return {"components": inner, "riders": riders, "connections": list(ex.connections), "step": ex.h,
                "stop_time": ex.t_end, "start_time": ex.t0, "algorithm": ex.algorithm_name,
                "events": list(ex.manipulators[0].events), "rollback": ex.algorithm.rollback,
                "component_timing": ex.component_timing, "variables": self.recorder.variables}

    def _start(self) -> None:
        size = (_HEADER + ROWS * self.width) * 8
        self._tmp = scratch_dir("child-group")   # swept by the next run if we are killed
        self._map, fd = create_block(size, self._tmp, "cosim-rows")
        self.header = np.frombuffer(self._map, dtype=np.int64, count=_HEADER)
        self.data = np.frombuffer(self._map, dtype=np.float64, offset=_HEADER * 8).reshape(ROWS, -1)
        ours, theirs = socket.socketpair()
        try:
            self._proc = subprocess.Popen(
                [sys.executable, "-m", "cosim.master.isolation_child", str(theirs.fileno()), str(fd)],
                pass_fds=(theirs.fileno(), fd), stdin=subprocess.DEVNULL,
                env=dict(os.environ, TMPDIR=self._tmp), start_new_session=True)
        except OSError as exc:
            raise SimulationError(self.names[0], self.ex.t0, f"cannot start its process: {exc}",
                                  "setup") from None
        finally:
            theirs.close()
            os.close(fd)
        self._conn = Connection(ours.detach())
        try:
            self._conn.send(child_paths())
            self._conn.send(self._spec())
        except (OSError, EOFError):
            pass  # the child died: _follow reports how

    def _follow(self, interrupts) -> dict | None:
        """Wait for the child's end, copying rows as they come and watching the time-outs;
        the child's summary (None if it died)."""
        comps = self.ex.components
        setup_limit = max(getattr(c, "setup_timeout", 0.0) for c in comps.values())  # riders: none
        setup_deadline = time.monotonic() + setup_limit
        calls, since = -1, time.monotonic()
        while True:
            ready = self._conn.poll(_POLL_S)
            if ready:
                try:
                    msg = self._conn.recv()
                except (EOFError, OSError):
                    return None
                if msg[0] == "done":
                    self._done = True
                    return msg[1]
            self._consume()
            if ready and msg[0] == "full":
                self._conn.send(("more",))
            if interrupts.signum is not None:
                self.header[_STOP] = interrupts.signum
            now, h = time.monotonic(), self.header
            if h[_PHASE] == 0:
                if now >= setup_deadline:
                    self._fail_kill(f"no answer within setup_timeout = "
                                    f"{getattr(comps[self._current()], 'setup_timeout', setup_limit):g} s",
                                    "setup")
                if interrupts.signum is not None:
                    self._fail_kill("interrupted", "setup")
                continue
            if h[_CALLS] != calls or h[_WAIT]:
                calls, since = int(h[_CALLS]), now
                continue
            limit = getattr(comps[self._current()], "step_timeout", None)
            if limit is not None and now - since > limit:
                self._fail_kill(f"no answer within step_timeout = {limit:g} s", "step")

    def _current(self) -> str:
        return self.names[min(max(int(self.header[_COMP]), 0), len(self.names) - 1)]

    def _t(self) -> float:
        return self.ex.t0 + self._consumed * self.ex.h

    def _fail_kill(self, reason: str, phase: str) -> None:
        self._kill()
        self._consume()
        what = "setup" if phase == "setup" else f"step at t = {self._t():g} s"
        self._fail(f"{what}: {reason}; its process was killed", phase)

    def _fail(self, reason: str, phase: str) -> None:
        self.ex.steps_done, self.ex.time = self._consumed, self._t()
        raise SimulationError(self._current(), self._t(), reason, phase)

    def _consume(self) -> None:
        """Hand the rows written since the last call to the observers (a block each)."""
        with self._lock:
            self._consume_unlocked()

    def _consume_unlocked(self) -> None:
        if self._proc is None:
            return
        written, start = int(self.header[_W]), self._consumed
        if written <= start:
            return
        a, b = start % ROWS, written % ROWS
        n = written - start
        block = self.data[a:a + n].copy() if a + n <= ROWS else \
            np.concatenate([self.data[a:], self.data[:b]])
        self._consumed = written
        self.header[_C] = written
        self.recorder.record_block(block)
        for obs in self.ex.observers:
            if type(obs) is Progress:
                obs.record(float(block[-1, 0]), None)

    def _finish(self, done: dict | None, summary, wall0: float) -> None:
        """Take over the child's summary (or report its death) as ``Execution._simulate``
        would have ended."""
        ex = self.ex
        if done is None:  # the child died
            code = self._wait_exit()
            phase = "setup" if self.header[_PHASE] == 0 else "step"
            what = "setup" if phase == "setup" else f"step at t = {self._t():g} s"
            self._fail(f"{what}: its process died: {code}", phase)
        if "input_error" in done:
            raise InputError(done["input_error"])
        if "load_error" in done:
            self._fail(f"setup: the isolation child cannot load the run: {done['load_error']}",
                       "setup")
        for obs in ex.observers:
            if type(obs) is Timing:
                obs.record_block(*done["timing"])
        take_back(ex.components, done.get("riders", {}))
        for name, wall in done["component_wall_time_s"].items():
            ex.components[name].wall_time = wall
        if done["loop_start"] is not None:
            ex._loop_start = done["loop_start"]
            summary.setup_time_s = ex._loop_start - wall0
        err = done["error"]
        if err is not None:
            kind, component, t, reason, phase = err
            if kind == "Interrupted":
                ex.steps_done, ex.time = self._consumed, self._t()
                raise Interrupted(int(self.header[_STOP]), self._t())
            ex.steps_done, ex.time = done["steps"], t
            raise SimulationError(component, t, reason, phase)
        summary.steps, summary.end_time, summary.terminated = \
            done["steps"], done["end_time"], done["terminated"]
        ex.steps_done, ex.time = done["steps"], done["end_time"]
        summary.stepping_time_s = time.perf_counter() - ex._loop_start

    # ----------------------------------------------------------------------- the child
    def _wait_exit(self) -> str:
        try:
            return describe_exit(self._proc.wait(2.0))
        except subprocess.TimeoutExpired:
            self._kill()
            return "its channel broke while it still ran (it was killed)"

    def _kill(self) -> None:
        if self._proc is not None and self._proc.poll() is None:
            self._proc.kill()
            self._proc.wait()
        if self._proc is not None:
            _kill_group(self._proc.pid)

    def terminate(self) -> None:
        """After the run: the child ends (it terminated its components), its group is killed,
        its folder removed."""
        proc, self._proc = self._proc, None
        if proc is not None and not self._done:  # the run ended here (e.g. a full disk)
            proc.kill()
        if proc is not None:
            try:
                proc.wait(TERMINATE_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            _kill_group(proc.pid)
        if self._conn is not None:
            self._conn.close()
            self._conn = None
        if self._tmp:
            import shutil

            shutil.rmtree(self._tmp, ignore_errors=True)
            self._tmp = None

    def abort(self) -> None:
        """The master exits at once: the rows so far go to the recorder, the child ends."""
        try:
            self._consume()
        finally:
            if self._proc is not None:
                self._proc.kill()
                _kill_group(self._proc.pid)


