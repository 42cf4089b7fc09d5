"""Generic pythonfmu FMI 2.0 CS slave around a user's exudyn model module (template used by
``cosim.fmus.exudyn_wrap.wrap_exudyn``, which sets ``MODULE = "..."`` and bundles the module).

The module (see ``cosim.fmus.exudyn_wrap`` for the contract) defines ``INPUTS`` (name -> start
value), ``OUTPUTS`` (names), ``PARAMETERS`` (name -> default), ``STEP`` (s, exudyn's solver step)
and ``build(mbs, parameters) -> (apply_inputs, read_outputs)``.  The system is built when leaving
initialisation mode; every doStep applies the inputs and runs exudyn's generalized-alpha solver
(modified Newton) from t to t + h, continuing the same solver between communication points.
FMU state get/set: exudyn's system state (coordinates, velocities, accelerations) and time; a
restored run repeats the original to ~1e-7 relative (the solver restarts and recomputes its
generalized-alpha accelerations).
"""
from __future__ import annotations

import importlib
import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Initial, Fmi2Status

MODULE = "exudyn_model"


class ExudynModel(Fmi2Slave):
    """An exudyn model as an FMU: inputs, outputs and parameters declared by its module."""

    author = "cosim-adaptive (cosim wrap exudyn)"
    description = "exudyn model " + MODULE

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        mod = self._mod = importlib.import_module(MODULE)
        for name, value in dict(mod.INPUTS).items():
            setattr(self, name, float(value))
            self.register_variable(Real(name, causality=Fmi2Causality.input,
                                        variability=Fmi2Variability.continuous))
        for name, value in dict(getattr(mod, "PARAMETERS", {})).items():
            setattr(self, name, float(value))
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed,
                                        initial=Fmi2Initial.exact))
        for name in mod.OUTPUTS:
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.output,
                                        variability=Fmi2Variability.continuous))
        self._sc = self._mbs = self._solver = None
        self._t = 0.0

    def _build(self):
        import exudyn as exu

        self._sc = exu.SystemContainer()
        self._mbs = self._sc.AddSystem()
        params = {k: float(getattr(self, k)) for k in getattr(self._mod, "PARAMETERS", {})}
        self._apply, self._read = self._mod.build(self._mbs, params)
        self._apply(self._mbs, self._inputs())
        self._mbs.Assemble()
        self._solver = None
        self._store()

    def _inputs(self):
        return {k: float(getattr(self, k)) for k in self._mod.INPUTS}

    def _store(self):
        for name, value in self._read(self._mbs).items():
            setattr(self, name, float(value))

    def _settings(self, t0, t1):
        import exudyn as exu

        ss = exu.SimulationSettings()
        ti = ss.timeIntegration
        ti.startTime, ti.endTime = float(t0), float(t1)
        ti.numberOfSteps = max(1, int(math.ceil((t1 - t0) / float(self._mod.STEP) - 1e-9)))
        ti.verboseMode = 0
        ti.newton.useModifiedNewton = True
        ss.solution.file.write = False
        ss.solution.sensors.writePeriod = 1e9
        return ss

    def exit_initialization_mode(self):
        self._build()

    def do_step(self, current_time: float, step_size: float) -> bool:
        import exudyn as exu

        if self._mbs is None:
            self._build()
        if step_size <= 0.0:
            return step_size == 0.0
        self._apply(self._mbs, self._inputs())
        t1 = current_time + step_size
        if self._solver is None or abs(current_time - self._t) > 1e-12:
            self._ss = self._settings(current_time, t1)
            self._solver = exu.MainSolverImplicitSecondOrder()
            self._solver.InitializeSolver(self._mbs, self._ss)
        else:
            self._solver.it.endTime = t1
        try:
            ok = self._solver.SolveSteps(self._mbs, self._ss)
        except Exception as err:  # exudyn raises its own error types
            ok, msg = False, str(err)
        else:
            msg = "solver did not converge"
        if not ok:
            self.log(f"exudyn model {MODULE} failed at t = {current_time:.6g} s: {msg}",
                     status=Fmi2Status.error)
            return False
        sd = self._mbs.systemData
        sd.SetSystemState(systemStateList=sd.GetSystemState(),
                          configuration=exu.ConfigurationType.Initial)
        self._t = t1
        self._store()
        return True

    def _get_fmu_state(self):
        state = super()._get_fmu_state()
        if self._mbs is not None:
            state["__exudyn"] = [list(map(float, v)) for v in self._mbs.systemData.GetSystemState()]
        state["__t"] = self._t
        return state

    def _set_fmu_state(self, state):
        import exudyn as exu

        state = dict(state)
        sys_state = state.pop("__exudyn", None)
        self._t = state.pop("__t", 0.0)
        super()._set_fmu_state(state)
        if sys_state is not None:
            if self._mbs is None:
                self._build()
            for cfg in (exu.ConfigurationType.Initial, exu.ConfigurationType.Current):
                self._mbs.systemData.SetSystemState(systemStateList=sys_state, configuration=cfg)
            self._solver = None
            self._store()
