"""Linear-quadratic regulator about a reference point of any reduced model.

``lqr_gain`` linearises ``model.f`` at (x_ref, u_ref, w_ref) with CasADi jacobians and solves the
continuous (``control.lqr``) or, given a sample time, the zero-order-hold discrete
(``control.dlqr``) problem.  ``LQRController`` applies u = sat(u_ref - K (x - x_ref)).
"""
from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from cosim.component import PythonComponent


def linearization(model, x_ref, u_ref, w_ref=None) -> tuple[np.ndarray, np.ndarray]:
    """A = df/dx (nx x nx), B = df/du (nx x nu) of ``model.f`` at the reference."""
    x = ca.SX.sym("x", model.nx)
    u = ca.SX.sym("u", model.nu)
    w = ca.SX.sym("w", model.nw)
    f = model.f(x, u, w)
    jac = ca.Function("lqr_jacobians", [x, u, w], [ca.jacobian(f, x), ca.jacobian(f, u)])
    w_ref = np.zeros(model.nw) if w_ref is None else np.asarray(w_ref, float).reshape(-1)
    A, B = jac(np.asarray(x_ref, float).reshape(-1), np.asarray(u_ref, float).reshape(-1), w_ref)
    return np.array(A), np.array(B)


def zoh_discretize(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation (Ad, Bd) of xdot = A x + B u for the sample time dt (s)."""
    from scipy.linalg import expm

    nx, nu = B.shape
    M = np.zeros((nx + nu, nx + nu))
    M[:nx, :nx] = A
    M[:nx, nx:] = B
    E = expm(M * dt)
    return E[:nx, :nx], E[:nx, nx:]


def lqr_riccati(model, Q, R, x_ref, u_ref, w_ref=None) -> tuple[np.ndarray, np.ndarray]:
    """Continuous LQR of ``model`` linearised at (x_ref, u_ref, w_ref) with full weights
    Q (nx, nx), R (nu, nu): gain K (nu, nx) and the CARE solution S (nx, nx) (the cost-to-go
    of the linear closed loop, used as an NMPC terminal weight).  ValueError if it fails."""
    import control

    A, B = linearization(model, x_ref, u_ref, w_ref)
    try:
        K, S, _ = control.lqr(A, B, Q, R)
    except Exception as exc:  # python-control raises ControlArgument / LinAlgError / ValueError
        raise ValueError(f"LQR of model '{model.name}' failed ({exc})") from exc
    return np.asarray(K, float).reshape(model.nu, model.nx), np.asarray(S, float)


def lqr_gain(model, q, r, x_ref=None, u_ref=None, w_ref=None, dt=None) -> np.ndarray:
    """State-feedback gain K (nu x nx) minimising the integral (or sum, when dt is given) of
    dx' Q dx + du' R du with Q = diag(q), R = diag(r), about (x_ref, u_ref, w_ref).

    dt: None -> continuous LQR; a sample time in s -> discrete LQR of the ZOH discretisation.
    ValueError for wrong lengths or an unstabilisable pair.
    """
    import control

    x_ref = np.zeros(model.nx) if x_ref is None else np.asarray(x_ref, float).reshape(-1)
    u_ref = np.zeros(model.nu) if u_ref is None else np.asarray(u_ref, float).reshape(-1)
    q = np.asarray(q, float).reshape(-1)
    r = np.asarray(r, float).reshape(-1)
    for label, vec, n in (("q", q, model.nx), ("r", r, model.nu), ("x_ref", x_ref, model.nx),
                          ("u_ref", u_ref, model.nu)):
        if vec.size != n:
            raise ValueError(f"LQR: {label} needs {n} values for model '{model.name}', got {vec.size}")
    if np.any(q < 0) or np.any(r <= 0):
        raise ValueError("LQR: q must be >= 0 and r > 0")
    A, B = linearization(model, x_ref, u_ref, w_ref)
    Q, R = np.diag(q), np.diag(r)
    try:
        if dt is None:
            K, _, _ = control.lqr(A, B, Q, R)
        else:
            if not dt > 0:
                raise ValueError(f"LQR: sample time must be > 0, got {dt}")
            Ad, Bd = zoh_discretize(A, B, float(dt))
            K, _, _ = control.dlqr(Ad, Bd, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ValueError(f"LQR for model '{model.name}' failed: {exc}") from exc
    return np.asarray(K, float).reshape(model.nu, model.nx)


class LQRController(PythonComponent):
    """u = clip(u_ref - K (x - x_ref), u_min, u_max) for the reduced model named ``model``.

    Inputs: the model's state names; outputs: its control names.  ``discrete = true`` designs
    the discrete LQR for the sample time ``dt`` (s) or, if ``dt`` is not given, for the step h
    the master uses for this component (redesigned if h changes).  Attribute ``K`` (nu x nx).
    """

    PARAMETERS: dict[str, Any] = {
        "model": "pendulum",
        "model_parameters": {},
        "q": None,            # diagonal of Q, nx values (required)
        "r": None,            # diagonal of R, nu values (required)
        "x_ref": None,        # default zeros
        "u_ref": None,        # default zeros
        "u_min": None,        # default the model's u_lb
        "u_max": None,        # default the model's u_ub
        "w_ref": None,        # disturbances at the linearisation point, default zeros
        "discrete": False,
        "dt": None,           # sample time for discrete = true, s (default: the step size)
    }

    def __init__(self, name: str, **parameters: Any):
        super().__init__(name, **parameters)
        from cosim.models import reduced_model

        try:
            self.model = reduced_model(self.p("model"), **(self.p("model_parameters") or {}))
        except (TypeError, ValueError) as exc:
            if "unknown model" in str(exc):
                raise
            raise ValueError(f"component '{name}' (LQRController): bad model_parameters for "
                             f"model '{self.p('model')}': {exc}") from exc
        m = self.model
        if self.p("q") is None or self.p("r") is None:
            raise ValueError(f"component '{name}' (LQRController): parameters q and r are required")
        self.x_ref = _vector(self.p("x_ref"), m.nx, 0.0, "x_ref", name)
        self.u_ref = _vector(self.p("u_ref"), m.nu, 0.0, "u_ref", name)
        self.w_ref = _vector(self.p("w_ref"), m.nw, 0.0, "w_ref", name)
        self.u_min = _vector(self.p("u_min"), m.nu, m.u_lb, "u_min", name)
        self.u_max = _vector(self.p("u_max"), m.nu, m.u_ub, "u_max", name)
        if np.any(self.u_min > self.u_max):
            raise ValueError(f"component '{name}' (LQRController): u_min > u_max")
        self.inputs = {s: float(v) for s, v in zip(m.state_names, self.x_ref)}
        self.outputs = {c: float(v) for c, v in zip(m.control_names, self.u_ref)}
        self.K: np.ndarray | None = None
        self._K_dt: float | None = None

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
        x = np.array([self.inputs[s] for s in self.model.state_names], float)
        u = self.u_ref - self.K @ (x - self.x_ref)
        u = np.clip(u, self.u_min, self.u_max)
        self.outputs = {c: float(v) for c, v in zip(self.model.control_names, u)}

    def init_outputs(self, t0: float) -> None:
        if self.K is not None:
            self._command()

    def step(self, t: float, h: float) -> None:
        if self.p("discrete") and self.p("dt") is None and (
            self._K_dt is None or not np.isclose(self._K_dt, h, rtol=1e-9, atol=0.0)
        ):
            self._design(h)
        self._command()

    def metrics(self) -> dict[str, Any]:
        return {"K": self.K.ravel().tolist()} if self.K is not None else {}


def _vector(value, n: int, default, label: str, name: str) -> np.ndarray:
    if value is None:
        return np.broadcast_to(np.asarray(default, float), (n,)).copy()
    a = np.asarray(value, float).reshape(-1)
    if a.size != n:
        raise ValueError(f"component '{name}' (LQRController): {label} needs {n} values, got {a.size}")
    return a
