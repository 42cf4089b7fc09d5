"""A clocked FMI 3.0 Co-Simulation FMU (``hasEventMode``) as a component: its clocks tick in
event mode at communication points (``cosim.fmi.clock_phase``).

``ClockedCoSimulation(name, path, parameters, clock_ticks)`` is an ``FMUComponent`` whose input
clocks are inputs and output clocks outputs (1.0 at the point where the clock ticked, else 0.0).
Variables that belong to a clock (their ``clocks`` attribute) are set and read only in event
mode, at a tick; the others at every step as usual.  At a tick ``clock_event(t, clocks)``:

1. enters Event Mode (the FMU is already there right after initialization),
2. sets the clocked inputs, activates the input clocks (``fmi3SetClock``) and updates the
   discrete states (``fmi3UpdateDiscreteStates`` until settled: the FMU runs their partitions);
3. reads the countdown clocks' intervals (``fmi3GetIntervalDecimal``): one whose interval
   changed ticks that much later, at once (back to 2) for 0;
4. reads the output clocks (``fmi3GetClock``) and the clocked outputs.

The next ``step`` enters Step Mode first.  An output clock that ticks inside a step (at an event
of the FMU's own, returned early from ``fmi3DoStep``) is not supported: the step fails with a
``ComponentError`` saying so.  Clocked FMUs run in the master's process (isolation "none").
"""
from __future__ import annotations

import math
from ctypes import c_double, c_int, c_uint32
from pathlib import Path
from typing import Any

from cosim.core.errors import ComponentError
from cosim.fmi.clock_vars import ClockedComponent, check_clocks, clocked_names, read_clocks
from cosim.fmi.cosimulation import CoSimulationDriver
from cosim.fmi.description import FMUInputError
from cosim.fmi.fmu_component import FMUComponent
from cosim.fmi.values import VariableIO

_INTERVAL_CHANGED = 2  # fmi3IntervalChanged
#: countdown clocks of interval 0 activated again at one instant before the tick fails
MAX_SUPERDENSE = 100


def split_io(comp, md, clocked: set[str]) -> tuple[VariableIO, VariableIO, VariableIO, VariableIO]:
    """(unclocked inputs, clocked inputs, unclocked outputs, clocked outputs) of ``comp`` (an
    FMUComponent-like object with ``_elements``) as VariableIO lists, Clock variables left out."""
    def io(causality: str, want: bool) -> VariableIO:
        vs = [v for v in md.modelVariables if v.causality == causality and v.type != "Clock"
              and (v.name in clocked) == want]
        return VariableIO([(v, comp._elements[v.name]) for v in vs], True)
    return io("input", False), io("input", True), io("output", False), io("output", True)


def countdown_ticks(fmu, countdown: list, t: float) -> tuple[list[str], dict[str, float]]:
    """After a tick at t (s): the countdown clocks (ClockVar) whose interval the FMU changed,
    as (names due at once, {name: later tick time, s})."""
    if not countdown:
        return [], {}
    n = len(countdown)
    iv, q = (c_double * n)(), (c_int * n)()
    fmu.getIntervalDecimal((c_uint32 * n)(*(c.vr for c in countdown)), iv, q)
    now, later = [], {}
    for c, interval, qualifier in zip(countdown, iv, q):
        if qualifier != _INTERVAL_CHANGED or not math.isfinite(interval):
            continue
        if interval <= 0.0:
            now.append(c.name)
        else:
            later[c.name] = t + float(interval)
    return now, later


class _ClockedDriver(CoSimulationDriver):
    """The CS driver; an event of the FMU's own inside a step must not tick an output clock."""

    def __init__(self, fmu, output_clocks: list):
        super().__init__(fmu, True, True)
        self.output_clocks = output_clocks

    def _handle_event(self, t: float) -> None:
        self.fmu.enterEventMode()
        self.update_discrete_states(t)
        if self.output_clocks:
            ticked = [c.name for c, on in zip(self.output_clocks,
                                              self.fmu.getClock([c.vr for c in self.output_clocks])) if on]
            if ticked:
                raise ComponentError(f"output clock {ticked[0]} ticked at t = {t:g} s, at an event "
                                     "inside a communication step: clocks tick at communication "
                                     "points only (not supported)")
        self.fmu.enterStepMode()
        self.events += 1


