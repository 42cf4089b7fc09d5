"""An FMI 3.0 Scheduled Execution FMU as a component of a run (``interface = "se"``, or an FMU
whose only interface it is): the master is its scheduler.

``ScheduledFMU(name, path, parameters, clock_ticks)`` shows its input clocks as inputs and its
output clocks as outputs (1.0 at the communication point where the clock ticked, else 0.0), like
``cosim.fmi.clocked.ClockedCoSimulation``.  Nothing runs between ticks (a Scheduled Execution FMU
has no ``doStep``): ``step`` only moves its time on.  At a tick (``cosim.fmi.clock_phase``)
``clock_event(t, clocks)`` sets the inputs, activates the model partition of each input clock
(``fmi3ActivateModelPartition``) in the order of their ``priority`` (smaller first), one after
the other in this thread; after a ``clockUpdate`` callback it reads the countdown clocks'
intervals (``cosim.fmi.clocked.countdown_ticks``: 0 runs that partition at once, later ones are
scheduled); then it reads the outputs and the output clocks (``fmi3GetClock``).  Scalar
variables only; parameters are set before initialization.
"""
from __future__ import annotations

import shutil
from collections import deque
from pathlib import Path
from typing import Any

from cosim.core.component import Component
from cosim.core.errors import ComponentError, did_you_mean
from cosim.fmi.clock_vars import ClockedComponent, check_clocks, read_clocks
from cosim.fmi.clocked import countdown_ticks
from cosim.fmi.description import FMUInputError, read_description
from cosim.fmi.scheduled import instantiate
from cosim.fmi.values import FLOAT_TYPES, VariableIO, check_value, kind, start_value


class ScheduledFMU(ClockedComponent, Component):
    """One Scheduled Execution FMU instance (see the module docstring)."""

    samples_at_step_start = False
    feedthrough = False

    def __init__(self, name: str, path: Path, parameters: dict[str, Any] | None = None,
                 clock_ticks: dict[str, list] | None = None):
        super().__init__(name)
        self.path = Path(path)
        self.md = md = read_description(self.path)
        if md.scheduledExecution is None:
            raise FMUInputError(f"FMU {self.path.name} has no Scheduled Execution interface")
        self.clocks = read_clocks(self.path, md)
        self.clock_ticks = dict(clock_ticks or {})
        check_clocks(name, self.clocks, self.clock_ticks)
        self._vars = {v.name: v for v in md.modelVariables}
        for key, value in (parameters or {}).items():
            self._check_settable(key, value)
        self.parameters = dict(parameters or {})
        ins = [v for v in md.modelVariables if v.causality == "input" and v.type != "Clock"]
        outs = [v for v in md.modelVariables if v.causality == "output" and v.type != "Clock"]
        if any(getattr(v, "dimensions", None) for v in ins + outs):
            raise FMUInputError(f"FMU '{name}': array variables of a Scheduled Execution FMU "
                                "are not supported")
        self._in_io = VariableIO([(v, [v.name]) for v in ins], True)
        self._out_io = VariableIO([(v, [v.name]) for v in outs], True)
        self.inputs = {v.name: start_value(v) for v in ins}
        self.inputs.update({v.name: self.parameters[v.name] for v in ins if v.name in self.parameters})
        self.inputs.update({c.name: 0.0 for c in self.clocks.values() if c.causality == "input"})
        self.output_clocks = [c.name for c in self.clocks.values() if c.causality == "output"]
        self.outputs = {v.name: start_value(v) for v in outs}
        self.outputs.update({n: 0.0 for n in self.output_clocks})
        self.float_outputs = frozenset(v.name for v in outs if v.type in FLOAT_TYPES) \
            | frozenset(self.output_clocks)
        self._countdown = [c for c in self.clocks.values()
                           if c.causality == "input" and c.variability == "countdown"]
        self._fmu = None
        self._updated: list[bool] = []
        self._log: deque[str] = deque(maxlen=20)

    def _check_settable(self, key: str, value: Any) -> None:
        v = self._vars.get(key)
        if v is None:
            raise FMUInputError(f"FMU '{self.name}' ({self.path.name}) has no variable '{key}'"
                                + did_you_mean(key, self._vars, "variables"))
        if v.causality not in ("parameter", "input") or v.type == "Clock":
            raise FMUInputError(f"FMU '{self.name}': variable '{key}' has causality "
                                f"'{v.causality}' and cannot be set")
        check_value(f"FMU '{self.name}'", key, v.type, value)

    def variable_kind(self, name: str) -> str:
        """'float', 'int', 'bool', ...: what the variable carries (clocks: 'float')."""
        v = self._vars[name]
        return "float" if v.type == "Clock" else kind(v.type)

    def _logger(self, env, status, category, message) -> None:
        if isinstance(message, bytes):
            message = message.decode("utf-8", "replace")
        self._log.append(str(message))

    def _fail(self, what: str, exc: Exception) -> ComponentError:
        last = next((m for m in reversed(self._log) if m.strip()), "")
        return ComponentError(f"{what}: {exc}" + (f"; FMU says: {last.strip()}" if last else ""))

    def setup(self, t0: float) -> None:
        self._time = t0
        self._fmu = fmu = instantiate(self.path, self.md, lambda: self._updated.append(True),
                                      self._logger)
        try:
            params = {k: v for k, v in self.parameters.items() if self._vars[k].causality == "parameter"}
            VariableIO([(self._vars[k], [k]) for k in params], True).write(fmu, params)
            fmu.enterInitializationMode(startTime=t0)
            self._in_io.write(fmu, self.inputs)
        except Exception as exc:
            raise self._fail("initialisation", exc) from None

    def end_initialization(self, t0: float) -> None:
        try:
            self._in_io.write(self._fmu, self.inputs)
            self._fmu.exitInitializationMode()
            self._out_io.read_into(self._fmu, self.outputs)
        except Exception as exc:
            raise self._fail("leaving initialisation", exc) from None

    def step(self, t: float, h: float) -> None:
        """Nothing runs between ticks; a tick lasts one communication point."""
        for n in self.output_clocks:
            self.outputs[n] = 0.0
        self._time = t + h

    def clock_event(self, t: float, active: list[str]) -> dict[str, float]:
        """Run the partitions of the input clocks ``active`` at t (s) in priority order; the
        countdown ticks scheduled later."""
        queue = sorted(active, key=lambda n: self.clocks[n].priority)
        later: dict[str, float] = {}
        fmu = self._fmu
        try:
            self._in_io.write(fmu, self.inputs)
            while queue:
                clock = queue.pop(0)
                self.count_ticks([clock])
                self._updated.clear()
                fmu.activateModelPartition(self.clocks[clock].vr, t)
                if self._updated:
                    now, scheduled = countdown_ticks(fmu, self._countdown, t)
                    queue += now
                    later.update(scheduled)
            self._out_io.read_into(fmu, self.outputs)
            if self.output_clocks:
                states = fmu.getClock([self.clocks[n].vr for n in self.output_clocks])
                self.outputs.update((n, 1.0 if on else 0.0) for n, on in zip(self.output_clocks, states))
        except Exception as exc:
            raise self._fail(f"clock tick at t = {t:g} s", exc) from None
        return later

    def terminate(self) -> None:
        fmu, self._fmu = self._fmu, None
        if fmu is None:
            return
        try:
            fmu.terminate()
            fmu.freeInstance()
        except Exception:  # freeing must not hide the run's own error
            pass
        shutil.rmtree(fmu.unzipDirectory, ignore_errors=True)
