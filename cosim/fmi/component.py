"""FMU components: one FMU instance (FMI 2.0 / 3.0, Co-Simulation or Model Exchange) as a Component.

Promise: ``FMUComponent(name, path, ...)`` validates the file and the scenario's values and
- sets the parameters and start values before initialisation (``setup``),
- for Co-Simulation calls the FMU's own ``doStep`` (``cosim.fmi.cosimulation``),
- for Model Exchange integrates the FMU between communication points with fmpy's CVODE at the
  given relative tolerance, with time, state and step events (``cosim.fmi.model_exchange``),
- turns an error status (discard/error/fatal) into a ``ComponentError`` with the FMU's last log
  message, and frees the instance on every path (``terminate``).

Bad input (missing or corrupt file, unknown variable, wrong causality or type) raises
``FMUInputError`` naming the FMU and the variable; the CLI turns it into exit code 2.
"""
from __future__ import annotations

from collections import deque
from pathlib import Path
from typing import Any

from cosim.component import Component
from cosim.errors import ComponentError, did_you_mean
from cosim.fmi import loading
from cosim.fmi.cosimulation import CoSimulationDriver
from cosim.fmi.description import (FMUInputError, choose_interface, has_feedthrough,
                                   read_description)
from cosim.fmi.model_exchange import ModelExchangeDriver
from cosim.fmi.values import SUPPORTED_TYPES, VariableIO, check_value


class _CallGuard:
    """Turns an fmpy exception into a ComponentError with the FMU's last log message."""

    def __init__(self, comp: "FMUComponent", what: str):
        self.comp, self.what = comp, what

    def __enter__(self):
        return self

    def __exit__(self, etype, exc, tb):
        if exc is None or isinstance(exc, (ComponentError, FMUInputError)):
            return False
        last = next((m for m in reversed(self.comp._log) if m.strip()), "")
        detail = f"; FMU says: {last.strip()}" if last else ""
        raise ComponentError(f"{self.what}: {exc}{detail}") from None


def _start_float(v) -> float:
    try:
        return float(v.start) if v.start is not None else 0.0
    except (TypeError, ValueError):
        return 0.0