class ClockedCoSimulation(ClockedComponent, FMUComponent):
    """One clocked FMI 3 CS FMU (see the module docstring); ``clock_ticks``: triggered input
    clock -> tick times (s) given by the scenario."""


    def __init__(self, name: str, path: Path, parameters: dict[str, Any] | None = None,
                 clock_ticks: dict[str, list] | None = None, rtol: float = 1e-6,
                 feedthrough: bool | None = None):
        super().__init__(name, path, parameters, interface="cs", rtol=rtol,
                         feedthrough=False if feedthrough is None else feedthrough)
        self.clocks = read_clocks(self.path, self.md)
        self.clock_ticks = dict(clock_ticks or {})
        check_clocks(name, self.clocks, self.clock_ticks)
        self.output_clocks = [c.name for c in self.clocks.values() if c.causality == "output"]
        self._out_clock_vars = [self.clocks[n] for n in self.output_clocks]
        self._countdown = [c for c in self.clocks.values()
                           if c.causality == "input" and c.variability == "countdown"]
        self._in_io, self._clocked_in, self._out_io, self._clocked_out = \
            split_io(self, self.md, clocked_names(self.md))
        self.inputs.update({c.name: 0.0 for c in self.clocks.values() if c.causality == "input"})
        self.outputs.update({n: 0.0 for n in self.output_clocks})
        self.float_outputs = self.float_outputs | frozenset(self.output_clocks)
        #: in Event Mode (after initialization, or a tick), and whether it was updated there
        self._in_event = self._updated = False

    def _check_supported(self) -> None:
        cs = self.md.coSimulation
        if cs is None or not getattr(cs, "hasEventMode", False):
            raise FMUInputError(f"FMU {self.path.name} has clocks but no Co-Simulation interface "
                                "with event mode (hasEventMode): its clocks cannot be driven "
                                "in Co-Simulation")

    def variable_kind(self, name: str) -> str:
        """A clock carries a float (1.0 ticked, 0.0 not); else as ``FMUComponent``."""
        return "float" if name in self.clocks else super().variable_kind(name)

    def _set_values(self, values: dict[str, Any]) -> None:
        super()._set_values({k: v for k, v in values.items() if k not in self.clocks})

    def _initial_event_mode(self, t0: float) -> None:
        self._driver = _ClockedDriver(self._fmu, self._out_clock_vars)
        self._in_event, self._updated = True, False  # the clock phase at t0 may tick here

    def clock_event(self, t: float, active: list[str]) -> dict[str, float]:
        """Tick the input clocks ``active`` at t (s); the countdown ticks scheduled later."""
        fmu = self._fmu
        with self._calls(f"clock tick at t = {t:g} s"):
            if not self._in_event:
                fmu.enterEventMode()
                self._in_event = True
            pending, later = list(active), {}
            for _ in range(MAX_SUPERDENSE):
                self.count_ticks(pending)
                self._clocked_in.write(fmu, self.inputs)
                fmu.setClock([self.clocks[c].vr for c in pending], [True] * len(pending))
                self._driver.update_discrete_states(t)
                pending, scheduled = countdown_ticks(fmu, self._countdown, t)
                later.update(scheduled)
                if not pending:
                    break
            else:
                raise ComponentError(f"countdown clocks of interval 0 kept ticking at t = {t:g} s")
            self._updated = True
            self._read_clocked()
        return later

    def _read_clocked(self) -> None:
        """Clocked outputs, and each output clock as 1.0 (ticked) or 0.0."""
        fmu = self._fmu
        self._clocked_out.read_into(fmu, self.outputs)
        self._out_io.read_into(fmu, self.outputs)
        if self._out_clock_vars:
            states = fmu.getClock([c.vr for c in self._out_clock_vars])
            self.outputs.update((n, 1.0 if on else 0.0) for n, on in zip(self.output_clocks, states))

    def step(self, t: float, h: float) -> None:
        if self._in_event and self._fmu is not None:
            with self._calls(f"entering step mode at t = {t:g} s"):
                if not self._updated:
                    self._driver.update_discrete_states(t)
                self._fmu.enterStepMode()
            self._in_event = self._updated = False
        for n in self.output_clocks:  # a tick lasts one communication point
            self.outputs[n] = 0.0
        super().step(t, h)
