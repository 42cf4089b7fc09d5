"""Linear model of a Co-Simulation FMU identified from excitation bursts (fmpy, in process).

For a Co-Simulation FMU nothing but its outputs over communication steps is observable, so the
model is fitted to its motion.  The FMU is initialised with ``parameters`` (an ``about`` value of
a state ``s`` is set through the FMU's start parameter ``s_0`` when it has one -- the convention
of cosim's FMUs -- otherwise it must equal the initial output) and its state saved with
``fmi2GetFMUstate``.  Each of ``bursts`` bursts restores that state and holds the inputs, for
``burst_steps`` communication steps of ``step`` s, at u0 plus a random +-``amplitude`` x u_scale
(u_scale: half the input's declared range, else its nominal, else 1).

Method: least squares  dx_{k+1} = Ad dx_k + Bd du_k  over every step of every burst, with dx,
du the deviations from the free motion (a burst at u0, no excitation) at the same step (columns
scaled to unit norm), then the continuous model from the matrix logarithm of the zero-order-hold
block matrix: logm([[Ad, Bd, c], [0, I, 0], [0, 0, 1]]) / step = [[A, B, f0], [0, 0, 0], [0, 0,
0]] (``scipy.linalg.logm``; c = the free motion's first step).  The operating point must be an
equilibrium: short bursts excite nearly collinear states, and the regression cannot separate a
drifting trajectory's changing Jacobian.  Measured on the pendulum started off upright by 1e-6,
1e-5, 1e-4 rad: free motion 8.6e-6, 8.6e-5, 8.6e-4 x the states' scales over a burst, error of A
6e-6, 5e-4, 5 %; a free motion above 1e-4 x the scales is an InputError.  Accuracy: the fit is exact for a
linear FMU up to its integrator; for a nonlinear one the error grows as the square of the
bursts' excursion, amplified by the conditioning of the regression (bursts shorter than the
plant's time constants excite nearly collinear states: condition numbers of 1e6 for the
pendulum), hence the small default amplitude 1e-4.  Measured on the bundled pendulum FMU
against the analytic ``cosim.models.pendulum`` linearisation (tests/models/test_fmu_reduced_model_fmi.py):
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

from cosim.core.errors import InputError
from cosim.models.fmu_me_linearization import set_values
from cosim.models.linear_model import LinearModel, default_scales

#: largest free motion from the operating point over a burst, in units of the states' scales
MAX_DRIFT = 1e-4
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
    params = _start_parameters(states, variables, parameters, about)
    u0 = np.array([about[u] for u in inputs], float)
    lb = [float(variables[u].min) if variables[u].min is not None else -np.inf for u in inputs]
    ub = [float(variables[u].max) if variables[u].max is not None else np.inf for u in inputs]
    amp = amplitude * default_scales(inputs, {}, {u: variables[u].nominal for u in inputs}, lb, ub)
    nb = bursts if bursts is not None else max(10, 4 * (len(states) + len(inputs)))
    n_val = VALIDATION_LENGTH * burst_steps
    with _Slave(path, md, params, dict(zip(inputs, u0))) as fmu:
        x0 = fmu.get(states)
        _check_about(states, about, params, x0)
        rng = np.random.default_rng(seed)
        free = fmu.bursts(states, inputs, u0, 0.0 * amp, 1, n_val, step, rng)
        _check_equilibrium(states, variables, free[2][:burst_steps] - x0, burst_steps)
        fit = fmu.bursts(states, inputs, u0, amp, nb, burst_steps, step, rng)
        val = fmu.bursts(states, inputs, u0, amp, VALIDATION_BURSTS, n_val, step, rng)
    lin = _fit(states, inputs, _deviations(fit, free, burst_steps), free[2][0] - x0, x0, u0, step)
    lin.info["validation_error"] = error = _validate(lin, _deviations(val, free, n_val), n_val,
                                                     step)
    if not error <= MAX_VALIDATION_ERROR:
        raise InputError(f"model = 'fmu': the listed states do not describe the FMU's motion "
                         f"(the identified model predicts fresh excitation bursts with a "
                         f"{100 * error:.2g} % error): list every state of the plant")
    return lin


def _start_parameters(states, variables, parameters: dict, about: dict) -> dict:
    """``parameters`` with the start parameter ``s_0`` set for each state ``s`` in ``about``
    that has one; InputError for a state that is not a Real output."""
    outputs = [n for n, v in variables.items() if v.causality == "output" and v.type == "Real"]
    params = dict(parameters)
    for s in states:
        if s not in outputs:
            raise InputError(f"model_parameters.states: '{s}' is not a Real output of the FMU "
                             f"(outputs: {', '.join(outputs)})")
        if s in about and f"{s}_0" in variables and variables[f"{s}_0"].causality == "parameter":
            params.setdefault(f"{s}_0", about[s])
    return params


def _check_about(states, about: dict, params: dict, x0: np.ndarray) -> None:
    """InputError for an ``about`` state the FMU could not be started from."""
    for k, s in enumerate(states):
        if s in about and f"{s}_0" not in params and \
                abs(x0[k] - about[s]) > 1e-9 * max(1.0, abs(about[s])):
            raise InputError(f"model_parameters.about.{s}: a Co-Simulation FMU is identified "
                             f"about its initial state ({s} = {x0[k]:g}), and it has no start "
                             f"parameter {s}_0 to set it")


def _check_equilibrium(states, variables, drift: np.ndarray, steps: int) -> None:
    """InputError when the free motion from the operating point (``drift``, steps x nx) leaves
    it by more than ``MAX_DRIFT`` x the states' typical magnitudes (module docstring)."""
    units = {s: variables[s].unit for s in states}
    nominal = {s: variables[s].nominal for s in states}
    scale = default_scales(states, units, {k: v for k, v in nominal.items() if v is not None})
    worst = float(np.max(np.abs(drift) / scale))
    if worst > MAX_DRIFT:
        raise InputError(f"model_parameters.about: the operating point is not an equilibrium of "
                         f"the FMU (with the inputs at about it moves {worst:.2g} x the states' "
                         f"scale in {steps} steps); a Co-Simulation FMU is identified about an "
                         "equilibrium: set about (states and inputs) to one, or use a Model "
                         "Exchange or wrapped MuJoCo FMU")


