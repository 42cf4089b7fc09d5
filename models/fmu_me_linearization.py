"""Linear model of a Model Exchange FMU (FMI 2.0 or 3.0) from its own derivatives (fmpy, in
process).

The FMU is instantiated, given ``parameters`` and the inputs' operating values, initialised
(event iteration included) and put in continuous-time mode; its initial continuous states are
the default operating point, overridden by ``about``.  The states are set with
``fmi2SetContinuousStates`` (``fmi3SetContinuousStates``) and the inputs with ``fmi2SetReal``
(``fmi3SetFloat64``); f0 is ``fmi2GetDerivatives`` (``fmi3GetContinuousStateDerivatives``).

Method: when the FMU declares ``providesDirectionalDerivative(s)``, each column of A and B is
one ``fmi2GetDirectionalDerivative`` (``fmi3GetDirectionalDerivative``) call (unknowns: the
derivatives, known: one state or input with seed 1) -- exact to the FMU's own arithmetic;
otherwise central differences of the derivatives with step 1e-6 x max(1, |value|) (``linear_model.central_differences``;
about 1e-9 relative for smooth dynamics).  tests/models/test_fmu_reduced_model_fmi.py measures both
against the analytic Jacobian of a damped pendulum (FMI 2: directional exact, differences 3e-11
relative) and the differences against a Van der Pol oscillator's (FMI 3: 9e-11).

States: the listed ``states`` must be the FMU's continuous states (the variables its derivatives
are declared of), each once, in any order: else an InputError listing them.
"""
from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np

from cosim.core.errors import InputError
from cosim.models.fmu_names import state_list_error
from cosim.models.linear_model import LinearModel, central_differences

#: relative central-difference step
STEP = 1e-6


def continuous_states(md) -> list:
    """The FMU's continuous-state variables, in the FMU's order (``md.derivatives``)."""
    return [d.variable.derivative for d in md.derivatives]


#: fmpy setter per FMI 2 / FMI 3 variable type (FMI 3 names: ``set<Type>``)
_FMI2_SETTERS = {"Real": "setReal", "Integer": "setInteger", "Enumeration": "setInteger",
                 "Boolean": "setBoolean", "String": "setString"}


def set_values(fmu, variables: dict, values: dict) -> None:
    """Set {name: value} on an fmpy FMI 2 or FMI 3 instance by the variable's type."""
    for name, value in values.items():
        v = variables[name]
        setter = _FMI2_SETTERS.get(v.type, f"set{v.type}")
        cast = float if v.type in ("Real", "Float64", "Float32") else \
            bool if v.type == "Boolean" else str if v.type in ("String",) else int
        getattr(fmu, setter)([v.valueReference], [cast(value)])


class _Instance:
    """A Model Exchange instance of an FMI 2.0 or 3.0 FMU (``cosim.fmi.pool.open_instance``, the
    project's one place that creates FMU instances), initialised with ``parameters`` and
    ``inputs`` and in continuous-time mode: states, derivatives, inputs, directional derivatives
    in one interface."""

    def __init__(self, path: Path, md, parameters: dict, inputs: dict):
        from cosim.fmi.pool import open_instance  # lazy: pulls fmpy

        self.fmi3 = md.fmiVersion.startswith("3")
        self.instance = open_instance(path, md, "me", "linearize", None)
        self.fmu = self.instance.fmu
        self.nx = len(md.derivatives)
        self.buf = np.zeros(self.nx)
        self.ptr = self.buf.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        variables = {v.name: v for v in md.modelVariables}
        try:
            self._initialise(variables, parameters, inputs)
        except Exception as exc:  # fmpy raises for any error status
            self.instance.close()
            raise InputError(f"model = 'fmu': {path.name} failed to initialise with the model's "
                             f"parameters: {str(exc).splitlines()[0] if str(exc) else exc!r}"
                             ) from None

    def _initialise(self, variables, parameters, inputs) -> None:
        fmu = self.fmu
        if not self.fmi3:
            fmu.setupExperiment(startTime=0.0)
        set_values(fmu, variables, parameters)
        set_values(fmu, variables, inputs)
        fmu.enterInitializationMode(**({"startTime": 0.0} if self.fmi3 else {}))
        fmu.exitInitializationMode()
        update = fmu.updateDiscreteStates if self.fmi3 else fmu.newDiscreteStates
        for _ in range(100):
            if not update()[0]:
                break
        fmu.enterContinuousTimeMode()

    def states(self) -> np.ndarray:
        self.fmu.getContinuousStates(self.ptr, self.nx)
        return self.buf.copy()

    def rates(self, x, u_vrs, u) -> np.ndarray:
        """The derivatives at states x (FMU order) and inputs u (value references u_vrs)."""
        self.buf[:] = x
        self.fmu.setContinuousStates(self.ptr, self.nx)
        if u_vrs:
            (self.fmu.setFloat64 if self.fmi3 else self.fmu.setReal)(u_vrs, list(map(float, u)))
        if self.fmi3:
            self.fmu.getContinuousStateDerivatives(self.ptr, self.nx)
        else:
            self.fmu.getDerivatives(self.ptr, self.nx)
        return self.buf.copy()

    def directional(self, unknowns, known: int) -> list[float]:
        return self.fmu.getDirectionalDerivative(unknowns, [known], [1.0])

    def close(self) -> None:
        self.instance.close()


def linearize(path: Path, md, states, inputs, parameters: dict, about: dict) -> LinearModel:
    """A, B, f0 of the Model Exchange FMU at the operating point (module docstring)."""
    own = [v.name for v in continuous_states(md)]
    if sorted(states) != sorted(own):
        raise state_list_error(states, own, "continuous states")
    perm = [own.index(s) for s in states]
    variables = {v.name: v for v in md.modelVariables}
    inst = _Instance(path, md, parameters, {u: about[u] for u in inputs})
    try:
        return _jacobians(inst, md, states, inputs, perm, variables, about)
    finally:
        inst.close()


def _jacobians(inst: _Instance, md, states, inputs, perm, variables, about) -> LinearModel:
    x_own = inst.states()
    for k, s in enumerate(states):
        x_own[perm[k]] = about.get(s, x_own[perm[k]])
    u_vrs = [variables[u].valueReference for u in inputs]
    u0 = np.array([about[u] for u in inputs], float)
    f0 = inst.rates(x_own, u_vrs, u0)
    version = f"FMI {md.fmiVersion} Model Exchange"
    if md.modelExchange.providesDirectionalDerivative:
        inst.rates(x_own, u_vrs, u0)      # the operating point is the FMU's current state again
        der_vrs = [d.variable.valueReference for d in md.derivatives]
        knowns = [v.valueReference for v in continuous_states(md)] + u_vrs
        J = np.array([inst.directional(der_vrs, vr) for vr in knowns], float).T
        A, B = J[:, :inst.nx], J[:, inst.nx:]
        method, info = f"{version}, directional derivatives", {}
    else:
        A, B = central_differences(lambda x, u: inst.rates(x, u_vrs, u), x_own, u0, STEP)
        method, info = f"{version}, central differences of the derivatives", {"step": STEP}
    return LinearModel(states, inputs, A[np.ix_(perm, perm)], B[perm], f0[perm], x_own[perm],
                       u0, method, info)
