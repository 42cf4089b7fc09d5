"""Offset-free control: a constant disturbance estimated by a steady-state Kalman filter and
cancelled by a steady-state target (numpy/scipy only; shared by LQR and NMPC).

Model (the reduced model linearised about (x_ref, u_ref, w_ref); dx = x - x_ref, du = u - u_ref)::

    dxdot = A dx + B du + f0 + Bd d,   ddot = 0,   y = C dx

f0 = f(x_ref, u_ref, w_ref) (zero at an equilibrium), d (nd) a constant disturbance entering the
rates of the ``disturbance_states`` (Bd: their unit columns; a control's name: its column of B,
an input disturbance), y the ``measured_states``.  The
model is discretised by zero-order hold over the sample time dt and the augmented state
z = (dx, d) is estimated by the steady-state Kalman filter of that discrete model
(Pannocchia & Rawlings, "Disturbance models for offset-free model-predictive control", AIChE J.
49(2):426-437, 2003: the augmented model is detectable iff (A, C) is and
rank [[A, Bd], [C, 0]] = nx + nd, so nd <= ny).  The target calculation (Maeder, Borrelli &
Morari, "Linear offset-free model predictive control", Automatica 45(10):2214-2222, 2009) gives
the steady state (x_s, u_s) that holds under d_hat:  A dx_s + B du_s = -(f0 + Bd d_hat), chosen
lexicographically -- first least dx_s' Q dx_s (the set point where it can be held), then least
du_s' R du_s -- so the controller u = u_s - K (x_hat - x_s) has no offset where one can be
avoided.  Continuous and ZOH-discrete steady states coincide (I - Ad = -A Phi, Bdd = Phi Bd).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg import null_space, solve_discrete_are

from cosim.core.settings import setting
from cosim.models.arrays import vector
from cosim.models.units import rates


def disturbance_matrix(state_names, control_names, B, disturbance_states,
                       where: str) -> np.ndarray:
    """Bd (nx x nd): column j is the unit vector of the state named ``disturbance_states[j]``
    (a disturbance on its rate, state unit/s) or, for a control's name, that control's column of
    B (an input disturbance, the control's unit: matched)."""
    names, controls = list(state_names), list(control_names)
    unknown = [s for s in disturbance_states if s not in names + controls]
    if unknown:
        raise ValueError(f"{where}: unknown disturbance state(s) {', '.join(unknown)}; "
                         f"states: {', '.join(names)}; controls: {', '.join(controls)}")
    if len(set(disturbance_states)) != len(disturbance_states):
        raise ValueError(f"{where}: disturbance_states lists a state twice")
    Bd = np.zeros((len(names), len(disturbance_states)))
    for j, s in enumerate(disturbance_states):
        if s in names:
            Bd[names.index(s), j] = 1.0
        else:
            Bd[:, j] = B[:, controls.index(s)]
    return Bd


def measurement_matrix(state_names, measured_states, where: str) -> np.ndarray:
    """C (ny x nx): row i selects the state named ``measured_states[i]``."""
    names = list(state_names)
    unknown = [s for s in measured_states if s not in names]
    if unknown or len(set(measured_states)) != len(measured_states) or not measured_states:
        raise ValueError(f"{where}: measured_states must name distinct states of "
                         f"{', '.join(names)}, got {list(measured_states)}")
    return np.eye(len(names))[[names.index(s) for s in measured_states]]


def kinematic_rows(model) -> list[int]:
    """Indices i whose rate is identically another state (f_i(x, u, w) == x_j: the qdot = v rows
    of a mechanical model), found symbolically on ``model.f``."""
    import casadi as ca

    x = ca.SX.sym("x", model.nx)
    f = model.f(x, ca.SX.sym("u", model.nu), ca.SX.sym("w", model.nw))
    return [i for i in range(model.nx) if any(ca.is_equal(f[i], x[j], 2) for j in range(model.nx))]


def default_disturbance_states(model) -> list[str]:
    """Every state whose rate is not identically another state (the velocity rows of a
    mechanical model; every state of a first-order model)."""
    kin = set(kinematic_rows(model))
    return [s for i, s in enumerate(model.state_names) if i not in kin]


def check_detectable(A: np.ndarray, Bd: np.ndarray, C: np.ndarray, where: str) -> None:
    """Pannocchia & Rawlings (2003), Prop. 1 (continuous form): ValueError (one line) unless
    (A, C) is detectable and rank [[A, Bd], [C, 0]] = nx + nd."""
    nx, nd, ny = A.shape[0], Bd.shape[1], C.shape[0]
    if nd > ny:
        raise ValueError(f"{where}: {nd} disturbances need at least {nd} measured states, got {ny} "
                         "(Pannocchia & Rawlings 2003: nd <= ny)")
    for lam in np.linalg.eigvals(A):
        if lam.real >= -1e-9 and np.linalg.matrix_rank(np.vstack([A - lam * np.eye(nx), C])) < nx:
            raise ValueError(f"{where}: the mode {lam:.4g} of the model is not seen by the "
                             "measured_states ((A, C) not detectable); measure more states")
    M = np.block([[A, Bd], [C, np.zeros((ny, nd))]])
    rank = np.linalg.matrix_rank(M)
    if rank < nx + nd:
        raise ValueError(f"{where}: the disturbance model is not detectable (Pannocchia & Rawlings "
                         f"2003: rank [[A, Bd], [C, 0]] = {rank} < nx + nd = {nx + nd}); "
                         "choose other disturbance_states or measure more states")


def kalman_gain(Aa: np.ndarray, Ca: np.ndarray, Qw: np.ndarray,
                Rv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Steady-state Kalman filter of z+ = Aa z + w, y = Ca z + v (cov(w) = Qw, cov(v) = Rv):
    the measurement-update gain L = P Ca' (Ca P Ca' + Rv)^-1 and the a-priori covariance P
    (the DARE's solution).  The one-step predictor gain (``control.dlqe``'s) is Aa L."""
    try:
        P = solve_discrete_are(Aa.T, Ca.T, Qw, Rv)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ValueError(f"observer design failed: {exc}") from exc
    L = np.linalg.solve(Ca @ P @ Ca.T + Rv, Ca @ P).T
    return L, P


def _sqrt_psd(M: np.ndarray) -> np.ndarray:
    w, V = np.linalg.eigh(0.5 * (M + M.T))
    return (V * np.sqrt(np.clip(w, 0.0, None))) @ V.T


def target_map(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """T ((nx + nu) x nx): (dx_s, du_s) = T b solves A dx_s + B du_s = b (least squares where
    no exact steady state exists) with least dx_s' Q dx_s, then least du_s' R du_s, then least
    norm.  Linear in b, so computed once."""
    nx, nu = B.shape
    M = np.hstack([A, B])
    Sx, Su = np.eye(nx + nu)[:nx], np.eye(nx + nu)[nx:]
    T = np.linalg.pinv(M)                       # particular solution
    N = null_space(M)                           # free steady-state directions
    for W in (_sqrt_psd(Q) @ Sx, _sqrt_psd(R) @ Su):
        if N.shape[1] == 0:
            break
        G = W @ N
        T = T - N @ np.linalg.pinv(G) @ W @ T
        N = N @ null_space(G)
    return T


def estimate_units(state_names, disturbance_states, measured_states, units) -> dict[str, str]:
    """Units of ``d_hat[j]`` (the rate of a state's unit, or a control's unit) and of
    ``x_hat[i]`` (each unmeasured state's) from the model's units (may be partial)."""
    out = {}
    for j, s in enumerate(disturbance_states):
        u = rates({s: units[s]}).get(f"der_{s}") if s in state_names and s in units \
            else units.get(s)
        if u:
            out[f"d_hat[{j}]"] = u
    out.update({f"x_hat[{i}]": units[s] for i, s in enumerate(state_names)
                if s not in measured_states and s in units})
    return out


@dataclass
class ObserverDesign:
    """The continuous part of a design: linearisation A (nx x nx), B (nx x nu), the affine rate
    f0 (nx), Bd (nx x nd), C (ny x nx), noise covariances Qw ((nx+nd) square), Rv (ny square),
    the target map T ((nx+nu) x nx) and the names of Bd's columns and C's rows."""

    A: np.ndarray
    B: np.ndarray
    f0: np.ndarray
    Bd: np.ndarray
    C: np.ndarray
    Qw: np.ndarray
    Rv: np.ndarray
    T: np.ndarray
    disturbance_states: tuple = ()   # names of the columns of Bd
    measured_states: tuple = ()      # names of the rows of C
    state_names: tuple = ()          # the model's states
    x_ref: np.ndarray | None = None  # the linearisation point (nx), for absolute estimates
    #: dt -> (Ad, Bu) or None: the plant's own discrete map of x and u (``LinearModel.sampled``)
    sampled: Any = None


class DisturbanceObserver:
    """Steady-state Kalman filter on the augmented ZOH model and the disturbance-cancelling target.

    ``discretize(dt)`` (s) builds Aa, Ba, the affine term and the gain L; ``reset(y)`` starts from
    the measured deviations y (ny) with unmeasured deviations and d zero; ``update(y, du)``
    predicts with the deviation du (nu) applied over the last sample, then corrects with y.
    ``x_hat`` (nx deviations), ``d_hat`` (nd); ``target()`` -> (dx_s, du_s).
    """

    def __init__(self, design: ObserverDesign):
        self.design = design
        self.nx, self.nd = design.Bd.shape
        self.dt: float | None = None
        self.z = np.zeros(self.nx + self.nd)

    def discretize(self, dt: float) -> None:
        from cosim.controllers.linear_design import zoh_discretize  # lazy: pulls casadi

        d, nx, nd = self.design, self.nx, self.nd
        Ad, G = zoh_discretize(d.A, np.hstack([d.B, d.Bd, d.f0[:, None]]), float(dt))
        nu = d.B.shape[1]
        own = d.sampled(float(dt)) if callable(d.sampled) else None
        if own is not None:  # x and u by the plant's own step map, d and f0 by the ZOH
            Ad, G[:, :nu] = own
        self.Aa = np.block([[Ad, G[:, nu:nu + nd]], [np.zeros((nd, nx)), np.eye(nd)]])
        self.Ba = np.vstack([G[:, :nu], np.zeros((nd, nu))])
        self.ca = np.concatenate([G[:, -1], np.zeros(nd)])
        self.Ca = np.hstack([d.C, np.zeros((d.C.shape[0], nd))])
        self.L, self.P = kalman_gain(self.Aa, self.Ca, d.Qw, d.Rv)
        self.dt = float(dt)

    def reset(self, y: np.ndarray) -> None:
        self.z = np.zeros(self.nx + self.nd)
        self.z[:self.nx] = self.design.C.T @ np.asarray(y, float)

    def update(self, y: np.ndarray, du: np.ndarray) -> None:
        z_pred = self.Aa @ self.z + self.Ba @ np.asarray(du, float) + self.ca
        self.z = z_pred + self.L @ (np.asarray(y, float) - self.Ca @ z_pred)

    def correct(self, y: np.ndarray, dx_pred: np.ndarray) -> None:
        """The measurement update with the gain L from a state deviation dx_pred (nx) predicted
        by another model (e.g. the nonlinear one over the last sample), d held."""
        z_pred = np.concatenate([np.asarray(dx_pred, float).reshape(-1), self.d_hat])
        self.z = z_pred + self.L @ (np.asarray(y, float) - self.Ca @ z_pred)

    @property
    def x_hat(self) -> np.ndarray:
        return self.z[:self.nx]

    @property
    def d_hat(self) -> np.ndarray:
        return self.z[self.nx:]

    def outputs(self) -> dict[str, float]:
        """``d_hat[j]`` (the disturbance on the rate of ``disturbance_states[j]``) and
        ``x_hat[i]`` (the absolute estimate of each unmeasured state, i its index)."""
        d = self.design
        out = {f"d_hat[{j}]": float(v) for j, v in enumerate(self.d_hat)}
        out.update({f"x_hat[{i}]": float(self.x_hat[i] + d.x_ref[i])
                    for i, s in enumerate(d.state_names) if s not in d.measured_states})
        return out

    def output_units(self, units: dict) -> dict[str, str]:
        """Units of ``outputs()`` from the model's units (name -> unit; may be partial)."""
        d = self.design
        return estimate_units(d.state_names, d.disturbance_states, d.measured_states, units)

    def target(self, extra_rate: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(dx_s, du_s) of the steady state under d_hat (and a known extra rate (nx), e.g. a
        learned model correction at the reference)."""
        d = self.design
        b = d.f0 + d.Bd @ self.d_hat
        s = d.T @ -(b if extra_rate is None else b + np.asarray(extra_rate, float).reshape(-1))
        return s[:self.nx], s[self.nx:]


@dataclass
class ObserverSettings:
    """The observer's settings, shared by the LQR and NMPC settings (same keys, same meaning)."""

    disturbance_observer: bool = setting(
        False, doc="offset-free control: estimate a constant disturbance d on the rates of "
        "disturbance_states (steady-state Kalman filter) and steer to the steady state that "
        "cancels it (Pannocchia & Rawlings 2003; Maeder et al. 2009); outputs d_hat[j]; lqr and "
        "nmpc only (not nmpc_turbine)")
    disturbance_states: list[str] | None = setting(
        None, doc="states whose rates d enters, one component each (state unit/s); a control's "
        "name is a disturbance on that input (its unit, through B: matched).  Default: every "
        "state whose rate is not identically another state, e.g. the pendulum's v, omega1, omega2")
    measured_states: list[str] | None = setting(
        None, doc="states the controller reads (default all); the others are estimated by the "
        "observer and output as x_hat[i] (i: the state's index)")
    observer_q: list[float] = setting(
        [1.0], doc="variance of each disturbance's change per sample, (state unit/s)^2 of its "
        "rate row; one value or one per disturbance; larger: faster, noisier estimate")
    observer_qx: list[float] = setting(
        [1e-8], doc="variance of the state process noise per sample, (state unit)^2; one value "
        "or nx")
    observer_r: list[float] = setting(
        [1e-6], doc="variance of the measurement noise, (state unit)^2; one value or one per "
        "measured state")


def _variances(v, n: int, label: str, where: str, positive: bool) -> np.ndarray:
    a = vector(v, n, f"{where}: {label}")
    if np.any(a <= 0) if positive else np.any(a < 0):
        raise ValueError(f"{where}: {label} must be {'> 0' if positive else '>= 0'}, got {a.tolist()}")
    return a


def disturbance_names(model, p) -> list[str]:
    """The ``disturbance_states`` setting read by ``p`` or the model's default."""
    dist = p("disturbance_states")
    return default_disturbance_states(model) if dist is None else list(dist)


def observer_for(model, p, Q, R, x_ref, u_ref, w_ref, where: str,
                 Bd: np.ndarray | None = None) -> DisturbanceObserver:
    """The observer of the settings read by ``p(name)`` (``ObserverSettings`` keys) for
    ``model`` linearised at (x_ref, u_ref, w_ref); Q (nx x nx), R (nu x nu) weigh the target;
    Bd: the disturbance matrix (None: from ``disturbance_states`` at this linearisation).
    ValueError (one line) for bad settings or an undetectable disturbance model."""
    import casadi as ca

    from cosim.controllers.linear_design import linearization  # lazy: pulls casadi

    A, B = linearization(model, x_ref, u_ref, w_ref)
    f0 = np.array(ca.DM(model.f(x_ref, u_ref, w_ref))).reshape(-1)
    dist = disturbance_names(model, p)
    meas = p("measured_states")
    meas = list(model.state_names) if meas is None else list(meas)
    if not dist:
        raise ValueError(f"{where}: disturbance_states is empty")
    if Bd is None:
        Bd = disturbance_matrix(model.state_names, model.control_names, B, dist, where)
    C = measurement_matrix(model.state_names, meas, where)
    check_detectable(A, Bd, C, where)
    qx = _variances(p("observer_qx"), model.nx, "observer_qx", where, False)
    qd = _variances(p("observer_q"), len(dist), "observer_q", where, True)
    r = _variances(p("observer_r"), len(meas), "observer_r", where, True)
    return DisturbanceObserver(ObserverDesign(
        A, B, f0, Bd, C, np.diag(np.concatenate([qx, qd])), np.diag(r), target_map(A, B, Q, R),
        tuple(dist), tuple(meas), tuple(model.state_names), np.asarray(x_ref, float),
        getattr(model.params, "sampled", None)))
