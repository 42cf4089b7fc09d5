"""Execution: owns time and runs the master loop.

One communication step (as libcosim's ``execution::step``): manipulators (events) at t, then the
algorithm's step from t to t + h (``cosim.master.algorithms``), then observers see the row for t.

Promise:
- fixed communication step ``h``; ``n_steps = round((stop_time - start_time) / h)`` steps, and a
  last row at the stop time (see ``cosim.master.algorithms`` for what each row holds);
- observers are started before setup (a run that fails in setup still leaves its empty table),
  see every communication point before a failure, and are finished on every path;
- an exception in a component, an FMU error status or a non-finite output stops the run with a
  ``SimulationError`` naming the component, the time and the reason (``RunSummary.error``); a
  component refusing its settings in setup raises ``InputError`` (after cleaning up);
- every component is terminated on every path.
"""
from __future__ import annotations

import logging
import time as _time
from dataclasses import dataclass, field
from typing import Any, Iterable

from cosim.core.component import Component
from cosim.core.errors import CosimError, InputError, Interrupted, SimulationError
from cosim.core.interrupts import Interrupts, catch_interrupts
from cosim.core.system import Connection, Event, SystemStructure
from cosim.master.algorithms import Algorithm, _translate, make_algorithm
from cosim.master.clock_phase import clock_phase_for
from cosim.master.fused_loop import run_fused
from cosim.master.isolation_group import GroupRun, plan_group
from cosim.master.manipulators import EventManipulator, Manipulator
from cosim.master.step_control import StepControl, attach

log = logging.getLogger("cosim")


def _termination_request(exc: BaseException) -> BaseException | None:
    """The termination request (an exception with ``ends_run``, e.g.
    ``cosim.fmi.termination.TerminationRequested``) behind ``exc``, or None."""
    while exc is not None:
        if getattr(exc, "ends_run", False):
            return exc
        exc = exc.__cause__
    return None


@dataclass
class RunSummary:
    """What a run measured about itself."""

    start_time: float
    end_time: float
    steps: int
    wall_time_s: float
    #: wall time in each component (setup and steps), s; only with ``component_timing``
    component_wall_time_s: dict[str, float] = field(default_factory=dict)
    error: SimulationError | None = None
    #: wall time of setup and initial outputs (instantiating FMUs, building NLPs), s
    setup_time_s: float = 0.0
    #: wall time of the communication steps alone (from the first step to the last), s
    stepping_time_s: float = 0.0
    #: set when a component ended the run early on purpose (an FMU's termination request):
    #: one line naming it and the time; the run is complete up to ``end_time``
    terminated: str | None = None
    #: with step control: accepted and rejected steps, component steps, smallest and largest
    #: step (s) (``cosim.master.step_control.StepController.figures``)
    step_control: dict[str, float] = field(default_factory=dict)

    @property
    def real_time_factor(self) -> float:
        """Stepping time / simulated time (below 1: faster than real time); set-up and teardown
        are not in it (``setup_time_s``, ``teardown_time_s``)."""
        span = self.end_time - self.start_time
        return self.stepping_time_s / span if span > 0 else float("nan")

    @property
    def teardown_time_s(self) -> float:
        """Wall time of terminating the components and finishing the observers, s."""
        return max(self.wall_time_s - self.setup_time_s - self.stepping_time_s, 0.0)


