"""Linear model of a Co-Simulation FMU identified from excitation bursts (fmpy, in process).

For a Co-Simulation FMU nothing but its outputs over communication steps is observable, so the
model is fitted to its motion.  The FMU is initialised with ``parameters`` (an ``about`` value of
a state ``s`` is set through the FMU's start parameter ``s_0`` when it has one -- the convention
of cosim's FMUs -- otherwise it must equal the initial output) and its state saved with
``fmi2GetFMUstate``.  Each of ``bursts`` bursts restores that state and holds the inputs, for
``burst_steps`` communication steps of ``step`` s, at u0 plus a random +-``amplitude`` x u_scale
(u_scale: half the input's declared range, else its nominal, else 1).

Method: least squares  x_{k+1} - x0 = Ad (x_k - x0) + Bd (u_k - u0) + c  over every step of
every burst (columns scaled to unit norm), then the continuous model from the matrix logarithm
of the zero-order-hold block matrix: logm([[Ad, Bd, c], [0, I, 0], [0, 0, 1]]) / step =
[[A, B, f0], [0, 0, 0], [0, 0, 0]] (``scipy.linalg.logm``).  Accuracy: the fit is exact for a
linear FMU up to its integrator; for a nonlinear one the error grows as the square of the
bursts' excursion, amplified by the conditioning of the regression (bursts shorter than the
plant's time constants excite nearly collinear states: condition numbers of 1e6 for the
pendulum), hence the small default amplitude 1e-4.  Measured on the bundled pendulum FMU
against the analytic ``cosim.models.pendulum`` linearisation (tests/test_fmu_reduced_model_fmi.py):
max error of A relative to max |A| 2e-5 at amplitude 1e-3, 2e-7 at 1e-4, 3e-9 at 1e-5; B 1e-10.
An FMU whose outputs carry solver noise (a variable-step integrator) needs a larger amplitude.
Validation: the model, discretised, predicts two fresh bursts five times as long from their
first state; a relative error above 1e-3 is an InputError (the listed states do not describe the
FMU's motion: leaving out a pendulum state gives 1.2-9.5 %, the full state 3e-9; the cart
position, on which no other state depends, may be left out), as is an FMU that
cannot save its state (``canGetAndSetFMUstate``) and a matrix logarithm that is not real (the
step is too long).  ``info`` keeps the one-step residual and the validation error.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from cosim.errors import InputError
from cosim.models.linear_model import LinearModel, default_scales

#: largest relative error of the validation prediction accepted
MAX_VALIDATION_ERROR = 1e-3
#: validation bursts (each VALIDATION_LENGTH x burst_steps long)
VALIDATION_BURSTS, VALIDATION_LENGTH = 2, 5


def identify(path: Path, md, states, inputs, parameters: dict, about: dict, *, step: float = 0.01,
             bursts: int | None = None, burst_steps: int = 10, amplitude: float = 1e-4,
             seed: int = 0) -> LinearModel:
    """A, B, f0 of the Co-Simulation FMU by identification (module docstring)."""
    cs = md.coSimulation
    if cs is None or not cs.canGetAndSetFMUstate:
        raise InputError(f"model = 'fmu': {path.name} is a Co-Simulation FMU that cannot save its "
                         "state (canGetAndSetFMUstate), which the identification of its model needs")
    if not step > 0 or burst_steps < 2 or amplitude <= 0:
        raise InputError("model_parameters.identification: step and amplitude must be > 0, "
                         "burst_steps >= 2")
    variables = {v.name: v for v in md.modelVariables}
    outputs = [n for n, v in variables.items() if v.causality == "output" and v.type == "Real"]
    for s in states:
        if s not in outputs:
            raise InputError(f"model_parameters.states: '{s}' is not a Real output of the FMU "
                             f"(outputs: {', '.join(outputs)})")
    params = dict(parameters)
    for s in states:
        if s in about and f"{s}_0" in variables and variables[f"{s}_0"].causality == "parameter":
            params.setdefault(f"{s}_0", about[s])
    u0 = np.array([about[u] for u in inputs], float)
    lb = [float(variables[u].min) if variables[u].min is not None else -np.inf for u in inputs]
    ub = [float(variables[u].max) if variables[u].max is not None else np.inf for u in inputs]
    scale = default_scales(inputs, {}, {u: variables[u].nominal for u in inputs}, lb, ub)
    nb = bursts if bursts is not None else max(10, 4 * (len(states) + len(inputs)))
    with _Slave(path, md, params, dict(zip(inputs, u0))) as fmu:
        x0 = fmu.get(states)
        for k, s in enumerate(states):
            if s in about and f"{s}_0" not in params and \
                    abs(x0[k] - about[s]) > 1e-9 * max(1.0, abs(about[s])):
                raise InputError(f"model_parameters.about.{s}: a Co-Simulation FMU is identified "
                                 f"about its initial state ({s} = {x0[k]:g}), and it has no start "
                                 f"parameter {s}_0 to set it")
        rng = np.random.default_rng(seed)
        X, U, Y = fmu.bursts(states, inputs, u0, amplitude * scale, nb, burst_steps, step, rng)
        n_val = VALIDATION_LENGTH * burst_steps
        val = fmu.bursts(states, inputs, u0, amplitude * scale, VALIDATION_BURSTS, n_val, step, rng)
    lin = _fit(states, inputs, X, U, Y, x0, u0, step)
    lin.info["validation_error"] = error = _validate(lin, *val, n_val, step)
    if not error <= MAX_VALIDATION_ERROR:
        raise InputError(f"model = 'fmu': the listed states do not describe the FMU's motion "
                         f"(the identified model predicts fresh excitation bursts with a "
                         f"{100 * error:.2g} % error): list every state of the plant")
    return lin


def _validate(lin: LinearModel, X, U, Y, length: int, step: float) -> float:
    """Largest relative error of the model's prediction of bursts of ``length`` steps from
    their first state (X, U, Y as ``_Slave.bursts``)."""
    from cosim.controllers.lqr import zoh_discretize

    Ad, Bd = zoh_discretize(lin.A, lin.B, step)
    c = zoh_discretize(lin.A, lin.f0[:, None], step)[1][:, 0]
    worst = 0.0
    for b in range(X.shape[0] // length):
        rows = slice(b * length, (b + 1) * length)
        z, pred = X[rows][0] - lin.x0, []
        for u in U[rows]:
            z = Ad @ z + Bd @ (u - lin.u0) + c
            pred.append(z)
        true = Y[rows] - lin.x0
        worst = max(worst, np.linalg.norm(np.array(pred) - true) / max(np.linalg.norm(true), 1e-300))
    return float(worst)


def _fit(states, inputs, X, U, Y, x0, u0, step) -> LinearModel:
    """Least squares of the one-step map and its continuous form (module docstring)."""
    from scipy.linalg import logm

    nx, nu = len(states), len(inputs)
    Phi = np.hstack([X - x0, U - u0, np.ones((X.shape[0], 1))])
    norms = np.linalg.norm(Phi, axis=0)
    norms[norms == 0] = 1.0
    theta = np.linalg.lstsq(Phi / norms, Y - x0, rcond=None)[0] / norms[:, None]
    residual = np.linalg.norm(Phi @ theta - (Y - x0)) / max(np.linalg.norm(Y - X), 1e-300)
    Md = np.eye(nx + nu + 1)
    Md[:nx, :] = theta.T
    Lc = logm(Md)
    if np.iscomplexobj(Lc):
        if np.abs(Lc.imag).max() > 1e-8 * max(np.abs(Lc).max(), 1.0):
            raise InputError("model_parameters.identification: the identified one-step map has no "
                             "real matrix logarithm: use a shorter identification step")
        Lc = Lc.real
    Lc = Lc / step
    return LinearModel(states, inputs, Lc[:nx, :nx], Lc[:nx, nx:nx + nu], Lc[:nx, -1], x0, u0,
                       "Co-Simulation identification (least squares, matrix logarithm)",
                       {"step": step, "samples": X.shape[0], "residual": float(residual)})


class _Slave:
    """An initialised fmpy FMU2Slave with its state saved (a context manager)."""

    def __init__(self, path: Path, md, parameters: dict, inputs: dict):
        self.path, self.md = path, md
        self.params, self.inputs = parameters, inputs
        self.vr = {v.name: v.valueReference for v in md.modelVariables}

    def __enter__(self):
        from fmpy import extract
        from fmpy.fmi2 import FMU2Slave

        from cosim.models.fmu_me_linearization import set_values

        md = self.md
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(self.path)),
                             modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName="identify")
        self.fmu.instantiate()
        variables = {v.name: v for v in md.modelVariables}
        try:
            self.fmu.setupExperiment(startTime=0.0)
            set_values(self.fmu, variables, self.params)
            set_values(self.fmu, variables, self.inputs)
            self.fmu.enterInitializationMode()
            self.fmu.exitInitializationMode()
            self.saved = self.fmu.getFMUstate()
        except Exception as exc:  # fmpy raises for any fmi2Error status
            self.fmu.freeInstance()
            raise InputError(f"model = 'fmu': {self.path.name} failed to initialise with the "
                             f"model's parameters: {str(exc).splitlines()[0]}") from None
        return self

    def __exit__(self, *exc):
        self.fmu.freeFMUstate(self.saved)
        self.fmu.terminate()
        self.fmu.freeInstance()

    def get(self, names) -> np.ndarray:
        return np.array(self.fmu.getReal([self.vr[n] for n in names]), float)

    def bursts(self, states, inputs, u0, amp, n, steps, h, rng):
        """(X, U, Y): states, inputs and next states of every step of ``n`` bursts."""
        X, U, Y = [], [], []
        u_vrs = [self.vr[u] for u in inputs]
        for _ in range(n):
            self.fmu.setFMUstate(self.saved)
            x = self.get(states)
            for k in range(steps):
                u = u0 + amp * rng.choice([-1.0, 1.0], size=len(inputs))
                self.fmu.setReal(u_vrs, list(map(float, u)))
                self.fmu.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
                x_next = self.get(states)
                X.append(x)
                U.append(u)
                Y.append(x_next)
                x = x_next
        return np.array(X), np.array(U), np.array(Y)
