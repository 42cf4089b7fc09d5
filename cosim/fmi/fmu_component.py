"""FMU components: one FMU instance (FMI 2.0 / 3.0, Co-Simulation or Model Exchange) as a Component.

Promise: ``FMUComponent(name, path, ...)`` validates the file and the scenario's values and
- sets the parameters and start values before initialisation (``setup``),
- for Co-Simulation calls the FMU's own ``doStep`` (``cosim.fmi.cosimulation``),
- for Model Exchange integrates the FMU between communication points with fmpy's CVODE at the
  given relative tolerance, with time, state and step events (``cosim.fmi.model_exchange``),
- turns an error status (discard/error/fatal) into a ``ComponentError`` with the FMU's last log
  message, and ends the instance on every path (``terminate``): freed, or for a pythonfmu FMU
  reset and kept for the next run in this thread (``cosim.fmi.pool``),
- raises ``TerminationRequested`` (``cosim.fmi.termination``) when the FMU asks to end the run,
  with its outputs at that time read,
- names FMI 3 array elements ``y[1]``, ``y[2]``, ... (``cosim.fmi.arrays``) and keeps every value
  in its own Python kind (``cosim.fmi.values``): inputs and outputs are dicts of element name ->
  float, int, bool, str or bytes.

Bad input (missing or corrupt file, clocks, unknown variable, wrong causality, type or size)
raises ``FMUInputError`` naming the FMU and the variable; the CLI turns it into exit code 2.
"""
from __future__ import annotations

from collections import deque
from pathlib import Path
from typing import Any

from cosim.core.component import Component
from cosim.core.errors import ComponentError, StepDiscarded, did_you_mean
from cosim.fmi import pool
from cosim.fmi.arrays import dimension_sizes, element_names, flatten, spread
from cosim.fmi.cosimulation import CoSimulationDriver, fast_step, uses_event_mode
from cosim.fmi.description import (
    FMUInputError,
    check_supported,
    choose_interface,
    has_feedthrough,
    read_description,
)
from cosim.fmi.model_exchange import ModelExchangeDriver
from cosim.fmi.sampling import is_sampled
from cosim.fmi.step_constraint import read_step_constraint
from cosim.fmi.termination import TerminationRequested
from cosim.fmi.values import FLOAT_TYPES, VariableIO, check_value, kind, start_value

_ERROR_STATUS = 3  # fmi2Error / fmi3Error
_DISCARD_STATUS = 2  # fmi2Discard / fmi3Discard: the step was not taken (rollback may retry it)


