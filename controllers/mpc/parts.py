"""The pieces an application injects into ``cosim.controllers.mpc.controller.NMPCController``.

The generic NMPC is made of a control law (the transcription NLP, the adaptive defect network)
and four small, replaceable pieces.  An application (e.g. ``cosim.controllers.turbine.nmpc``)
passes its own objects to the constructor instead of overriding the controller's insides:

``schedule``     ReferenceSchedule: ``reset(t0)``; ``reference(t) -> (x_ref (nx,), u_ref (nu,))``,
                 the point the NLP's stage cost and the LQR fallback are built around, at t (s).
``measurement``  MeasurementFilter: ``input_names`` (the component's inputs); ``reset(t0)``;
                 ``measure(t, inputs, u_last) -> (x (nx,), xdot (nx,), w (nw,))``: the state,
                 its rates and the disturbance the controller uses (SI units of the model), from
                 the component's input dict at t (s) and the control applied over the last step
                 (nu,), e.g. a state estimator on measured signals.  Called once per controller
                 step, in time order.
``fallback_policy`` Fallback: ``reset(t0)``; ``observe(t, h, inputs)`` at every controller step (h is
                 None at the first call, ``inputs`` the component's input dict) so that a
                 controller run alongside can track the plant; ``action(ctx) -> u (nu,)`` when the
                 window's NLP failed.
``actuation``    Actuation: ``output_names`` (extra outputs); ``reset(t0, x) -> u0 (nu,)`` the
                 control taken as already applied at t0 (the NLP's u_prev of the first solve);
                 ``outputs(t, x, u) -> {name: value}`` written after the model's control names
                 (may override them, e.g. to convert a power command into a torque).

The defaults (``SettingsReference``, ``StateMeasurement``, ``LQRFallback`` / ``HoldFallback``,
``DirectActuation``) give the plain NMPC of the pendulum scenarios.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping, Protocol

import numpy as np

from cosim.models.arrays import vector


class ReferenceSchedule(Protocol):
    def reset(self, t0: float) -> None:
        """Start of a run at t0 (s): build what the schedule needs (called in setup)."""

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(x_ref (nx,), u_ref (nu,)) at time t (s)."""


class MeasurementFilter(Protocol):
    input_names: tuple[str, ...]

    def reset(self, t0: float) -> None: ...

    def measure(self, t: float, inputs: Mapping[str, float],
                u_last: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x (nx,), xdot (nx,), w (nw,)) the controller uses, from the inputs at t (s)."""


@dataclass(frozen=True)
class FallbackContext:
    """What a fallback may use: time t (s), measured state x (nx,), the last applied control
    u_last (nu,), the last successful plan's control for t (nu,) or None past its end or when
    there is none, and the current reference (x_ref (nx,), u_ref (nu,))."""

    t: float
    x: np.ndarray
    u_last: np.ndarray
    plan_u: np.ndarray | None
    x_ref: np.ndarray
    u_ref: np.ndarray


class Fallback:
    """Base of the fallback policies: ``reset`` and ``observe`` do nothing by default."""

    def reset(self, t0: float) -> None:
        """Start of a run at t0 (s)."""

    def observe(self, t: float, h: float | None, inputs: Mapping[str, float]) -> None:
        """Every controller step at t (s) with step h (s; None at the first call)."""

    def action(self, ctx: FallbackContext) -> np.ndarray:
        """Control (nu,) for a window whose NLP failed."""
        raise NotImplementedError


class LQRFallback(Fallback):
    """u = u_ref - K (x - x_ref) with a fixed gain K (nu, nx)."""

    def __init__(self, gain: np.ndarray):
        self.K = np.asarray(gain, float)

    def action(self, ctx: FallbackContext) -> np.ndarray:
        return ctx.u_ref - self.K @ (ctx.x - ctx.x_ref)


class HoldFallback(Fallback):
    """The last applied control."""

    def action(self, ctx: FallbackContext) -> np.ndarray:
        return ctx.u_last


class PlanFallback(Fallback):
    """The last successful plan, shifted to now; past its end (or without a plan), u_ref."""

    def action(self, ctx: FallbackContext) -> np.ndarray:
        return ctx.u_ref if ctx.plan_u is None else ctx.plan_u


class SettingsReference:
    """x_ref / u_ref read from the controller's settings at every call (events may change them);
    None means zeros.  ``settings``: a callable returning the current settings object."""

    def __init__(self, settings: Callable[[], Any], nx: int, nu: int):
        self._settings, self.nx, self.nu = settings, nx, nu

    def reset(self, t0: float) -> None:
        pass

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        s = self._settings()
        x = np.zeros(self.nx) if s.x_ref is None else vector(s.x_ref, self.nx, "x_ref")
        u = np.zeros(self.nu) if s.u_ref is None else vector(s.u_ref, self.nu, "u_ref")
        return x, u


class StateMeasurement:
    """The plant's states, their rates and the disturbances read directly from the inputs named
    after them (``<state>``, ``der_<state>``, ``<disturbance>``)."""

    def __init__(self, state_names, disturbance_names):
        self.states, self.disturbances = tuple(state_names), tuple(disturbance_names)
        self.input_names = (*self.states, *(f"der_{s}" for s in self.states),
                            *self.disturbances)

    def reset(self, t0: float) -> None:
        pass

    def read(self, inputs: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x, xdot, w) as read from the inputs."""
        x = np.array([inputs[s] for s in self.states], float)
        xd = np.array([inputs[f"der_{s}"] for s in self.states], float)
        w = np.array([inputs[s] for s in self.disturbances], float)
        return x, xd, w

    def measure(self, t, inputs, u_last):
        return self.read(inputs)


class DirectActuation:
    """No extra outputs; the first u_prev is the reference control at t0."""

    output_names: tuple[str, ...] = ()
    #: unit of each extra output (``cosim.core.units`` names)
    units: dict[str, str] = {}

    def __init__(self, reference: ReferenceSchedule):
        self._reference = reference

    def reset(self, t0: float, x: np.ndarray) -> np.ndarray:
        return self._reference.reference(t0)[1]

    def outputs(self, t: float, x: np.ndarray, u: np.ndarray) -> dict[str, float]:
        return {}