class FMUComponent(Component):
    """One FMU instance.  Inputs/outputs are the FMU's input/output variables."""

    samples_at_step_start = False

    def __init__(
        self,
        name: str,
        path: Path,
        parameters: dict[str, Any] | None = None,
        interface: str | None = None,
        rtol: float = 1e-6,
        feedthrough: bool | None = None,
    ):
        super().__init__(name)
        self.path = Path(path)
        self.md = read_description(self.path)
        self.fmi3 = self.md.fmiVersion.startswith("3")
        self.interface = choose_interface(self.md, interface, self.path)
        self.rtol = float(rtol)
        self._vars = {v.name: v for v in self.md.modelVariables}
        self._inputs = [v for v in self.md.modelVariables if v.causality == "input"]
        self._outputs = [v for v in self.md.modelVariables if v.causality == "output"]
        self.inputs = {v.name: _start_float(v) for v in self._inputs}
        self.outputs = {v.name: 0.0 for v in self._outputs}
        self.parameters = {}
        for key, value in (parameters or {}).items():
            self._check_settable(key, value)
            self.parameters[key] = value
        self.feedthrough = has_feedthrough(self.md) if feedthrough is None else bool(feedthrough)
        self._fmu = None
        self._driver = None
        self._unzipdir: str | None = None
        self._log: deque[str] = deque(maxlen=20)
        self._time = 0.0
        numeric = [v for v in self._outputs if v.type in SUPPORTED_TYPES - {"String", "Binary"}]
        self._out_io = VariableIO(numeric, self.fmi3)
        self._in_io = VariableIO([v for v in self._inputs if v.type in SUPPORTED_TYPES], self.fmi3)

    # ----------------------------------------------------------------------------- checks
    def _check_settable(self, key: str, value: Any) -> None:
        v = self._vars.get(key)
        if v is None:
            raise FMUInputError(f"FMU '{self.name}' ({self.path.name}) has no variable '{key}'"
                                + did_you_mean(key, self._vars, "variables"))
        if v.causality not in ("parameter", "input") and not (
            v.causality == "local" and v.initial in (None, "exact", "approx") and v.start is not None
        ):
            raise FMUInputError(
                f"FMU '{self.name}': variable '{key}' has causality '{v.causality}' and cannot be set"
            )
        if v.type in SUPPORTED_TYPES:
            check_value(f"FMU '{self.name}'", key, v.type, value)

    # ------------------------------------------------------------------------- life cycle
    def setup(self, t0: float) -> None:
        self._time = t0
        self._unzipdir = loading.unpack(self.path, self.name)
        self._fmu = fmu = loading.instantiate(self._unzipdir, self.md, self.interface, self._logger)
        with self._calls("initialisation"):
            values = {**self.parameters, **self.inputs}
            if self.fmi3:
                self._set_values(values)
                fmu.enterInitializationMode(startTime=t0, tolerance=self.rtol)
            else:
                fmu.setupExperiment(startTime=t0, tolerance=self.rtol)
                self._set_values(values)
                fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            if self.interface == "me":
                self._driver = ModelExchangeDriver(fmu, self.md, self.fmi3, self.rtol)
                self._driver.start(t0)
            else:
                self._driver = CoSimulationDriver(fmu, self.fmi3)
        self._read_outputs()

    def step(self, t: float, h: float) -> None:
        with self._calls(f"step at t = {t:g} s"):
            self._write_inputs()
            if self.interface == "cs":
                self._driver.step(t, h)
            else:
                self._driver.integrate(t, t + h)
            self._time = t + h
            self._read_outputs()

    def set_parameter(self, name: str, value: Any) -> None:
        self._check_settable(name, value)
        v = self._vars[name]
        if self._fmu is not None and v.causality == "parameter" and v.variability != "tunable":
            raise FMUInputError(
                f"FMU '{self.name}': parameter '{name}' is {v.variability}, not tunable, and "
                "cannot change during a run"
            )
        self.parameters[name] = value
        if self._fmu is not None:
            with self._calls(f"setting '{name}'"):
                if self.interface == "me":  # a parameter change is a discontinuity: event mode
                    self._driver.in_event_mode(self._time, lambda: self._set_values({name: value}))
                else:
                    self._set_values({name: value})

    def terminate(self) -> None:
        fmu, self._fmu = self._fmu, None
        self._driver = None
        if fmu is not None:
            for call in (fmu.terminate, fmu.freeInstance):
                try:
                    call()
                except Exception:
                    pass
        loading.remove(self._unzipdir)
        self._unzipdir = None

    # ---------------------------------------------------------------- state save/restore
    def get_state(self):
        if not self.md.coSimulation or not getattr(self.md.coSimulation, "canGetAndSetFMUstate", False):
            raise NotImplementedError(f"FMU '{self.name}' cannot get/set its state")
        return self._fmu.getFMUState()

    def set_state(self, state) -> None:
        self._fmu.setFMUState(state)

    # --------------------------------------------------------------------------- helpers
    def _logger(self, *args) -> None:
        # FMI 2: (env, instanceName, status, category, message); FMI 3: (env, status, category, message)
        msg = args[-1]
        if isinstance(msg, bytes):
            msg = msg.decode("utf-8", "replace")
        self._log.append(str(msg))

    def _calls(self, what: str) -> _CallGuard:
        return _CallGuard(self, what)

    def _set_values(self, values: dict[str, Any]) -> None:
        variables = []
        for key in values:
            v = self._vars[key]
            if v.type not in SUPPORTED_TYPES:
                raise FMUInputError(f"FMU '{self.name}': cannot set '{key}' of type {v.type}")
            variables.append(v)
        VariableIO(variables, self.fmi3).write(self._fmu, values)

    def _write_inputs(self) -> None:
        self._in_io.write(self._fmu, self.inputs)

    def _read_outputs(self) -> None:
        self.outputs.update(self._out_io.read(self._fmu))
