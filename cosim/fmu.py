"""FMU components through fmpy: FMI 2.0 / 3.0 Co-Simulation and Model Exchange.

Promise: ``open_fmu(path, name, ...)`` validates the file and returns a ``Component`` that
- sets the scenario's parameters and start values before initialisation (``setup``),
- for Co-Simulation calls the FMU's own ``doStep``,
- for Model Exchange integrates the FMU between communication points with fmpy's CVODE at the
  given relative tolerance, handling time events (``nextEventTime``), state events (event
  indicators) and step events (``completedIntegratorStep``) in event mode as the standard requires,
- turns an error status (discard/error/fatal) into a ``ComponentError`` with the FMU's last log
  message, and frees the instance on every path (``terminate``).

Bad input (missing or corrupt file, unknown variable, wrong causality) raises ``FMUInputError``
naming the FMU and the variable; the CLI turns it into exit code 2.
"""
from __future__ import annotations

import shutil
import sys
import tempfile
import zipfile
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np

from cosim.component import Component, ComponentError
from cosim.errors import InputError, StepDiscarded


class FMUInputError(InputError):
    """A user's mistake about an FMU: file, variable name, causality or value."""


def read_description(path: Path):
    """fmpy ModelDescription of the FMU at ``path``; FMUInputError if missing or corrupt."""
    from fmpy import read_model_description

    path = Path(path)
    if not path.exists():
        raise FMUInputError(f"FMU file not found: {path}")
    if not zipfile.is_zipfile(path):
        raise FMUInputError(f"not an FMU (not a zip archive): {path}")
    try:
        return read_model_description(str(path), validate=False)
    except Exception as exc:  # fmpy raises plain Exceptions for broken XML
        raise FMUInputError(f"corrupt FMU {path}: {exc}") from None


def describe_variables(md) -> list[dict[str, Any]]:
    """Rows (name, causality, variability, type, start, unit, description) for ``cosim inspect``."""
    rows = []
    for v in md.modelVariables:
        unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None)
        rows.append(
            dict(
                name=v.name,
                causality=v.causality,
                variability=v.variability,
                type=v.type,
                start=v.start,
                unit=unit or "",
                description=v.description or "",
            )
        )
    return rows


_SETTABLE_BEFORE_INIT = {"parameter", "input", "local", "independent", "structuralParameter"}