class Execution:
    """Fixed-step co-simulation of named components along their connections.

    ``algorithm``: "jacobi", "gauss-seidel" or an ``Algorithm`` instance; ``events`` become an
    ``EventManipulator`` placed before any other ``manipulators``; ``observers`` have
    ``start(execution)``, ``record(t, row)`` and ``finish(execution, summary)`` (see
    ``cosim.master.observers``); ``rollback``: a step a component discards is re-run from its saved
    state in smaller steps (``cosim.master.algorithms.step_with_rollback``); ``component_timing``: the
    wall time of every component step is measured (two clock reads per step, about 0.1-0.3 us)
    and reported in ``RunSummary.component_wall_time_s`` (off: only when asked);
    ``step_control``: an error-controlled step (``cosim.master.step_control``, ``step`` is then the
    first one); ``extrapolation``: order 0-2 of the input extrapolation of jacobi
    (``cosim.master.extrapolation``).
    """

    def __init__(self, components: dict[str, Component], connections: Iterable[Connection],
                 step: float, stop_time: float, start_time: float = 0.0,
                 algorithm: str | Algorithm = "jacobi", events: Iterable[Event] = (),
                 observers: Iterable[Any] = (), manipulators: Iterable[Manipulator] = (),
                 rollback: bool = False, component_timing: bool = False,
                 step_control: StepControl | None = None, extrapolation: int = 0):
        if not step > 0:
            raise InputError("step must be positive")
        if not stop_time > start_time:
            raise InputError("stop_time must be after start_time")
        self.system = SystemStructure(components, connections)
        self.components, self.connections = components, self.system.connections
        self.h, self.t0, self.t_end = float(step), float(start_time), float(stop_time)
        self.algorithm = algorithm if isinstance(algorithm, Algorithm) \
            else make_algorithm(algorithm, self.system, self.h, rollback)
        #: the algorithm's name when given by name (a child process can make the same one)
        self.algorithm_name = None if isinstance(algorithm, Algorithm) else algorithm
        #: the whole run in one child process, when it can be (``cosim.master.isolation_group``)
        self._group: GroupRun | None = None
        self.component_timing = bool(component_timing)
        self.algorithm.timed = self.component_timing
        self.manipulators = [EventManipulator(self.system, events, self.h), *manipulators]
        self.observers = list(observers)
        self.n_steps = int(round((self.t_end - self.t0) / self.h))
        self.algorithm.clocks = clock_phase_for(self.system, self.t0, self.t_end, self.h, step_control)
        #: the error-controlled loop (``cosim.master.step_control``), None for fixed steps
        self.step_controller = attach(self, step_control, extrapolation)
        #: the current communication point, s
        self.time = self.t0
        #: the steps are taken by the generated loop of an FMU-only system (``cosim.master.fused_loop``)
        self.fused = False

    @property
    def order(self) -> list[str]:
        """The order in which components are set up and stepped."""
        return self.algorithm.order

    def run(self) -> RunSummary:
        """Set up, step to the stop time, terminate; failures end in ``summary.error``.

        SIGINT/SIGTERM (main thread) end the run at the next communication point with an
        ``Interrupted`` error; a second one keeps the rows recorded so far and exits at once
        (``cosim.core.interrupts``)."""
        wall0 = _time.perf_counter()
        summary = RunSummary(self.t0, self.t0, 0, 0.0)
        self.steps_done = 0
        self._loop_start: float | None = None
        with catch_interrupts(self._abort) as interrupts:
            try:
                self._simulate(summary, wall0, interrupts)
            except Exception as exc:  # every failure becomes a CosimError with component + time
                request = _termination_request(exc)
                if request is not None:  # a component ended the run on purpose: a normal end
                    self._end_early(request, self.steps_done, summary)
                else:
                    summary.error = exc if isinstance(exc, CosimError) else _translate(exc, "master", self.time, "step")
                    if interrupts.signum is not None and not isinstance(exc, Interrupted):
                        summary.error = Interrupted(interrupts.signum, self.time)  # e.g. in setup
                    summary.steps, summary.end_time = self.steps_done, self.time
                    if self._loop_start is not None:  # failed while stepping
                        summary.stepping_time_s = _time.perf_counter() - self._loop_start
            finally:
                self._close(summary, wall0)
        if isinstance(summary.error, InputError):
            raise summary.error
        return summary

    def _end_early(self, request: Exception, n: int, summary: RunSummary) -> None:
        """A component asked to end the run at ``request.time`` (s) while stepping from the
        communication point t: record the row of t and, if later, a last row at that time."""
        t = self.time  # the communication point being stepped
        self._notify(t, self.algorithm.interrupted_row())
        end = max(float(request.time), t)
        if end > t + 1e-9 * self.h:
            self._notify(end, {name: dict(c.outputs) for name, c in self.components.items()})
        summary.steps, summary.end_time, summary.terminated = n + 1, end, str(request)
        summary.stepping_time_s = _time.perf_counter() - self._loop_start
        self.time = end

    def _simulate(self, summary: RunSummary, wall0: float, interrupts: Interrupts) -> None:
        """The loop: manipulators at t, the algorithm's step from t, observers see the row
        (or all of it in one child process: ``cosim.master.isolation_group``)."""
        self._group = plan_group(self)
        if self._group is not None:
            self._group.simulate(summary, wall0, interrupts)
            return
        for obs in self.observers:
            obs.start(self)
        self.algorithm.initialize(self.t0)
        interrupts.install()  # again: a component's library may have replaced the handlers
        self._loop_start = _time.perf_counter()
        summary.setup_time_s = self._loop_start - wall0
        # bound once: an event manipulator without events does nothing at any point
        active = [m for m in self.manipulators
                  if not (isinstance(m, EventManipulator) and not m.events)]
        do_step, observers = self.algorithm.do_step, self.observers
        if self.step_controller is not None:
            try:
                self.step_controller.run(self, active, interrupts)
            finally:
                summary.step_control = self.step_controller.figures()
        # an FMU-only system: every step in one generated loop (``cosim.master.fused_loop``)
        first = run_fused(self, active, interrupts) if self.step_controller is None else 0
        for n in range(first, self.n_steps if self.step_controller is None else 0):
            t = self.time = self.t0 + n * self.h
            self.steps_done = n  # steps completed before this one
            if interrupts.signum is not None:
                raise Interrupted(interrupts.signum, t)
            for man in active:
                man.step_commencing(t)
            row = do_step(n, t)
            for obs in observers:
                obs.record(t, row)
            self.time = self.t0 + (n + 1) * self.h
        if self.step_controller is None:
            self.steps_done = self.n_steps
        if interrupts.signum is not None:
            raise Interrupted(interrupts.signum, self.time)
        self._notify(self.t_end, self.algorithm.finish(self.t_end))
        summary.steps, summary.end_time = self.steps_done, self.t_end
        summary.stepping_time_s = _time.perf_counter() - self._loop_start

    def _abort(self, signum: int) -> None:
        """A second interrupt: observers keep what they have (the rows), components in child
        processes are ended, then the process exits."""
        log.warning("interrupted again at t = %.6g s: stopping at once", self.time)
        first = [self._group] if self._group is not None else []  # its rows to the recorder
        for obs in [*first, *self.observers, *self.components.values()]:
            abort = getattr(obs, "abort", None)
            if abort is not None:
                try:
                    abort()
                except Exception:  # exiting anyway; keep whatever the others can save
                    pass

    def _notify(self, t: float, row: dict[str, dict[str, float]]) -> None:
        for obs in self.observers:
            obs.record(t, row)

    def _close(self, summary: RunSummary, wall0: float) -> None:
        """Terminate every component and finish every observer, whatever happened before."""
        cleanup: list[str] = []
        if self._group is not None:
            self._group.terminate()
        for name, c in self.components.items():
            try:
                c.terminate()
            except Exception as exc:  # reported, not hidden: a leak the user should know of
                cleanup.append(f"terminating '{name}': {exc}")
        summary.wall_time_s = _time.perf_counter() - wall0
        if self.component_timing:
            summary.component_wall_time_s = {k: c.wall_time for k, c in self.components.items()}
        for obs in self.observers:
            try:
                obs.finish(self, summary)
            except SimulationError as exc:  # e.g. the recorder's last rows found a full disk
                if summary.error is None:
                    summary.error = exc
            except Exception as exc:
                cleanup.append(f"{type(obs).__name__}: {exc}")
        if cleanup and summary.error is None:
            summary.error = SimulationError("master", self.time, "; ".join(cleanup))
        elif cleanup:
            log.warning("after the failure also: %s", "; ".join(cleanup))
