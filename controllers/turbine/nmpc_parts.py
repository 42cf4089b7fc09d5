"""The pieces ``TurbineNMPC`` injects into the generic NMPC (``cosim.controllers.mpc.parts``):
the wind filter, the two measurements (``PlantStateMeasurement``, ``MeasuredStateEstimation``),
the operating-point reference schedule, the PI fallback and the power-to-torque actuation.
"""
from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np

from cosim.controllers.mpc.parts import Fallback, FallbackContext, StateMeasurement
from cosim.controllers.turbine.estimation import TurbineStateEstimator
from cosim.controllers.turbine.operating_table import OperatingTable
from cosim.controllers.turbine.pi import TurbinePI
from cosim.controllers.turbine.power_model import turbine_params_of
from cosim.controllers.turbine.rotor_wind import RotorDefect, wind_estimator
from cosim.models.reduced import ReducedModel


class WindFilter:
    """The wind the NLP and the references use: an estimate or measurement v (m/s) low-pass
    filtered twice, with ``wind_filter_tau`` (s) for the NLP's disturbance and ``reference_tau``
    (s) for the references (first order, a = exp(-h / tau); tau 0 = unfiltered).
    ``settings``: callable returning the controller's current settings (events may change them).
    """

    def __init__(self, settings: Callable[[], Any]):
        self._settings = settings
        self.reset(0.0)

    def reset(self, t0: float) -> None:
        self.reference_wind: float | None = None   # m/s, for the references (None: no sample yet)
        self.wind: float | None = None             # m/s, the NLP's disturbance
        self._t: float | None = None

    def __call__(self, t: float, v: float) -> np.ndarray:
        """The NLP's disturbance (1,) after the sample v (m/s) at t (s)."""
        if self.reference_wind is None or self._t is None:
            self.reference_wind = self.wind = v
        else:
            h = max(t - self._t, 0.0)
            s = self._settings()
            a_ref, a_w = (0.0 if not tau or tau <= 0 else math.exp(-h / tau)
                          for tau in (s.reference_tau, s.wind_filter_tau))
            self.reference_wind = a_ref * self.reference_wind + (1 - a_ref) * v
            self.wind = a_w * self.wind + (1 - a_w) * v
        self._t = t
        return np.array([self.wind])


class PlantStateMeasurement(StateMeasurement):
    """``information = "plant_states"``: the plant's own reduced states, their exact rates
    (``der_*`` outputs) and its wind input, zero delay and no noise (the setting of the paper's
    simulations; kept as a named case, not the default).  With ``estimator`` the wind is the
    rotor-effective speed balancing the rotor equation with the measured acceleration
    (``wind_estimator``), started from the wind input."""

    def __init__(self, model: ReducedModel, wind: WindFilter, estimator: bool = False):
        super().__init__(model.state_names, model.disturbance_names)
        self._wind = wind
        self._estimator = wind_estimator(model) if estimator else None

    def reset(self, t0: float) -> None:
        self._wind.reset(t0)

    def measure(self, t, inputs, u_last):
        x, xd, w = self.read(inputs)
        v = float(w[0])
        if self._estimator is not None:
            guess = v if self._wind.wind is None else self._wind.wind
            v = float(self._estimator(x, xd[0], guess))
        return x, xd, self._wind(t, v)


class MeasuredStateEstimation:
    """``information = "measured"`` (default) / ``"preview"``: the TurbineStateEstimator on the
    measured signals (cosim.controllers.turbine.estimation); ``preview`` replaces its wind
    estimate by the ``wind_speed`` input (a preview sensor, e.g. a lidar: connect it through
    TurbineSensors, which adds its delay and noise)."""

    def __init__(self, model: ReducedModel, settings: Callable[[], Any], wind: WindFilter,
                 preview: bool = False, method: str = "inversion",
                 defect: RotorDefect | None = None):
        self._wind, self.preview = wind, preview
        self._last_input: dict = {}
        self.estimator = TurbineStateEstimator(model, settings, self._disturbance, method,
                                               defect=defect)
        self.input_names = self.estimator.input_names + (("wind_speed",) if preview else ())

    def _disturbance(self, t: float, v: float) -> np.ndarray:
        return self._wind(t, self._last_input["wind_speed"] if self.preview else v)

    def reset(self, t0: float) -> None:
        self._wind.reset(t0)
        self.estimator.reset(t0)

    def measure(self, t, inputs, u_last):
        self._last_input = inputs
        return self.estimator.measure(t, inputs, u_last)