class FMUComponent(Component):
    """One FMU instance.  Inputs/outputs are the FMU's input/output variables (floats)."""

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
        self.interface = _choose_interface(self.md, interface, self.path)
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
        self.feedthrough = _has_feedthrough(self.md) if feedthrough is None else bool(feedthrough)
        self._fmu = None
        self._unzipdir: str | None = None
        self._log: deque[str] = deque(maxlen=20)
        self._time = 0.0
        self._solver = None
        self._next_event_time: float | None = None

    # ----------------------------------------------------------------------------- checks
    def _check_settable(self, key: str, value: Any) -> None:
        v = self._vars.get(key)
        if v is None:
            raise FMUInputError(
                f"FMU '{self.name}' ({self.path.name}) has no variable '{key}'"
                + _suggest(key, self._vars)
            )
        if v.causality not in ("parameter", "input") and not (
            v.causality == "local" and v.initial in (None, "exact", "approx") and v.start is not None
        ):
            raise FMUInputError(
                f"FMU '{self.name}': variable '{key}' has causality '{v.causality}' and cannot be set"
            )
        if v.type in ("Real", "Float64", "Float32"):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise FMUInputError(f"FMU '{self.name}': '{key}' expects a number, got {value!r}")
        elif v.type in ("Integer", "Int32", "Int64", "Enumeration"):
            if isinstance(value, bool) or not isinstance(value, int):
                raise FMUInputError(f"FMU '{self.name}': '{key}' expects an integer, got {value!r}")
        elif v.type == "Boolean" and not isinstance(value, bool):
            raise FMUInputError(f"FMU '{self.name}': '{key}' expects true/false, got {value!r}")

    # ------------------------------------------------------------------------- life cycle
    def setup(self, t0: float) -> None:
        from fmpy import extract
        from fmpy.simulation import instantiate_fmu

        self._time = t0
        self._unzipdir = tempfile.mkdtemp(prefix=f"cosim-{self.name}-")
        extract(str(self.path), self._unzipdir)
        fmi_type = "CoSimulation" if self.interface == "cs" else "ModelExchange"
        saved_path = list(sys.path)
        _forget_python_slave(Path(self._unzipdir))
        try:
            self._fmu = instantiate_fmu(
                self._unzipdir, self.md, fmi_type=fmi_type, logger=self._logger, debug_logging=True
            )
        except Exception as exc:
            raise ComponentError(f"cannot instantiate: {exc}") from None
        finally:
            # Python-built FMUs (pythonfmu) put their resources first on sys.path and never take
            # them off; the folder is deleted at terminate, so restore the path
            sys.path[:] = saved_path
        fmu = self._fmu
        with self._calls("initialisation"):
            values = {**self.parameters, **{k: self.inputs[k] for k in self.inputs}}
            if self.fmi3:
                self._set_values(values)
                fmu.enterInitializationMode(startTime=t0, tolerance=self.rtol)
            else:
                fmu.setupExperiment(startTime=t0, tolerance=self.rtol)
                self._set_values(values)
                fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            if self.interface == "me":
                self._me_initial_event_update()
                self._me_make_solver(t0)
        self._read_outputs()

    def step(self, t: float, h: float) -> None:
        with self._calls(f"step at t = {t:g} s"):
            self._write_inputs()
            if self.interface == "cs":
                result = self._fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
                # FMI 3: (eventHandlingNeeded, terminateSimulation, earlyReturn, lastSuccessfulTime)
                if self.fmi3 and result[1]:
                    raise ComponentError(f"the FMU requested termination at t = {result[3]:g} s")
            else:
                self._me_integrate(t, t + h)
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
                    self._fmu.enterEventMode()
                    self._set_values({name: value})
                    self._me_event_iteration()
                    self._fmu.enterContinuousTimeMode()
                    self._solver.reset(self._time)
                else:
                    self._set_values({name: value})

    def terminate(self) -> None:
        fmu, self._fmu = self._fmu, None
        self._solver = None
        if fmu is not None:
            try:
                fmu.terminate()
            except Exception:
                pass
            try:
                fmu.freeInstance()
            except Exception:
                pass
            try:  # unload the shared library: each run extracts the FMU to a new folder
                fmu.freeLibrary()
            except Exception:
                pass
        if self._unzipdir:
            shutil.rmtree(self._unzipdir, ignore_errors=True)
            self._unzipdir = None

    # ---------------------------------------------------------------- state save/restore
    def get_state(self):
        if not self.md.coSimulation or not getattr(self.md.coSimulation, "canGetAndSetFMUstate", False):
            raise NotImplementedError(f"FMU '{self.name}' cannot get/set its state")
        return self._fmu.getFMUState()

    def set_state(self, state) -> None:
        self._fmu.setFMUState(state)

    def free_state(self, state) -> None:
        if self._fmu is not None:
            self._fmu.freeFMUState(state)

    # --------------------------------------------------------------------------- helpers
    def _logger(self, *args) -> None:
        # FMI 2: (env, instanceName, status, category, message); FMI 3: (env, status, category, message)
        msg = args[-1]
        if isinstance(msg, bytes):
            msg = msg.decode("utf-8", "replace")
        self._log.append(str(msg))

    class _CallGuard:
        def __init__(self, comp: "FMUComponent", what: str):
            self.comp, self.what = comp, what

        def __enter__(self):
            return self

        def __exit__(self, etype, exc, tb):
            if exc is None or isinstance(exc, (ComponentError, FMUInputError)):
                return False
            last = next((m for m in reversed(self.comp._log) if m.strip()), "")
            detail = f"; FMU says: {last.strip()}" if last else ""
            kind = StepDiscarded if getattr(exc, "status", None) == 2 else ComponentError  # discard
            raise kind(f"{self.what}: {exc}{detail}") from None

    def _calls(self, what: str) -> "_CallGuard":
        return FMUComponent._CallGuard(self, what)

    def _set_values(self, values: dict[str, Any]) -> None:
        fmu = self._fmu
        groups: dict[str, tuple[list, list]] = {}
        for key, value in values.items():
            v = self._vars[key]
            t = v.type
            if t in ("Real", "Float64"):
                setter = "setFloat64" if self.fmi3 else "setReal"
                value = float(value)
            elif t == "Float32":
                setter, value = "setFloat32", float(value)
            elif t in ("Integer", "Enumeration"):
                setter, value = ("setInt32" if self.fmi3 else "setInteger"), int(value)
            elif t in ("Int32", "Int64"):
                setter, value = f"set{t}", int(value)
            elif t == "Boolean":
                setter, value = "setBoolean", bool(value)
            elif t == "String":
                setter, value = "setString", str(value)
            else:
                raise FMUInputError(f"FMU '{self.name}': cannot set '{key}' of type {t}")
            vrs, vals = groups.setdefault(setter, ([], []))
            vrs.append(v.valueReference)
            vals.append(value)
        for setter, (vrs, vals) in groups.items():
            getattr(fmu, setter)(vrs, vals)

    def _write_inputs(self) -> None:
        if not self._inputs:
            return
        if not hasattr(self, "_in_vrs"):
            self._in_real = all(v.type in ("Real", "Float64") for v in self._inputs)
            self._in_vrs = [v.valueReference for v in self._inputs]
            self._in_names = [v.name for v in self._inputs]
        if self._in_real:
            vals = [float(self.inputs[n]) for n in self._in_names]
            (self._fmu.setFloat64 if self.fmi3 else self._fmu.setReal)(self._in_vrs, vals)
        else:
            self._set_values({n: self.inputs[n] for n in self._in_names})

    def _read_outputs(self) -> None:
        if not self._outputs:
            return
        if not hasattr(self, "_out_groups"):
            groups: dict[str, tuple[list, list]] = {}
            for v in self._outputs:
                t = v.type
                if t in ("Real", "Float64"):
                    g = "getFloat64" if self.fmi3 else "getReal"
                elif t in ("Integer", "Enumeration"):
                    g = "getInt32" if self.fmi3 else "getInteger"
                elif t in ("Int32", "Int64", "Float32", "Boolean"):
                    g = f"get{t}"
                else:
                    continue
                vrs, names = groups.setdefault(g, ([], []))
                vrs.append(v.valueReference)
                names.append(v.name)
            self._out_groups = groups
        for getter, (vrs, names) in self._out_groups.items():
            vals = getattr(self._fmu, getter)(vrs)
            for n, val in zip(names, vals):
                self.outputs[n] = float(val)

    # ------------------------------------------------------------------- Model Exchange
    def _me_initial_event_update(self) -> None:
        self._me_event_iteration()
        self._fmu.enterContinuousTimeMode()

    def _me_event_iteration(self) -> None:
        fmu = self._fmu
        update = fmu.updateDiscreteStates if self.fmi3 else fmu.newDiscreteStates
        needed, terminate = True, False
        while needed and not terminate:
            needed, terminate, _, _, defined, t_next = update()
        if terminate:
            raise ComponentError("the FMU requested termination")
        self._next_event_time = t_next if defined else None

    def _me_make_solver(self, t0: float) -> None:
        from fmpy.sundials import CVodeSolver

        fmu = self._fmu
        nx = self.md.numberOfContinuousStates
        nz = self.md.numberOfEventIndicators
        self._solver = CVodeSolver(
            nx=nx,
            nz=nz,
            get_x=fmu.getContinuousStates,
            set_x=fmu.setContinuousStates,
            get_dx=fmu.getContinuousStateDerivatives if self.fmi3 else fmu.getDerivatives,
            get_z=fmu.getEventIndicators,
            get_nominals=fmu.getNominalsOfContinuousStates,
            set_time=fmu.setTime,
            input=_HeldInputs(),
            startTime=t0,
            relativeTolerance=self.rtol,
            maxNumSteps=100000,
        )

    def _me_integrate(self, t: float, t_end: float) -> None:
        """Integrate from t to t_end, stopping at time and state events on the way."""
        fmu = self._fmu
        # inputs changed at the communication point: continuous inputs need no event, but the
        # solver must restart from the (possibly discontinuous) right-hand side
        self._solver.reset(t)
        time = t
        while time < t_end and not np.isclose(time, t_end, rtol=0, atol=1e-12 * max(1.0, abs(t_end))):
            target = t_end
            te = self._next_event_time
            if te is not None and time < te < target:
                target = te
            state_event, _, time = self._solver.step(time, target)
            fmu.setTime(time)
            time_event = te is not None and np.isclose(time, te, rtol=0, atol=1e-12 * max(1.0, abs(te)))
            step_event = False
            if self.md.modelExchange.needsCompletedIntegratorStep:
                step_event, terminate = fmu.completedIntegratorStep()
                if terminate:
                    raise ComponentError(f"the FMU requested termination at t = {time:g} s")
            if state_event or time_event or step_event:
                fmu.enterEventMode()
                self._me_event_iteration()
                fmu.enterContinuousTimeMode()
                self._solver.reset(time)


