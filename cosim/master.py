"""Master: owns time and steps the components along their connections.

Promise:
- fixed communication step ``h``; each component steps every ``rate`` communication steps with
  step size ``rate * h`` (multi-rate), its outputs held in between (a slow FMU's end-of-step
  values are published at its next due point, so no row shows a value from its future);
- ``jacobi``: at each communication point every due component reads the outputs of that point
  (a snapshot taken before anyone steps), then all step; signal sources (Python components
  without inputs) are evaluated at that point first, so their value at t reaches every reader
  at t under both algorithms;
- ``gauss-seidel``: components step one after the other in an order taken from the connection
  graph, each reading what its predecessors just produced.  Cycles are cut at edges leaving a
  component without direct feedthrough (its outputs at t are its state and do not depend on its
  inputs at t): a controller is then ordered before the plant it reads and the plant steps with
  the command computed from its own outputs at t.  A cycle made only of feedthrough components is
  an algebraic loop: it is reported (``AlgebraicLoopError``), never silently cut;
- recording: the row for communication point t holds each FMU's outputs at t and each Python
  component's outputs as it computed them at t (the command held over [t, t + h)); the row is
  handed to observers once the step from t is done, so a failing step loses no earlier row; at the
  stop time, signal sources (no inputs) are sampled once more and controllers hold their last
  command;
- events (``Event``) set a parameter or an unconnected input at the first communication point at
  or after their time, before anything reads or steps there;
- an exception in a component, an FMU error status or a non-finite output stops the run with a
  ``SimulationError`` naming the component, the time and the reason; observers see every
  communication point before that, so the recorder keeps every row up to the failure;
- every component is terminated on every path.
"""
from __future__ import annotations

import time as _time
from dataclasses import dataclass, field
from typing import Any, Iterable

from cosim.component import Component, check_finite


@dataclass(frozen=True)
class Connection:
    """``src.src_var -> dst.dst_var``."""

    src: str
    src_var: str
    dst: str
    dst_var: str

    def __str__(self) -> str:
        return f"{self.src}.{self.src_var} -> {self.dst}.{self.dst_var}"


@dataclass(frozen=True)
class Event:
    """At ``time`` (s) set ``component.variable = value`` (a parameter or an unconnected input)."""

    time: float
    component: str
    variable: str
    value: Any


class SimulationError(RuntimeError):
    """A run failed: which component, at what time, why."""

    def __init__(self, component: str, time: float, reason: str, phase: str = "step",
                 bad_input: bool = False):
        self.component, self.time, self.reason = component, time, reason
        #: "setup" (building and initialising) or "step"
        self.phase = phase
        #: True when a component rejected its settings (a ValueError in setup, not an FMU error)
        self.bad_input = bad_input
        super().__init__(f"component '{component}' failed at t = {time:.6g} s: {reason}")


class AlgebraicLoopError(ValueError):
    """Gauss-Seidel cannot order a loop of direct-feedthrough components."""


@dataclass
class RunSummary:
    """What a run measured about itself."""

    start_time: float
    end_time: float
    steps: int
    wall_time_s: float
    component_wall_time_s: dict[str, float] = field(default_factory=dict)
    error: SimulationError | None = None
    #: wall time of setup and initial outputs (instantiating FMUs, building NLPs), s
    setup_time_s: float = 0.0
    #: set when a component ended the run early on purpose (an FMU's termination request):
    #: one line naming it and the time; the run is complete up to ``end_time``
    terminated: str | None = None

    @property
    def real_time_factor(self) -> float:
        """Wall time / simulated time (below 1: faster than real time)."""
        span = self.end_time - self.start_time
        return self.wall_time_s / span if span > 0 else float("nan")