class OperatingSchedule:
    """Reference schedule: x* = (Omega_op, x_T,op, 0, theta_op, 0, T_op) and
    u* = (theta_op, N T_op Omega_op) at the wind ``wind()`` (m/s; None: rated wind); the flap
    variant adds (q_op, 0), q_op the model's static flap deflection at the operating thrust."""

    def __init__(self, model: ReducedModel, turbine: str, wind: Callable[[], float | None]):
        self.model, self.prm = model, turbine_params_of(model)
        self.table = OperatingTable(turbine)
        self._wind = wind

    def reset(self, t0: float) -> None:
        self.table.fill()             # every node, once, before the run

    def current_wind(self) -> float:
        v = self._wind()
        return float(self.prm.turbine.rated_wind_speed) if v is None else v

    def at(self, wind: float) -> tuple[np.ndarray, np.ndarray]:
        """x* (nx,) and u* = (pitch rad, shaft power W) at ``wind`` (m/s)."""
        om, th, tg = self.table(wind)
        x = np.zeros(self.model.nx)
        x[[0, 3, 5]] = om, th, tg
        thrust = float(self.prm.aero(x, [wind])[1])
        x[1] = thrust / self.prm.turbine.tower_stiffness
        if self.prm.flap is not None:    # the flap variant: static deflection, at rest
            x[6] = self.prm.flap.static_deflection(thrust, om)
        return x, np.array([th, self.prm.gear_ratio * tg * om])

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        return self.at(self.current_wind())


class PIFallback(Fallback):
    """The baseline gain-scheduled PI (cosim.controllers.turbine.pi) run alongside on the same
    measurements every step (the measured generator speed, or the plant's rotor speed with
    ``information = "plant_states"``), so that it takes over bumplessly: (pitch, torque as
    shaft power)."""

    def __init__(self, name: str, turbine: str, gear_ratio: float):
        self.pi = TurbinePI(name, turbine=turbine, speed_input="rotor_speed",
                            pitch_feedback="measured")
        self.n = gear_ratio

    def reset(self, t0: float) -> None:
        self.pi.setup(t0)

    def observe(self, t, h, inputs) -> None:
        speed = inputs["gen_speed"] / self.n if "gen_speed" in inputs else inputs["rotor_speed"]
        self.pi.set_inputs({"rotor_speed": speed, "pitch": inputs["pitch"]})
        if h is None:
            self.pi.init_outputs(t)
        else:
            self.pi.step(t, h)

    def action(self, ctx: FallbackContext) -> np.ndarray:
        out = self.pi.outputs
        return np.array([out["pitch_command"],
                         self.n * out["gen_torque_command"] * max(ctx.x[0], 0.0)])


class PowerToTorque:
    """Actuation: the torque sent is T_c = P_c / (N max(Omega, 0.1 Omega*)) of the measured
    speed, clipped to [0, T_max] and to the torque-rate limit; extra outputs
    gen_torque_command (N m HSS), rotor_speed_ref (rad/s), wind_filtered (m/s)."""

    output_names = ("gen_torque_command", "rotor_speed_ref", "wind_filtered")
    units = {"gen_torque_command": "N.m", "rotor_speed_ref": "rad/s", "wind_filtered": "m/s"}

    def __init__(self, model: ReducedModel, schedule: OperatingSchedule):
        self.model, self.prm, self.schedule = model, turbine_params_of(model), schedule
        self._tq: float | None = None
        self._t: float | None = None

    def reset(self, t0: float, x: np.ndarray) -> np.ndarray:
        self._tq, self._t = float(x[5]), t0
        u0 = [x[3], self.prm.gear_ratio * x[5] * x[0]]
        return np.clip(u0, self.model.u_lb, self.model.u_ub)

    def outputs(self, t: float, x: np.ndarray, u: np.ndarray) -> dict[str, float]:
        p = self.prm.turbine
        om = max(x[0], 0.1 * p.rated_rotor_speed)
        tq = min(max(float(u[1]) / (p.gear_ratio * om), 0.0), p.gen_torque_max)
        if self._t is not None:
            d = p.gen_torque_rate_max * max(t - self._t, 0.0)
            tq = min(max(tq, self._tq - d), self._tq + d)
        self._tq, self._t = tq, t
        wind = self.schedule.current_wind()
        return {"gen_torque_command": tq, "rotor_speed_ref": float(self.schedule.table(wind)[0]),
                "wind_filtered": wind}