def _forget_python_slave(unzipdir: Path) -> None:
    """A pythonfmu FMU imports its slave module by name; drop an earlier FMU's module of the same
    name so that a rebuilt FMU runs its own code, not the one cached in sys.modules."""
    marker = unzipdir / "resources" / "slavemodule.txt"
    if marker.is_file():
        name = marker.read_text().strip().splitlines()[0].strip()
        sys.modules.pop(Path(name).stem, None)


class _HeldInputs:
    """Inputs are held constant between communication points (zero-order hold), set by the
    master before each step, so the solver's input hook has nothing to do."""

    def apply(self, *args, **kwargs) -> None:
        return None

    def nextEvent(self, time: float) -> float:
        return float("inf")


def _choose_interface(md, requested: str | None, path: Path) -> str:
    has_cs, has_me = md.coSimulation is not None, md.modelExchange is not None
    if requested is None:
        return "cs" if has_cs else "me"
    requested = requested.lower()
    if requested not in ("cs", "me"):
        raise FMUInputError(f"interface must be 'cs' or 'me', got '{requested}'")
    if requested == "cs" and not has_cs:
        raise FMUInputError(f"FMU {path.name} has no Co-Simulation interface")
    if requested == "me" and not has_me:
        raise FMUInputError(f"FMU {path.name} has no Model Exchange interface")
    return requested


def _has_feedthrough(md) -> bool:
    """True when some output is declared to depend on an input (ModelStructure).  Outputs with
    no declared dependencies are taken as not feedthrough (a Co-Simulation FMU computes its
    outputs at the end of a step); a scenario can override with ``feedthrough = true``."""
    inputs = {id(v) for v in md.modelVariables if v.causality == "input"}
    for unknown in getattr(md, "outputs", []) or []:
        deps = getattr(unknown, "dependencies", None)
        if deps and any(id(d) in inputs for d in deps):
            return True
    return False


def _start_float(v) -> float:
    try:
        return float(v.start) if v.start is not None else 0.0
    except (TypeError, ValueError):
        return 0.0


def _suggest(key: str, names) -> str:
    import difflib

    close = difflib.get_close_matches(key, list(names), n=3)
    return f" (did you mean {', '.join(repr(c) for c in close)}?)" if close else ""