class _CallGuard:
    """Turns an fmpy exception into a ComponentError with the FMU's last log message."""

    def __init__(self, comp: "FMUComponent", what: str):
        self.comp, self.what = comp, what

    def __enter__(self):
        return self

    def __exit__(self, etype, exc, tb):
        if exc is None or isinstance(exc, (ComponentError, FMUInputError)):
            return False
        kind = StepDiscarded if getattr(exc, "status", None) == _DISCARD_STATUS else ComponentError
        raise kind(f"{self.what}: {exc}{self.comp._last_log()}") from None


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
        self._check_supported()
        self.interface = choose_interface(self.md, interface, self.path)
        self.rtol = float(rtol)
        self._vars = {v.name: v for v in self.md.modelVariables}
        for key, value in (parameters or {}).items():
            self._check_settable(key, value)
        self.parameters = dict(parameters or {})
        by_vr = {v.valueReference: v for v in self.md.modelVariables}
        #: element names of every variable (``[name]`` for a scalar; cosim.fmi.arrays)
        self._elements = {v.name: element_names(v.name, dimension_sizes(v, by_vr, self.parameters))
                          for v in self.md.modelVariables}
        self._element_of = {e: self._vars[n] for n, names in self._elements.items() for e in names}
        for key, value in self.parameters.items():
            self._check_size(key, value)
        # Clock variables are not values (cosim.fmi.clocked drives them)
        ins = [v for v in self.md.modelVariables if v.causality == "input" and v.type != "Clock"]
        outs = [v for v in self.md.modelVariables if v.causality == "output" and v.type != "Clock"]
        self.inputs = self._start_values(ins)
        for v in ins:  # a scenario's start value of an input holds until something drives it
            if v.name in self.parameters:
                self.inputs.update(spread(self._elements[v.name], self.parameters[v.name]))
        self.outputs = self._start_values(outs)
        #: Real/Float64/Float32 outputs: read as Python floats, start values coerced to float
        self.float_outputs = frozenset(e for v in outs if v.type in FLOAT_TYPES
                                       for e in self._elements[v.name])
        self.feedthrough = has_feedthrough(self.md) if feedthrough is None else bool(feedthrough)
        #: an exported controller: its outputs after doStep(t, h) belong to t (cosim.fmi.sampling)
        self.samples_at_step_start = self.interface == "cs" and is_sampled(self.path)
        #: the FMU's fixed internal step, if it declares one (cosim.fmi.step_constraint)
        self.step_constraint = read_step_constraint(self.path, self.md) if self.interface == "cs" else None
        self._fmu = None
        self._driver = None
        #: the whole CS step in one function, once set up (``cosim.fmi.cosimulation.fast_step``)
        self._fast_step = None
        self._instance: pool.Instance | None = None
        self._log: deque[str] = deque(maxlen=20)
        #: the worst status the FMU logged during the current step (fmi2/fmi3Status: 3 = error)
        self._worst_logged = 0
        self._time = 0.0
        #: between setup and end_initialization: the FMU is in initialization mode
        self._initializing = False
        #: a feedthrough FMU's outputs were read in initialization mode (from routed inputs)
        self._read_in_initialization = False
        self._out_io = VariableIO([(v, self._elements[v.name]) for v in outs], self.fmi3)
        self._in_io = VariableIO([(v, self._elements[v.name]) for v in ins], self.fmi3)

    def _check_supported(self) -> None:
        """FMUInputError for an FMU this class does not run (``check_supported``)."""
        check_supported(self.md, self.path)

    def _start_values(self, variables) -> dict[str, Any]:
        """{element name: start value} of the variables (arrays broadcast a scalar start)."""
        values = {}
        for v in variables:
            values.update(spread(self._elements[v.name], start_value(v)))
        return values

    def parameter_value(self, name: str) -> Any:
        """The value the FMU will start with: the scenario's, else the declared start value."""
        if name in self.parameters:
            return self.parameters[name]
        return start_value(self._vars[name])

    def array_elements(self, name: str) -> list[str] | None:
        """The element names of the array variable ``name`` (None for scalars and unknowns)."""
        v = self._vars.get(name)
        return self._elements[name] if v is not None and getattr(v, "dimensions", None) else None

    def variable_kind(self, name: str) -> str:
        """'float', 'int', 'bool', 'str' or 'bytes': what the variable (or element) carries."""
        v = self._element_of.get(name) or self._vars[name]
        return kind(v.type)

    # ----------------------------------------------------------------------------- checks
    def _check_settable(self, key: str, value: Any) -> None:
        v = self._vars.get(key)
        if v is None:
            raise FMUInputError(f"FMU '{self.name}' ({self.path.name}) has no variable '{key}'"
                                + did_you_mean(key, self._vars, "variables"))
        if v.causality not in ("parameter", "structuralParameter", "input") and not (
            v.causality == "local" and v.initial in (None, "exact", "approx") and v.start is not None
        ):
            raise FMUInputError(
                f"FMU '{self.name}': variable '{key}' has causality '{v.causality}' and cannot be set"
            )
        if isinstance(value, (list, tuple)) and not getattr(v, "dimensions", None):
            raise FMUInputError(f"FMU '{self.name}': '{key}' is a scalar, got the list {value!r}")
        check_value(f"FMU '{self.name}'", key, v.type, value)
        if hasattr(self, "_elements"):
            self._check_size(key, value)

    def _check_size(self, key: str, value: Any) -> None:
        """An array parameter's list must have one value per element (a scalar sets them all)."""
        n = len(self._elements[key])
        if isinstance(value, (list, tuple)) and len(flatten(value)) != n:
            raise FMUInputError(f"FMU '{self.name}': '{key}' has {n} elements, got "
                                f"{len(flatten(value))} values")

    # ------------------------------------------------------------------------- life cycle
    def setup(self, t0: float) -> None:
        """Instantiate, set the parameters and start values, enter initialization mode (and
        stay there: ``init_outputs`` sets the routed inputs and reads the outputs again until
        the master's values settle, ``end_initialization`` leaves it)."""
        self._time = t0
        self._written: dict[str, Any] = {}
        self._instance = pool.open_instance(self.path, self.md, self.interface, self.name,
                                            self._logger)
        self._fmu = fmu = self._instance.fmu
        with self._calls("initialisation"):
            values = {**self.parameters, **self.inputs}
            self._written = dict(self.inputs)
            if self.fmi3:
                self._set_values(values)
                fmu.enterInitializationMode(startTime=t0, tolerance=self.rtol)
            else:
                fmu.setupExperiment(startTime=t0, tolerance=self.rtol)
                self._set_values(values)
                fmu.enterInitializationMode()
            self._initializing, self._read_in_initialization = True, False
            self._out_io.bind(fmu)
            if not self.feedthrough:  # outputs of the start values (a feedthrough FMU's are
                self._read_outputs()  # read from its routed inputs: a stateful one computes once)

    def init_outputs(self, t0: float) -> None:
        """The inputs routed at t0 (e.g. a table's value at t0, a controller's first command)
        replace the start values; outputs that depend on them (a feedthrough FMU's) are read
        again (in initialization mode until ``end_initialization``, which reads them all)."""
        first = self._initializing and self.feedthrough and not self._read_in_initialization
        if self._fmu is None or (not first and all(self._written.get(n) == v
                                                   for n, v in self.inputs.items())):
            return
        self._read_in_initialization = self._initializing
        with self._calls(f"setting the inputs at t = {t0:g} s"):
            if self._initializing:
                self._set_changed_inputs()
                if not self.feedthrough:  # declared independent of the inputs (ModelStructure):
                    return  # its outputs of setup stay those of t0 while the values settle
            elif self.interface == "cs":
                self._write_inputs()
            else:
                self._me_inputs()
            self._read_outputs()

    def end_initialization(self, t0: float) -> None:
        """Leave initialization mode (inputs set since the last ``init_outputs`` written first)
        and read the outputs the FMU starts stepping from."""
        if self._fmu is None or not self._initializing:
            return
        fmu = self._fmu
        with self._calls("leaving initialisation"):
            self._set_changed_inputs()
            fmu.exitInitializationMode()
            self._initializing = False
            if self.interface == "me":
                self._driver = ModelExchangeDriver(fmu, self.md, self.fmi3, self.rtol)
                self._driver.start(t0)
            else:
                self._driver = CoSimulationDriver(fmu, self.fmi3, uses_event_mode(self.md))
                self._initial_event_mode(t0)
            self._in_io.bind(fmu, setter=True)
            self._fast_step = fast_step(self)
            self._read_outputs()

    def _initial_event_mode(self, t0: float) -> None:
        """FMI 3 CS with event mode: the FMU is in Event Mode after exitInitializationMode;
        its discrete states are updated there and it enters Step Mode."""
        if self._driver.event_mode:
            self._driver.leave_event_mode(t0)

    def get_outputs(self) -> dict[str, Any]:
        if self._initializing:  # used outside a master: set up is ready to step
            self.end_initialization(self._time)
        return self.outputs

    def step(self, t: float, h: float) -> None:
        # the hot path: no context manager, no message formatted unless something fails
        self._worst_logged = 0
        try:
            if self._fast_step is not None:  # FMI 2 CS, floats: the whole step in one call
                self._fast_step(t, h)
                return
            if self._initializing:  # stepped outside a master, right after setup
                self.end_initialization(t)
                return self.step(t, h)
            if self.interface == "cs":
                self._in_io.write_changed(self._fmu, self.inputs)
                self._driver.step(t, h)
            else:
                self._me_inputs()
                self._driver.integrate(t + h)
        except TerminationRequested as exc:
            self._terminated(exc)
        except (ComponentError, FMUInputError):
            raise
        except Exception as exc:  # a discarded step may be retried (rollback): StepDiscarded
            kind = StepDiscarded if getattr(exc, "status", None) == _DISCARD_STATUS else ComponentError
            raise kind(f"step at t = {t:g} s: {exc}{self._last_log()}") from None
        self._time = t + h
        try:
            self._out_io.read_into(self._fmu, self.outputs)
        except Exception as exc:
            raise ComponentError(f"step at t = {t:g} s: {exc}{self._last_log()}") from None

    #: the step ``cosim.master.fused_loop`` may take in its generated loop (a subclass's own is not)
    fused_step = step

    def _terminated(self, exc: TerminationRequested) -> None:
        """The FMU asked to end the run while stepping: its outputs at that time, then the
        request named with this component (a discard with an error logged is a failure)."""
        if self._worst_logged >= _ERROR_STATUS:  # e.g. pythonfmu: discard + an error logged
            raise ComponentError(f"the FMU discarded the step with an error{self._last_log()}")
        self._time = exc.time
        self._read_outputs_after_termination()
        raise TerminationRequested(exc.time, self.name, exc.how) from None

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
                    self._driver.in_event_mode(lambda: self._set_values({name: value}))
                else:
                    self._set_values({name: value})

    def terminate(self) -> None:
        self._initializing = False
        instance, self._instance = self._instance, None
        self._fmu = self._driver = self._fast_step = None
        if instance is not None:
            instance.close()

    # ---------------------------------------------------------------- state save/restore
    def can_save_state(self) -> bool:
        """The FMU declares canGetAndSetFMUstate (Co-Simulation)."""
        return self.interface == "cs" and bool(getattr(self.md.coSimulation, "canGetAndSetFMUstate", False))

    @property
    def interpolates_inputs(self) -> bool:
        """An FMI 2 Co-Simulation FMU declaring canInterpolateInputs (takes input derivatives)."""
        return self.interface == "cs" and not self.fmi3 and \
            bool(getattr(self.md.coSimulation, "canInterpolateInputs", False))

    def set_input_derivatives(self, derivatives: dict[str, list[float]]) -> None:
        """``fmi2SetRealInputDerivatives`` before the next step: ``derivatives[name][k - 1]`` is
        the k-th time derivative of input ``name`` at the step's start (its unit / s^k)."""
        vrs, orders, values = [], [], []
        for name, ders in derivatives.items():
            vr = self._vars[name].valueReference
            for k, d in enumerate(ders, 1):
                vrs.append(vr)
                orders.append(k)
                values.append(float(d))
        with self._calls("setting input derivatives"):
            self._fmu.setRealInputDerivatives(vrs, orders, values)

    def get_state(self):
        if not self.md.coSimulation or not getattr(self.md.coSimulation, "canGetAndSetFMUstate", False):
            raise NotImplementedError(f"FMU '{self.name}' cannot get/set its state")
        return self._fmu.getFMUState()

    def set_state(self, state) -> None:
        self._fmu.setFMUState(state)
        self._in_io.forget()  # the restored state carries its own input values
        with self._calls("reading the outputs of the restored state"):
            self._read_outputs()  # the outputs are those of the restored state

    def free_state(self, state) -> None:
        if self._fmu is not None:
            self._fmu.freeFMUState(state)

    # --------------------------------------------------------------------------- helpers
    def _logger(self, *args) -> None:
        # FMI 2: (env, instanceName, status, category, message); FMI 3: (env, status, category, message)
        msg, status = args[-1], args[-3]
        self._worst_logged = max(self._worst_logged, int(status))
        if isinstance(msg, bytes):
            msg = msg.decode("utf-8", "replace")
        self._log.append(str(msg))

    def _last_log(self) -> str:
        """'; FMU says: <its last log message>' ('' when it said nothing)."""
        last = next((m for m in reversed(self._log) if m.strip()), "")
        return f"; FMU says: {last.strip()}" if last else ""

    def _calls(self, what: str) -> _CallGuard:
        return _CallGuard(self, what)

    def _set_values(self, values: dict[str, Any]) -> None:
        """Set variables by name (an array from a list, or a scalar for every element) or by
        element name (``u[2]``; an array is always set whole, its other elements from the
        current inputs); structural parameters first (they size the arrays)."""
        flat: dict[str, Any] = {}
        chosen: dict[str, Any] = {}
        for key, value in values.items():
            if key in self._vars:
                v = self._vars[key]
                flat.update(spread(self._elements[key], value))
            else:
                v = self._element_of[key]
                flat[key] = value
            chosen[v.name] = v
        for name in chosen:
            for e in self._elements[name]:
                flat.setdefault(e, self.inputs.get(e))
        order = sorted(chosen.values(), key=lambda v: v.causality != "structuralParameter")
        VariableIO([(v, self._elements[v.name]) for v in order], self.fmi3).write(self._fmu, flat)
        self._in_io.forget()  # an input may have been set here: write them all before the next step

    def _set_changed_inputs(self) -> None:
        """Initialization mode: set the inputs that changed since they were last set."""
        changed = {n: v for n, v in self.inputs.items() if self._written.get(n) != v}
        if changed:
            self._set_values(changed)
            self._written.update(changed)

    def _write_inputs(self) -> None:
        self._in_io.write(self._fmu, self.inputs)
        self._written = dict(self.inputs)  # what init_outputs compares with

    def _me_inputs(self) -> None:
        """Model Exchange: inputs that changed since the last step jump the right-hand side.
        Discrete ones are set in event mode (with event iteration), continuous ones in
        continuous-time mode; either restarts the solver.  Unchanged inputs cost nothing."""
        changed = [n for n, v in self.inputs.items() if self._written.get(n) != v]
        if not changed:
            return
        discrete = {n: self.inputs[n] for n in changed
                    if self._element_of[n].variability != "continuous"}
        continuous = {n: self.inputs[n] for n in changed if n not in discrete}
        if discrete:
            self._driver.in_event_mode(lambda: self._set_values(discrete))
        if continuous:
            self._set_values(continuous)
            self._driver.continuous_input_changed()
        self._written.update(self.inputs)

    def _read_outputs_after_termination(self) -> None:
        """Outputs at the termination time, where the FMU still answers (it may not)."""
        try:
            self._read_outputs()
        except Exception:
            pass

    def _read_outputs(self) -> None:
        self._out_io.read_into(self._fmu, self.outputs)
