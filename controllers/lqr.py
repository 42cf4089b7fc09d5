"""Linear-quadratic regulator about a reference point of any reduced model.

``lqr_gain`` linearises ``model.f`` at (x_ref, u_ref, w_ref) with CasADi jacobians and solves the
continuous (``control.lqr``) or, given a sample time, the zero-order-hold discrete
(``control.dlqr``) problem.  ``LQRController`` applies u = sat(u_ref - K (x - x_ref)), or with
``disturbance_observer = true`` the offset-free law u = sat(u_s - K (x_hat - x_s)) of
``cosim.controllers.disturbance_observer`` (Pannocchia & Rawlings 2003, AIChE J. 49(2);
Maeder, Borrelli & Morari 2009, Automatica 45(10)).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from cosim.controllers.disturbance_observer import ObserverSettings, observer_for
from cosim.controllers.linear_design import linearization, zoh_discretize  # noqa: F401  (re-exported)
from cosim.controllers.model_keys import ModelKeys
from cosim.core.component import PythonComponent
from cosim.core.errors import InputError
from cosim.core.registry import UnknownNameError
from cosim.core.settings import setting
from cosim.models import reduced_model
from cosim.models.arrays import vector, weight_matrix
from cosim.models.reduced import ReducedModel


def lqr(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray,
        dt: float | None = None, sampled=None) -> tuple[np.ndarray, np.ndarray]:
    """The one LQR routine of the project: gain K (nu x nx) and Riccati solution S (nx x nx).

    A (nx x nx), B (nx x nu): xdot = A x + B u; Q (nx x nx) >= 0, R (nu x nu) > 0 (full
    matrices).  dt None: continuous problem (the integral of x'Qx + u'Ru); dt > 0 (s): discrete
    problem of the zero-order-hold discretisation (the sum), or of ``sampled`` = (Ad, Bd), the
    plant's own discrete map over dt where the model has one.  Solved by scipy's Riccati solvers
    and K = R^-1 B'S (discrete: (B'SB + R)^-1 B'SA), what python-control's ``lqr`` / ``dlqr``
    compute without slycot (importing python-control costs about a second: it imports
    matplotlib).  ValueError for an unstabilisable pair or a bad dt.
    """
    from scipy.linalg import solve_continuous_are, solve_discrete_are

    try:
        if dt is None:
            S = solve_continuous_are(A, B, Q, R)
            K = np.linalg.solve(R, B.T @ S)
        else:
            if not dt > 0:
                raise ValueError(f"LQR: sample time must be > 0, got {dt}")
            Ad, Bd = zoh_discretize(A, B, float(dt)) if sampled is None else sampled
            S = solve_discrete_are(Ad, Bd, Q, R)
            K = np.linalg.solve(Bd.T @ S @ Bd + R, Bd.T @ S @ Ad)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ValueError(f"LQR failed: {exc}") from exc
    return np.asarray(K, float).reshape(B.shape[1], A.shape[0]), np.asarray(S, float)


def _weight(v, n: int, label: str, model_name: str) -> np.ndarray:
    """(n, n) weight from a diagonal (n values) or a full matrix (n x n)."""
    a = np.asarray(v, float)
    if a.ndim <= 1 and a.size != n:
        raise ValueError(f"LQR: {label} needs {n} values for model '{model_name}', got {a.size}")
    return weight_matrix(a, n, f"LQR: {label}")


def lqr_design(model, q, r, x_ref=None, u_ref=None, w_ref=None,
               dt=None) -> tuple[np.ndarray, np.ndarray]:
    """Gain K (nu x nx) and Riccati solution S (nx x nx) of the LQR minimising the integral (or
    sum, when dt is given) of dx' Q dx + du' R du about (x_ref, u_ref, w_ref) of ``model``
    linearised there (the cost-to-go of the linear loop from dx is dx' S dx).

    q, r: diagonals of Q (nx values) and R (nu values), or full matrices (nx x nx, nu x nu).
    dt: None -> continuous LQR; a sample time in s -> discrete LQR of the ZOH discretisation, or
    of the plant's own map over dt where the model has one (``LinearModel.sampled``: a wrapped
    MuJoCo FMU's steps, ``cosim.models.mujoco_linearization``).
    ValueError for wrong lengths, negative weights or an unstabilisable pair.
    """
    x_ref = np.zeros(model.nx) if x_ref is None else np.asarray(x_ref, float).reshape(-1)
    u_ref = np.zeros(model.nu) if u_ref is None else np.asarray(u_ref, float).reshape(-1)
    for label, vec, n in (("x_ref", x_ref, model.nx), ("u_ref", u_ref, model.nu)):
        if vec.size != n:
            raise ValueError(f"LQR: {label} needs {n} values for model '{model.name}', got {vec.size}")
    Q = _weight(q, model.nx, "q", model.name)
    R = _weight(r, model.nu, "r", model.name)
    if np.min(np.linalg.eigvalsh(0.5 * (Q + Q.T))) < -1e-12 or \
            np.min(np.linalg.eigvalsh(0.5 * (R + R.T))) <= 0:
        raise ValueError("LQR: q must be >= 0 and r > 0")
    A, B = linearization(model, x_ref, u_ref, w_ref)
    own = getattr(model.params, "sampled", None)
    sampled = own(float(dt)) if dt is not None and dt > 0 and callable(own) else None
    try:
        return lqr(A, B, Q, R, dt, sampled)
    except ValueError as exc:
        raise ValueError(f"LQR for model '{model.name}' failed: {exc}") from exc


def lqr_gain(model, q, r, x_ref=None, u_ref=None, w_ref=None, dt=None) -> np.ndarray:
    """The gain K (nu x nx) of ``lqr_design`` (same arguments)."""
    return lqr_design(model, q, r, x_ref, u_ref, w_ref, dt)[0]


@dataclass
class _LQRCore(ModelKeys):
    """The LQR's own settings (``LQRSettings`` adds the observer's after them)."""

    q: list[float] | None = setting(None, doc="diagonal of Q, nx values (required)")
    r: list[float] | None = setting(None, doc="diagonal of R, nu values (required)")
    x_ref: list[float] | None = setting(None, doc="state set point, nx values (default zeros)")
    u_ref: list[float] | None = setting(None, doc="control at the set point, nu values (default zeros)")
    u_min: list[float] | None = setting(None, doc="command lower bounds (default the model's u_lb)")
    u_max: list[float] | None = setting(None, doc="command upper bounds (default the model's u_ub)")
    w_ref: list[float] | None = setting(None, doc="disturbances at the linearisation point (default zeros)")
    discrete: bool = setting(False, doc="design the discrete LQR of the ZOH discretisation")
    dt: float | None = setting(None, unit="s", doc="sample time of the discrete design (default: the step size)")


@dataclass
class LQRSettings(ObserverSettings, _LQRCore):
    """Settings of ``LQRController`` (the scenario's ``components.<name>.parameters``)."""


class LQRController(PythonComponent):
    """u = clip(u_ref - K (x - x_ref), u_min, u_max) for the reduced model named ``model``.

    Inputs: the model's state names (the ``measured_states`` with an observer); outputs: its
    control names.  ``discrete = true`` designs the discrete LQR for the sample time ``dt`` (s)
    or, if ``dt`` is not given, for the step h the master uses for this component (redesigned if
    h changes).  Attribute ``K`` (nu x nx).  ``disturbance_observer = true`` adds the observer
    (``observer``; discretised for the step h) and the outputs ``d_hat[j]`` (the
    estimate of the disturbance on the rate of ``disturbance_states[j]``, state unit/s) and
    ``x_hat[i]`` for each unmeasured state i.  Settings: ``LQRSettings``.
    """

    Settings = LQRSettings

    def __init__(self, name: str, **parameters: Any):
        super().__init__(name, **parameters)
        self.model = load_model(self.p("model"), self.p("model_parameters"),
                                f"component '{name}' (LQRController)")
        m = self.model
        where = f"component '{name}' (LQRController)"
        if self.p("q") is None or self.p("r") is None:
            raise ValueError(f"{where}: parameters q and r are required")
        self.x_ref = vector(self.p("x_ref"), m.nx, f"{where}: x_ref", 0.0)
        self.u_ref = vector(self.p("u_ref"), m.nu, f"{where}: u_ref", 0.0)
        self.w_ref = vector(self.p("w_ref"), m.nw, f"{where}: w_ref", 0.0)
        self.u_min = vector(self.p("u_min"), m.nu, f"{where}: u_min", m.u_lb)
        self.u_max = vector(self.p("u_max"), m.nu, f"{where}: u_max", m.u_ub)
        if np.any(self.u_min > self.u_max):
            raise ValueError(f"{where}: u_min > u_max")
        self.inputs = {s: float(v) for s, v in zip(m.state_names, self.x_ref)}
        self.outputs = {c: float(v) for c, v in zip(m.control_names, self.u_ref)}
        self.units = dict(m.units)  # states in, controls out: the model's units
        self.K: np.ndarray | None = None
        self._K_dt: float | None = None
        self.observer = None
        if self.p("disturbance_observer"):
            self._add_observer(where)
        #: every output is a Python float (``float(...)`` above): recorded as float columns
        self.float_outputs = frozenset(self.outputs)

    def _add_observer(self, where: str) -> None:
        """The observer, its inputs (measured states only) and outputs (d_hat, x_hat)."""
        m = self.model
        Q = _weight(self.p("q"), m.nx, "q", m.name)
        R = _weight(self.p("r"), m.nu, "r", m.name)
        self.observer = observer_for(m, self.p, Q, R, self.x_ref, self.u_ref, self.w_ref,
                                     f"{where}: disturbance observer")
        meas = self.observer.design.measured_states
        self.inputs = {s: v for s, v in self.inputs.items() if s in meas}
        self.outputs.update(self.observer.outputs())
        self.units.update(self.observer.output_units(m.units))
        self._u_prev = self.u_ref.copy()
        self._observing = False

    def _design(self, dt: float | None) -> None:
        self.K = lqr_gain(self.model, self.p("q"), self.p("r"), self.x_ref, self.u_ref,
                          self.w_ref, dt=dt)
        self._K_dt = dt

    def setup(self, t0: float) -> None:
        if not self.p("discrete"):
            self._design(None)
        elif self.p("dt") is not None:
            self._design(float(self.p("dt")))
        # else: designed on the first step, when the step size is known

    def _command(self) -> None:
        if self.observer is not None:
            return self._observed_command()
        x = np.array([self.inputs[s] for s in self.model.state_names], float)
        u = self.u_ref - self.K @ (x - self.x_ref)
        u = np.clip(u, self.u_min, self.u_max)
        self.outputs = {c: float(v) for c, v in zip(self.model.control_names, u)}

    def _observed_command(self) -> None:
        """u = sat(u_ref + du_s - K (dx_hat - dx_s)) from the observer's present estimate."""
        obs = self.observer
        dx_s, du_s = obs.target()
        u = np.clip(self.u_ref + du_s - self.K @ (obs.x_hat - dx_s), self.u_min, self.u_max)
        self._u_prev = u
        self.outputs = {c: float(v) for c, v in zip(self.model.control_names, u)}
        self.outputs.update(obs.outputs())

    def _observe(self, h: float | None) -> None:
        """Feed the observer the present measurement (the first one starts it, d_hat = 0)."""
        obs, m = self.observer, self.model
        ref = dict(zip(m.state_names, self.x_ref))
        y = np.array([self.inputs[s] - ref[s] for s in obs.design.measured_states], float)
        if h is None or not self._observing:
            obs.reset(y)
            self._observing = h is not None
            return
        if obs.dt is None or not np.isclose(obs.dt, h, rtol=1e-9, atol=0.0):
            obs.discretize(h)           # the observer predicts over the sample actually taken
        obs.update(y, self._u_prev - self.u_ref)

    def init_outputs(self, t0: float) -> None:
        if self.K is not None:
            if self.observer is not None:
                self._observe(None)
            self._command()

    def step(self, t: float, h: float) -> None:
        if self.p("discrete") and self.p("dt") is None and (
            self._K_dt is None or not np.isclose(self._K_dt, h, rtol=1e-9, atol=0.0)
        ):
            self._design(h)
        if self.observer is not None:
            self._observe(h)
        self._command()

    def metrics(self) -> dict[str, Any]:
        return {"K": self.K.ravel().tolist()} if self.K is not None else {}


def load_model(model, model_parameters, where: str):
    """The ReducedModel named ``model`` (``cosim.models.reduced_model``: a registered name such
    as ``"fmu"``, the plant FMU linearised by ``cosim.models.fmu_reduced``, or a user's
    ``"path/to/file.py:function"``) built with ``model_parameters``, or ``model`` itself when it
    is one (from Python).  An unknown name is the registry's UnknownNameError; bad parameters a
    ValueError (an InputError from the model's builder stays one) naming ``where``."""
    if isinstance(model, ReducedModel):
        return model
    try:
        return reduced_model(model, **dict(model_parameters or {}))
    except UnknownNameError:
        raise
    except InputError as exc:   # already one clear line (model = "fmu", "file.py:function")
        raise InputError(f"{where}: {exc}") from None
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{where}: bad model_parameters for model '{model}': {exc}") from exc