class Master:
    """Fixed-step co-simulation master over named components."""

    ALGORITHMS = ("jacobi", "gauss-seidel")

    def __init__(
        self,
        components: dict[str, Component],
        connections: Iterable[Connection],
        step: float,
        stop_time: float,
        start_time: float = 0.0,
        algorithm: str = "jacobi",
        events: Iterable[Event] = (),
        observers: Iterable[Any] = (),
    ):
        if algorithm not in self.ALGORITHMS:
            raise ValueError(f"algorithm must be one of {', '.join(self.ALGORITHMS)}, got '{algorithm}'")
        if step <= 0:
            raise ValueError("step must be positive")
        if stop_time <= start_time:
            raise ValueError("stop_time must be after start_time")
        self.components = components
        self.connections = list(connections)
        self.h = float(step)
        self.t0 = float(start_time)
        self.t_end = float(stop_time)
        self.algorithm = algorithm
        self.events = sorted(events, key=lambda e: e.time)
        self.observers = list(observers)
        self.n_steps = int(round((self.t_end - self.t0) / self.h))
        self.time = self.t0
        # routing tables: per destination component, the list of (dst_var, src component, src_var)
        self._routes: dict[str, list[tuple[str, Component, str]]] = {n: [] for n in components}
        for c in self.connections:
            self._routes[c.dst].append((c.dst_var, components[c.src], c.src_var))
        self.order = self._order()

    # ------------------------------------------------------------------------- ordering
    def _order(self) -> list[str]:
        names = list(self.components)
        if self.algorithm == "jacobi":
            return names
        edges = {(c.src, c.dst) for c in self.connections if c.src != c.dst}
        order = _toposort(names, edges)
        if order is None:
            # cut edges that leave components without direct feedthrough, then retry
            kept = {(a, b) for a, b in edges if self.components[a].feedthrough}
            order = _toposort(names, kept)
            if order is None:
                cycle = _find_cycle(names, kept)
                raise AlgebraicLoopError(
                    "algebraic loop of direct-feedthrough components that gauss-seidel cannot "
                    f"order: {' -> '.join(cycle + cycle[:1])}"
                )
        return order

    # ---------------------------------------------------------------------------- run
    def run(self) -> RunSummary:
        wall0 = _time.perf_counter()
        comps = self.components
        summary = RunSummary(self.t0, self.t0, 0, 0.0)
        error: SimulationError | None = None
        current = "master"
        phase = "setup"
        pending: dict[str, dict[str, float]] = {}
        n = 0
        try:
            for obs in self.observers:  # a run that fails in setup still leaves its (empty) table
                obs.start(self)
            for name in self.order:  # setup in dependency order
                current = name
                self._timed(comps[name], comps[name].setup, self.t0)
                check_finite(comps[name])
            for name in self.order:  # first outputs of feedthrough components
                current = name
                self._route(name)
                self._timed(comps[name], comps[name].init_outputs, self.t0)
                check_finite(comps[name])
            current = "master"
            phase = "step"
            summary.setup_time_s = _time.perf_counter() - wall0
            ev = 0
            for n in range(self.n_steps):
                t = self.t0 + n * self.h
                self.time = t
                row, due = None, []
                while ev < len(self.events) and self.events[ev].time <= t + 1e-9 * self.h:
                    e = self.events[ev]
                    current = e.component
                    self._apply_event(e)
                    ev += 1
                due = [name for name in self.order if n % comps[name].rate == 0]
                for name in due:  # a slow FMU's end-of-step values become visible now
                    if name in pending:
                        comps[name].outputs.update(pending.pop(name))
                row = {name: dict(c.outputs) for name, c in comps.items()}
                if self.algorithm == "jacobi":
                    # signal sources (no inputs) first: their value at t is known before anyone
                    # steps, so a table drives an FMU with fmpy.simulate_fmu(input=...)'s timing
                    sources = [m for m in due if _is_source(comps[m])]
                    for name in sources:
                        current = name
                        self._step(comps[name], t, pending)
                    for name in due:
                        self._route(name)
                    for name in due:
                        if name not in sources:
                            current = name
                            self._step(comps[name], t, pending)
                else:
                    for name in due:
                        current = name
                        self._route(name)
                        self._step(comps[name], t, pending)
                current = "master"
                for name in due:
                    if comps[name].samples_at_step_start:
                        row[name] = dict(comps[name].outputs)
                self._notify(t, row)
                self.time = self.t0 + (n + 1) * self.h
            # the last row: signal sources (Python components without inputs) are sampled at the
            # stop time with a zero-length step; controllers keep their last command
            for name in self.order:
                c = comps[name]
                if _is_source(c):
                    current = name
                    self._timed(c, c.step, self.t_end, 0.0)
                    check_finite(c)
            current = "master"
            for name, values in pending.items():  # the stop time is every component's due point
                comps[name].outputs.update(values)
            pending.clear()
            self._notify(self.t_end, {name: dict(c.outputs) for name, c in comps.items()})
            summary.steps = self.n_steps
            summary.end_time = self.t_end
        except Exception as exc:  # every failure becomes a SimulationError with component + time
            reason = str(exc) or type(exc).__name__
            if phase == "step" and getattr(exc, "ends_run", False):  # cosim.fmi.termination
                self._end_early(exc, row, due, n, summary)
            elif isinstance(exc, SimulationError):
                error = exc
            else:
                if not isinstance(exc, (RuntimeError, ValueError, ArithmeticError)):
                    reason = f"{type(exc).__name__}: {reason}"
                from cosim.component import ComponentError

                bad_input = phase == "setup" and isinstance(exc, (ValueError, TypeError)) \
                    and not isinstance(exc, ComponentError)
                error = SimulationError(current, self.time, reason, phase, bad_input)
            summary.steps = n
            summary.end_time = self.time
        finally:
            cleanup: list[str] = []
            for name, c in comps.items():
                try:
                    c.terminate()
                except Exception as exc:  # reported, not hidden: a leak the user should know of
                    cleanup.append(f"terminating '{name}': {exc}")
            summary.wall_time_s = _time.perf_counter() - wall0
            summary.component_wall_time_s = {k: c.wall_time for k, c in comps.items()}
            summary.error = error
            for obs in self.observers:
                try:
                    obs.finish(self, summary)
                except Exception as exc:
                    cleanup.append(f"{type(obs).__name__}: {exc}")
            if cleanup and summary.error is None:
                summary.error = SimulationError("master", self.time, "; ".join(cleanup))
            elif cleanup:
                import sys

                print(f"cosim: after the failure also: {'; '.join(cleanup)}", file=sys.stderr)
        return summary

    # ------------------------------------------------------------------------ helpers
    def _end_early(self, exc, row, due, n: int, summary: RunSummary) -> None:
        """A component asked to end the run at ``exc.time`` (s) while stepping from the
        communication point t: record the row of t and, if later, a last row at ``exc.time``."""
        comps, t = self.components, self.t0 + n * self.h
        if row is None:
            row = {name: dict(c.outputs) for name, c in comps.items()}
        for name in due:
            if comps[name].samples_at_step_start:
                row[name] = dict(comps[name].outputs)
        self._notify(t, row)
        end = max(float(exc.time), t)
        if end > t + 1e-9 * self.h:
            self._notify(end, {name: dict(c.outputs) for name, c in comps.items()})
        summary.steps, summary.end_time, summary.terminated = n + 1, end, str(exc)
        self.time = end

    def _step(self, c: Component, t: float, pending: dict) -> None:
        """Step one component; a slow FMU (rate > 1) keeps showing its outputs at t until its
        next due point, t + rate h, where its end-of-step values are published (causal rows)."""
        held = dict(c.outputs) if c.rate > 1 and not c.samples_at_step_start else None
        self._timed(c, c.step, t, c.rate * self.h)
        check_finite(c)
        if held is not None:
            pending[c.name] = dict(c.outputs)
            c.outputs.update(held)

    def _route(self, name: str) -> None:
        routes = self._routes[name]
        if routes:
            self.components[name].set_inputs({dv: src.outputs[sv] for dv, src, sv in routes})

    @staticmethod
    def _timed(c: Component, fn, *args) -> None:
        w0 = _time.perf_counter()
        try:
            fn(*args)
        finally:
            c.wall_time += _time.perf_counter() - w0

    def _apply_event(self, e: Event) -> None:
        c = self.components[e.component]
        if e.variable in c.inputs:
            c.set_inputs({e.variable: float(e.value)})
        else:
            c.set_parameter(e.variable, e.value)

    def _notify(self, t: float, row: dict[str, dict[str, float]]) -> None:
        for obs in self.observers:
            obs.record(t, row)