def _deviations(bursts, free, length: int):
    """(dX, dU, dY): states, inputs and next states of ``bursts`` (X, U, Y of bursts of
    ``length`` steps, ``_Slave.bursts``) less the free motion ``free`` at the same step."""
    X, U, Y = bursts
    Xf, Uf, Yf = (a[:length] for a in free)
    n = X.shape[0] // length
    return X - np.tile(Xf, (n, 1)), U - np.tile(Uf, (n, 1)), Y - np.tile(Yf, (n, 1))


def _validate(lin: LinearModel, deviations, length: int, step: float) -> float:
    """Largest relative error of the model's prediction of the deviations of bursts of
    ``length`` steps from the free motion (``_deviations``), from their first state."""
    from cosim.controllers.lqr import zoh_discretize  # lazy: pulls scipy

    dX, dU, dY = deviations
    Ad, Bd = zoh_discretize(lin.A, lin.B, step)
    worst = 0.0
    for b in range(dX.shape[0] // length):
        rows = slice(b * length, (b + 1) * length)
        z, pred = dX[rows][0], []
        for du in dU[rows]:
            z = Ad @ z + Bd @ du
            pred.append(z)
        true = dY[rows]
        worst = max(worst, np.linalg.norm(np.array(pred) - true) / max(np.linalg.norm(true), 1e-300))
    return float(worst)


def _fit(states, inputs, deviations, c, x0, u0, step) -> LinearModel:
    """Least squares of the one-step map of the deviations, and with the free step ``c`` (one
    step from x0 at u0) its continuous form (module docstring)."""
    from scipy.linalg import logm

    nx, nu = len(states), len(inputs)
    dX, dU, dY = deviations
    Phi = np.hstack([dX, dU])
    norms = np.linalg.norm(Phi, axis=0)
    norms[norms == 0] = 1.0
    theta = np.linalg.lstsq(Phi / norms, dY, rcond=None)[0] / norms[:, None]
    residual = np.linalg.norm(Phi @ theta - dY) / max(np.linalg.norm(dY - dX), 1e-300)
    Md = np.eye(nx + nu + 1)
    Md[:nx, :nx + nu] = theta.T
    Md[:nx, -1] = c
    Lc = logm(Md)
    if np.iscomplexobj(Lc):
        if np.abs(Lc.imag).max() > 1e-8 * max(np.abs(Lc).max(), 1.0):
            raise InputError("model_parameters.identification: the identified one-step map has no "
                             "real matrix logarithm: use a shorter identification step")
        Lc = Lc.real
    Lc = Lc / step
    return LinearModel(states, inputs, Lc[:nx, :nx], Lc[:nx, nx:nx + nu], Lc[:nx, -1], x0, u0,
                       "Co-Simulation identification (least squares, matrix logarithm)",
                       {"step": step, "samples": dX.shape[0], "residual": float(residual)})


class _Slave:
    """An initialised Co-Simulation instance (``cosim.fmi.pool.open_instance``) with its state
    saved (a context manager)."""

    def __init__(self, path: Path, md, parameters: dict, inputs: dict):
        self.path, self.md = path, md
        self.params, self.inputs = parameters, inputs
        self.vr = {v.name: v.valueReference for v in md.modelVariables}

    def __enter__(self):
        from cosim.fmi.pool import open_instance  # lazy: pulls fmpy

        self.instance = open_instance(self.path, self.md, "cs", "identify", None)
        self.fmu = self.instance.fmu
        variables = {v.name: v for v in self.md.modelVariables}
        try:
            self.fmu.setupExperiment(startTime=0.0)
            set_values(self.fmu, variables, self.params)
            set_values(self.fmu, variables, self.inputs)
            self.fmu.enterInitializationMode()
            self.fmu.exitInitializationMode()
            self.saved = self.fmu.getFMUstate()
        except Exception as exc:  # fmpy raises for any fmi2Error status
            self.instance.close()
            raise InputError(f"model = 'fmu': {self.path.name} failed to initialise with the "
                             f"model's parameters: {str(exc).splitlines()[0]}") from None
        return self

    def __exit__(self, *exc):
        self.fmu.freeFMUstate(self.saved)
        self.instance.close()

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
