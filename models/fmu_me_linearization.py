"""Linear model of an FMI 2.0 Model Exchange FMU from its own derivatives (fmpy, in process).

The FMU is instantiated, given ``parameters`` and the inputs' operating values, initialised
(event iteration included) and put in continuous-time mode; its initial continuous states are
the default operating point, overridden by ``about``.  The states are set with
``fmi2SetContinuousStates`` and the inputs with ``fmi2SetReal``; f0 is ``fmi2GetDerivatives``.

Method: when the FMU declares ``providesDirectionalDerivative``, each column of A and B is one
``fmi2GetDirectionalDerivative`` call (unknowns: the derivatives, known: one state or input with
seed 1) -- exact to the FMU's own arithmetic; otherwise central differences of
``fmi2GetDerivatives`` with step 1e-6 x max(1, |value|) (``linear_model.central_differences``;
about 1e-9 relative for smooth dynamics).  tests/test_fmu_reduced_model_fmi.py measures both
against the analytic Jacobian of a damped pendulum (directional: 1e-12, differences: 1e-7
relative).

States: the listed ``states`` must be the FMU's continuous states (the variables its derivatives
are declared of), each once, in any order: else an InputError listing them.
"""
from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np

from cosim.errors import InputError
from cosim.models.fmu_reduced import state_list_error
from cosim.models.linear_model import LinearModel, central_differences

#: relative central-difference step
STEP = 1e-6


def continuous_states(md) -> list:
    """The FMU's continuous-state variables, in the FMU's order (``md.derivatives``)."""
    return [d.variable.derivative for d in md.derivatives]


def set_values(fmu, variables: dict, values: dict) -> None:
    """Set {name: value} on the FMU by type (Real, Integer, Boolean, String)."""
    for name, value in values.items():
        v = variables[name]
        vr = [v.valueReference]
        if v.type == "Real":
            fmu.setReal(vr, [float(value)])
        elif v.type in ("Integer", "Enumeration"):
            fmu.setInteger(vr, [int(value)])
        elif v.type == "Boolean":
            fmu.setBoolean(vr, [bool(value)])
        else:
            fmu.setString(vr, [str(value)])


def _initialised(path: Path, md, parameters: dict, inputs: dict):
    """An fmpy FMU2Model of the FMU, initialised with ``parameters`` and ``inputs``, in
    continuous-time mode."""
    from fmpy import extract
    from fmpy.fmi2 import FMU2Model

    fmu = FMU2Model(guid=md.guid, unzipDirectory=extract(str(path)),
                    modelIdentifier=md.modelExchange.modelIdentifier, instanceName="linearize")
    fmu.instantiate()
    variables = {v.name: v for v in md.modelVariables}
    try:
        fmu.setupExperiment(startTime=0.0)
        set_values(fmu, variables, parameters)
        set_values(fmu, variables, inputs)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        for _ in range(100):
            if not fmu.newDiscreteStates()[0]:
                break
        fmu.enterContinuousTimeMode()
    except Exception as exc:  # fmpy raises for any fmi2Error status
        fmu.freeInstance()
        raise InputError(f"model = 'fmu': {path.name} failed to initialise with the model's "
                         f"parameters: {str(exc).splitlines()[0] if str(exc) else exc!r}") from None
    return fmu


def linearize(path: Path, md, states, inputs, parameters: dict, about: dict) -> LinearModel:
    """A, B, f0 of the Model Exchange FMU at the operating point (module docstring)."""
    own = [v.name for v in continuous_states(md)]
    if sorted(states) != sorted(own):
        raise state_list_error(states, own, "continuous states")
    perm = [own.index(s) for s in states]
    variables = {v.name: v for v in md.modelVariables}
    fmu = _initialised(path, md, parameters, {u: about[u] for u in inputs})
    try:
        return _jacobians(fmu, md, states, inputs, perm, variables, about)
    finally:
        fmu.terminate()
        fmu.freeInstance()


def _jacobians(fmu, md, states, inputs, perm, variables, about) -> LinearModel:
    nx = len(perm)
    buf = np.zeros(nx)
    ptr = buf.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
    fmu.getContinuousStates(ptr, nx)
    x_own = buf.copy()
    for k, s in enumerate(states):
        x_own[perm[k]] = about.get(s, x_own[perm[k]])
    u_vrs = [variables[u].valueReference for u in inputs]
    u0 = np.array([about[u] for u in inputs], float)

    def rates(x, u):          # both in the FMU's state order
        buf[:] = x
        fmu.setContinuousStates(ptr, nx)
        if u_vrs:
            fmu.setReal(u_vrs, list(map(float, u)))
        fmu.getDerivatives(ptr, nx)
        return buf.copy()

    f0 = rates(x_own, u0)
    if md.modelExchange.providesDirectionalDerivative:
        rates(x_own, u0)      # the operating point is the FMU's current state again
        der_vrs = [d.variable.valueReference for d in md.derivatives]
        knowns = [v.valueReference for v in continuous_states(md)] + u_vrs
        cols = [fmu.getDirectionalDerivative(der_vrs, [vr], [1.0]) for vr in knowns]
        J = np.array(cols, float).T.reshape(nx, len(knowns))
        A, B = J[:, :nx], J[:, nx:]
        method = "FMI 2 Model Exchange, fmi2GetDirectionalDerivative"
    else:
        A, B = central_differences(rates, x_own, u0, STEP)
        method = "FMI 2 Model Exchange, central differences of fmi2GetDerivatives"
    return LinearModel(states, inputs, A[np.ix_(perm, perm)], B[perm], f0[perm], x_own[perm],
                       u0, method, {} if "Directional" in method else {"step": STEP})