def _is_source(c: Component) -> bool:
    """A Python signal source: no inputs, outputs sampled at the start of its step."""
    return c.samples_at_step_start and not c.inputs


def _toposort(names: list[str], edges: set[tuple[str, str]]) -> list[str] | None:
    """Kahn's algorithm, stable in the given name order; None if there is a cycle."""
    indeg = {n: 0 for n in names}
    for _, b in edges:
        indeg[b] += 1
    order, ready = [], [n for n in names if indeg[n] == 0]
    while ready:
        n = ready.pop(0)
        order.append(n)
        for a, b in sorted(edges, key=lambda e: names.index(e[1])):
            if a == n:
                indeg[b] -= 1
                if indeg[b] == 0:
                    ready.append(b)
    return order if len(order) == len(names) else None


def _find_cycle(names: list[str], edges: set[tuple[str, str]]) -> list[str]:
    succ = {n: [b for a, b in edges if a == n] for n in names}
    state: dict[str, int] = {}
    stack: list[str] = []

    def dfs(n):
        state[n] = 1
        stack.append(n)
        for m in succ[n]:
            if state.get(m) == 1:
                return stack[stack.index(m):]
            if m not in state:
                found = dfs(m)
                if found:
                    return found
        state[n] = 2
        stack.pop()
        return None

    for n in names:
        if n not in state:
            found = dfs(n)
            if found:
                return list(found)
    return []
