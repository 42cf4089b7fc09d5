"""The disturbance observer in the NMPC (``disturbance_observer = true``): offset-free NMPC
(Pannocchia & Rawlings 2003, AIChE J. 49(2); Maeder, Borrelli & Morari 2009, Automatica 45(10)).

``OffsetFree`` joins three pieces to ``NMPCController`` without changing its law:

- the model: ``with_disturbance`` appends d (nd) to the measured disturbances w, so the NLP
  predicts with xdot = f(x, u, w) + Bd d (+ the defect network's correction), d = d_hat held over
  the window as an NLP parameter, like w;
- ``OffsetFreeMeasurement`` wraps the measurement: at every controller step it feeds the
  steady-state Kalman filter of ``cosim.controllers.disturbance_observer`` (gain designed on the
  model linearised at the reference at t0 and discretised for the step h) with the measured
  state, its prediction being the NLP's model (network included) integrated over the last step
  from the last estimate; the w it hands on carries d_hat, so training samples, NLP and
  prediction logs all see it and the network learns what d_hat leaves (the state-dependent part);
- ``OffsetFreeReference`` wraps the reference: (x_ref + dx_s, u_ref + du_s), the steady state that
  cancels d_hat and the network's correction at the reference (the target calculation of
  Maeder et al.), for the NLP's stage cost and the LQR fallback alike.

All states are measured (``measured_states`` is for the LQR only); the NLP starts from the
measured state.
"""
from __future__ import annotations

import dataclasses
from typing import Callable

import casadi as ca
import numpy as np

from cosim.controllers.disturbance_observer import (
    disturbance_matrix,
    disturbance_names,
    estimate_units,
    observer_for,
)
from cosim.controllers.lqr import linearization
from cosim.models.arrays import vector, weight_matrix
from cosim.models.reduced import ReducedModel


def with_disturbance(model: ReducedModel, Bd: np.ndarray) -> ReducedModel:
    """``model`` with d (nd = Bd's columns) appended to w, named ``d_hat[j]``:
    f'(x, u, (w, d)) = f(x, u, w) + Bd d."""
    nd = Bd.shape[1]
    x, u = ca.SX.sym("x", model.nx), ca.SX.sym("u", model.nu)
    w, d = ca.SX.sym("w", model.nw), ca.SX.sym("d", nd)
    xdot = model.f(x, u, w) + ca.mtimes(ca.DM(Bd), d)
    f = ca.Function(f"{model.f.name()}_d", [x, u, ca.vertcat(w, d)], [xdot])
    names = (*model.disturbance_names, *(f"d_hat[{j}]" for j in range(nd)))
    return dataclasses.replace(model, f=f, disturbance_names=names)


class OffsetFree:
    """The observer's state shared by the measurement and reference wrappers.

    model: the controller's reduced model; p: its settings getter; where: for error lines.
    ``model_d`` is the model the controller then uses; ``predict(x0, u, w_d, h) -> x1`` and
    ``rate_correction(x, u, w_d) -> (nx,)`` (the network's, or None) are set by the controller.
    """

    def __init__(self, model: ReducedModel, p: Callable, where: str):
        if p("measured_states") is not None:
            raise ValueError(f"{where}: measured_states is for the lqr controller only; the NMPC "
                             "measures every state")
        self.model, self.p, self.where = model, p, where
        self.names = disturbance_names(model, p)
        if not self.names:
            raise ValueError(f"{where}: disturbance_states is empty")
        x_ref = vector(p("x_ref"), model.nx, "x_ref", 0.0)
        u_ref = vector(p("u_ref"), model.nu, "u_ref", 0.0)
        self.nw = model.nw
        self.w_ref = vector(p("w_ref"), model.nw, "w_ref", 0.0)
        _, B = linearization(model, x_ref, u_ref, self.w_ref)
        self.Bd = disturbance_matrix(model.state_names, model.control_names, B, self.names, where)
        self.model_d = with_disturbance(model, self.Bd)
        self.obs = None
        self.predict: Callable | None = None
        self.rate_correction: Callable | None = None

    def design(self, x_ref: np.ndarray, u_ref: np.ndarray) -> None:
        """The observer about the reference (x_ref, u_ref) at t0 (state and d estimates zero)."""
        m = self.model
        Q = weight_matrix(self.p("q"), m.nx, "q")
        R = weight_matrix(self.p("r"), m.nu, "r")
        self.obs = observer_for(m, self.p, Q, R, x_ref, u_ref, self.w_ref, self.where, Bd=self.Bd)
        self.t_last = None
        self.w_last = np.zeros(self.nw)

    @property
    def d_hat(self) -> np.ndarray:
        return np.zeros(self.Bd.shape[1]) if self.obs is None else self.obs.d_hat

    def observe(self, t: float, x: np.ndarray, w: np.ndarray, u_last: np.ndarray) -> None:
        """Feed the measured state x at t (s); u_last was held over the last step."""
        obs = self.obs
        x_ref = obs.design.x_ref
        y = obs.design.C @ (x - x_ref)
        eps = 1e-9 * max(1.0, abs(t))
        if self.t_last is None:            # the first sample: d_hat = 0
            obs.reset(y)
            self.t_last, self.w_last = t, np.asarray(w, float).copy()
            return
        if t <= self.t_last + eps:         # the same sample again (init_outputs, then step)
            return
        h = t - self.t_last
        if obs.dt is None or not np.isclose(obs.dt, h, rtol=1e-6, atol=0.0):
            obs.discretize(h)
        w_d = np.concatenate([self.w_last, obs.d_hat])
        x1 = self.predict(x_ref + obs.x_hat, np.asarray(u_last, float), w_d, h)
        obs.correct(y, np.asarray(x1, float).reshape(-1) - x_ref)
        self.t_last, self.w_last = t, np.asarray(w, float).copy()

    def shift(self, x_ref: np.ndarray, u_ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(dx_s, du_s): the steady-state target's offsets from the reference."""
        if self.obs is None:
            return np.zeros(self.model.nx), np.zeros(self.model.nu)
        extra = None
        if self.rate_correction is not None:
            w_d = np.concatenate([self.w_ref, self.d_hat])
            extra = self.rate_correction(x_ref, u_ref, w_d)
        return self.obs.target(extra)

    def outputs(self) -> dict[str, float]:
        return {f"d_hat[{j}]": float(v) for j, v in enumerate(self.d_hat)}

    def output_units(self) -> dict[str, str]:
        m = self.model
        return estimate_units(m.state_names, self.names, m.state_names, m.units)


class OffsetFreeMeasurement:
    """A MeasurementFilter that feeds the observer and appends d_hat to w."""

    def __init__(self, inner, state: OffsetFree):
        self.inner, self.state = inner, state
        self.input_names = inner.input_names

    def reset(self, t0: float) -> None:
        self.inner.reset(t0)

    def measure(self, t, inputs, u_last):
        x, xd, w = self.inner.measure(t, inputs, u_last)
        self.state.observe(t, x, w, u_last)
        return x, xd, np.concatenate([np.asarray(w, float), self.state.d_hat])


class OffsetFreeReference:
    """A ReferenceSchedule giving the disturbance-cancelling target; designs the observer at
    ``reset(t0)`` about the inner schedule's reference there."""

    def __init__(self, inner, state: OffsetFree):
        self.inner, self.state = inner, state

    def reset(self, t0: float) -> None:
        self.inner.reset(t0)
        self.state.design(*self.inner.reference(t0))

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        xr, ur = self.inner.reference(t)
        dx, du = self.state.shift(xr, ur)
        return xr + dx, ur + du
