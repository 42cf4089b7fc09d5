"""TurbineNMPC: the adaptive transcription NMPC (``cosim.controllers.nmpc``) applied to a wind turbine.

The reduced model is ``cosim.models.turbine.reduced`` (states rotor_speed, tower_top_disp,
tower_top_vel, pitch, pitch_rate, gen_torque; disturbance wind_speed) with one change of control
variable: the NLP's second control is the generator power command P_c = N T_c Omega (W, on the
shaft) instead of the torque command T_c, so that the power limit P_c <= power_max is a plain box
bound of the transcription (Eq. 1d).  The torque sent to the plant is T_c = P_c / (N Omega) with the
measured rotor speed at every controller step, which is what the model assumes; it is then clipped
to [0, T_max] and to the torque-rate limit.  Bounds in the NLP: pitch 0-35 deg (the Cp/Ct tables'
range), pitch rate +-8 deg/s on the command and on the pitch-rate state, generator torque
0..T_max on the torque state, power rate +-N Omega* Tdot_max (the torque-rate limit at rated
speed), power command 0..power_max (default: the rated shaft power P_e / eta_gen).

Disturbance: as in the paper (Bottasso et al. 2006, wind-turbine section) the hub-height wind
speed is a measured disturbance, held constant over the prediction window at its latest value
(low-pass filtered with time constant ``wind_filter_tau``, 1 s by default: the raw point
wind's fast fluctuations, which the rotor averages out, only made the solves harder).
Variant ``wind_estimator = true``: the wind input is used only to start the estimator; the wind
is the rotor-effective speed that balances the model's rotor equation with the measured
rotor acceleration (``der_rotor_speed``) and generator torque (``wind_estimator`` Function,
Newton steps from the last estimate), then filtered the same way.

References, updated at every solve from the operating point at the low-pass filtered wind
(``reference_tau``): x* = (Omega_op, x_T,op, 0, theta_op, 0, T_op) and u* = (theta_op, N T_op
Omega_op), from ``cosim.models.turbine.operating.operating_point`` (in region 3: rated rotor speed, the
steady pitch, rated torque).  Operating points are computed on a 0.5 m/s wind grid on first use
(cached per turbine) and interpolated linearly between grid nodes.

Weights are given on scaled variables (``q_scaled`` / ``r_scaled``: diagonals for x / x_scale
and u / u_scale); the parent's ``q`` / ``r`` are derived from them.  After a failed solve the window is flown by
the baseline PI (``fallback = "pi"``, default) or by the previous successful plan, shifted
(``fallback = "hold"``).

Adaptive variant: ``adaptive = true`` trains the parent's defect network on the rotor-speed and
tower-velocity rows (``defect_states``) from the plant's measured ``der_*`` rates; icing or any
other plant/model mismatch is learned on-line (see scenarios/wind_icing.toml).

Parameters: every ``NMPCController`` parameter (defaults changed: model "nrel5mw",
prediction_window 4 s, steering_window 0.2 s, grid_step 0.2 s, solver "ipopt", max_iter 30,
solver_options {"ipopt": {tol 1e-6, acceptable_tol 1e-4, acceptable_iter 2, mu_init 1e-3}}
(warm-started interior point: no failure in the measured runs; sqpmethod with qrqp was 3x
faster per median solve but had rare 1-4 s solves and failures), fallback "pi",
defect_states (rotor_speed, tower_top_vel)), plus power_max (W, None = rated shaft power),
q_scaled (6), r_scaled (2), reference_tau (s, default 5), wind_filter_tau (s, default 1; 0 = the
raw hub-height wind).  The default weights keep the power near its bound
(r on power 1e3 against 1e4 on the rotor speed, both scaled) so the speed is regulated by pitch.
Inputs: the six states, der_<state> (when adaptive), wind_speed.
Outputs: pitch_command (rad), gen_torque_command (N m HSS), gen_power_command (W),
rotor_speed_ref (rad/s), wind_filtered (m/s), solve_time_ms, prediction_error.
metrics(): the parent's (n_solves, solver_failures, solve_time_median_ms, solve_time_p95_ms,
prediction_error_first/_last, training_loss_first/_last, mean_iterations).
"""
from __future__ import annotations

import math
from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np

from cosim.controllers.nmpc import NMPCController
from cosim.models.reduced import ReducedModel

#: wind-speed grid step of the cached operating points (m/s)
OP_GRID = 0.5


@lru_cache(maxsize=None)
def _op_node(turbine: str, wind: float) -> tuple[float, float, float]:
    from cosim.models.turbine.operating import operating_point
    op = operating_point(turbine, wind)
    return op["rotor_speed"], op["pitch"], op["gen_torque"]


def operating_reference(turbine: str, wind: float) -> tuple[float, float, float]:
    """(rotor speed rad/s, pitch rad, gen torque N m HSS) of ``operating_point`` at ``wind``,
    linearly interpolated between the nodes of a 0.5 m/s grid (cached; exact on the nodes).
    The wind is clipped to 3-30 m/s."""
    v = min(max(float(wind), 3.0), 30.0)
    k = math.floor(v / OP_GRID + 1e-9)
    v0 = k * OP_GRID
    a = (v - v0) / OP_GRID
    lo = _op_node(turbine, round(v0, 6))
    if a < 1e-9:
        return lo
    hi = _op_node(turbine, round(v0 + OP_GRID, 6))
    return tuple((1 - a) * l + a * h for l, h in zip(lo, hi))


def power_controlled_model(base: ReducedModel, power_max: float | None = None) -> ReducedModel:
    """``base`` (a turbine ReducedModel) with controls (pitch_command rad, gen_power_command W):
    T_c = P_c / (N max(Omega, 0.1 Omega*)).  power_max default: rated shaft power P_e / eta."""
    p = base.meta["params"]
    n = p.gear_ratio
    om_r = p.rated_rotor_speed
    p_rated = p.rated_gen_torque * n * om_r           # shaft power at rated torque and speed
    pmax = p_rated if power_max is None else float(power_max)
    x = ca.MX.sym("x", base.nx)
    u = ca.MX.sym("u", base.nu)
    w = ca.MX.sym("w", base.nw)
    tg_c = u[1] / (n * ca.fmax(x[0], 0.1 * om_r))
    f = ca.Function(f"{base.name}_power_ctrl", [x, u, w], [base.f(x, ca.vertcat(u[0], tg_c), w)],
                    ["x", "u", "w"], ["xdot"])
    dp = n * om_r * p.gen_torque_rate_max
    meta = dict(base.meta, base_model=base, power_max=pmax, rated_shaft_power=p_rated)
    return ReducedModel(
        name=f"{base.name}_power", state_names=base.state_names,
        control_names=("pitch_command", "gen_power_command"),
        disturbance_names=base.disturbance_names, f=f,
        x_lb=base.x_lb, x_ub=base.x_ub,
        u_lb=np.array([base.u_lb[0], 0.0]), u_ub=np.array([base.u_ub[0], pmax]),
        du_lb=np.array([base.du_lb[0], -dp]), du_ub=np.array([base.du_ub[0], dp]),
        x_scale=base.x_scale, u_scale=np.array([base.u_scale[0], p_rated]), meta=meta)


def wind_estimator(model: ReducedModel, newton_steps: int = 4) -> ca.Function:
    """Function (x (6,), rotor acceleration (rad/s^2), guess (m/s)) -> rotor-effective wind
    (m/s): the v that balances the reduced model's rotor equation
    M_a(Omega, theta, v - xdot_T) = J dOmega/dt + N T_g, by ``newton_steps`` Newton steps from the
    guess (steps limited to +-3 m/s; the result clipped to 3-40 m/s)."""
    p = model.meta["params"]
    x = ca.MX.sym("x", model.nx)
    acc = ca.MX.sym("acc")
    v = ca.MX.sym("v")
    target = p.drivetrain_inertia * acc + p.gear_ratio * x[5]
    r = model.meta["aero"](x, v)[0] - target
    newton = ca.Function("newton", [x, acc, v], [r, ca.jacobian(r, v)])
    vk = v
    for _ in range(newton_steps):
        rk, dk = newton(x, acc, vk)
        step = ca.if_else(ca.fabs(dk) > 1.0, rk / dk, 0.0)
        vk = ca.fmin(ca.fmax(vk - ca.fmin(ca.fmax(step, -3.0), 3.0), 3.0), 40.0)
    return ca.Function("wind_estimator", [x, acc, v], [vk])


class TurbineNMPC(NMPCController):
    """Adaptive NMPC of collective pitch and generator torque; see the module docstring.

    ``fallback``: "pi" (default) applies the baseline gain-scheduled PI (cosim.controllers.turbine.pi),
    the reference controller, which runs alongside the NMPC on the same measurements every step
    so that it takes over bumplessly; "hold" flies the last successful plan, shifted to now.
    """

    FALLBACKS = ("hold", "pi")

    PARAMETERS = {
        **NMPCController.PARAMETERS,
        "model": "nrel5mw", "prediction_window": 4.0, "steering_window": 0.2,
        "grid_step": 0.2, "solver": "ipopt", "max_iter": 30, "fallback": "pi",
        "solver_options": {"ipopt": {"tol": 1e-6, "acceptable_tol": 1e-4, "acceptable_iter": 2,
                                     "mu_init": 1e-3}},
        "defect_states": ("rotor_speed", "tower_top_vel"),
        "power_max": None,
        # diagonals on x / x_scale: rotor_speed, tower_top_disp, tower_top_vel, pitch,
        # pitch_rate, gen_torque;  on u / u_scale: pitch_command, gen_power_command
        "q_scaled": [1.0e4, 0.0, 1.0, 0.0, 1.0, 0.0],
        "r_scaled": [0.1, 1000.0],
        "reference_tau": 5.0, "wind_filter_tau": 1.0, "wind_estimator": False,
    }

    def __init__(self, name: str, **parameters: Any):
        super().__init__(name, **parameters)
        torque_model = self.model
        if "gear_ratio" not in torque_model.meta:
            raise ValueError(f"component '{name}': model '{torque_model.name}' is not a "
                             f"turbine reduced model")
        self.turbine = torque_model.name
        self.model = power_controlled_model(torque_model, self.p("power_max"))
        m = self.model
        for key, n, scale in (("q_scaled", m.nx, m.x_scale), ("r_scaled", m.nu, m.u_scale)):
            v = np.asarray(self.p(key), float).reshape(-1)
            if v.size != n:
                raise ValueError(f"component '{name}': {key} needs {n} values, got {v.size}")
            target = key[0]
            if self.parameters[target] is None:
                self.parameters[target] = list(v / scale ** 2)
        self.outputs.update(gen_power_command=0.0, rotor_speed_ref=0.0, wind_filtered=0.0)
        self._wind_ref = None      # low-pass filtered wind for the references
        self._wind_w = None        # wind used as the NLP disturbance
        self._t_wind = None
        self._tq_cmd = None
        self._tq_t = None
        self._t_sample = 0.0

    # --- references -----------------------------------------------------------------------
    def setup(self, t0: float) -> None:
        self._wind_ref = None
        self._wind_w = None
        self._t_wind = None
        self._tq_cmd = None
        self._tq_t = None
        self._t_sample = t0
        self._estimator = wind_estimator(self.model) if self.p("wind_estimator") else None
        for k in range(round(3.0 / OP_GRID), round(30.0 / OP_GRID) + 1):  # every node, once, here
            _op_node(self.turbine, round(k * OP_GRID, 6))
        self._pi = None
        if self.p("fallback") == "pi":
            from cosim.controllers.turbine.pi import TurbinePI

            self._pi = TurbinePI(f"{self.name}_pi", turbine=self.turbine,
                                 speed_input="rotor_speed", pitch_feedback="measured")
            self._pi.setup(t0)
        super().setup(t0)

    def reference(self, wind: float) -> tuple[np.ndarray, np.ndarray]:
        """x* (6,) and u* = (pitch rad, shaft power W) at ``wind`` (m/s)."""
        om, th, tg = operating_reference(self.turbine, wind)
        m = self.model
        p = m.meta["params"]
        x = np.array([om, 0.0, 0.0, th, 0.0, tg])
        thrust = float(m.meta["aero"](x, [wind])[1])
        x[1] = thrust / p.tower_stiffness
        return x, np.array([th, p.gear_ratio * tg * om])

    def _ref_wind(self) -> float:
        if self._wind_ref is not None:
            return self._wind_ref
        return float(self.model.meta["params"].rated_wind_speed)

    def x_ref_now(self) -> np.ndarray:
        return self.reference(self._ref_wind())[0]

    def u_ref_now(self) -> np.ndarray:
        return self.reference(self._ref_wind())[1]

    # --- measurements: filtered wind ---------------------------------------------------------
    def _measure(self):
        x, xd, w = super()._measure()
        t, v = self._t_sample, float(w[0])
        if self._estimator is not None:
            guess = v if self._wind_w is None else self._wind_w
            v = float(self._estimator(x, xd[0], guess))
        if self._wind_ref is None or self._t_wind is None:
            self._wind_ref = self._wind_w = v
        else:
            h = max(t - self._t_wind, 0.0)
            for attr, tau in (("_wind_ref", self.p("reference_tau")),
                              ("_wind_w", self.p("wind_filter_tau"))):
                tau = float(tau or 0.0)
                a = 0.0 if tau <= 0 else math.exp(-h / tau)
                setattr(self, attr, a * getattr(self, attr) + (1 - a) * v)
        self._t_wind = t
        return x, xd, np.array([self._wind_w])

    # --- life cycle ---------------------------------------------------------------------------
    def _feed_pi(self) -> None:
        self._pi.set_inputs({"rotor_speed": self.inputs["rotor_speed"], "pitch": self.inputs["pitch"]})

    def init_outputs(self, t0: float) -> None:
        self._t_sample = t0
        if self._pi is not None:
            self._feed_pi()
            self._pi.init_outputs(t0)
        x, _, _ = self._measure()
        n = self.model.meta["gear_ratio"]
        self.u_now = np.clip([x[3], n * x[5] * x[0]], self.model.u_lb, self.model.u_ub)
        self._tq_cmd, self._tq_t = float(x[5]), t0
        super().init_outputs(t0)

    def step(self, t: float, h: float) -> None:
        self._t_sample = t          # the parent samples the plant at t (cosim.component)
        if self._pi is not None:    # the fallback PI tracks the plant all the time
            self._feed_pi()
            self._pi.step(t, h)
        super().step(t, h)

    def _write_outputs(self, tm, x):
        h = None if self._tq_t is None else max(tm - self._tq_t, 0.0)
        super()._write_outputs(tm, x)
        m = self.model
        p = m.meta["params"]
        om = max(x[0], 0.1 * p.rated_rotor_speed)
        tq = self.outputs["gen_power_command"] / (p.gear_ratio * om)
        tq = min(max(tq, 0.0), p.gen_torque_max)
        if h is not None:
            d = p.gen_torque_rate_max * h
            tq = min(max(tq, self._tq_cmd - d), self._tq_cmd + d)
        self._tq_cmd, self._tq_t = tq, tm
        self.outputs["gen_torque_command"] = tq
        self.outputs["rotor_speed_ref"] = float(self.x_ref_now()[0])
        self.outputs["wind_filtered"] = self._ref_wind()

    def fallback_action(self, x: np.ndarray) -> np.ndarray:
        """"pi": the baseline PI's command (pitch, and its torque as shaft power);
        "hold": the last successful plan, shifted to now; past its end, the reference u*."""
        if self._pi is not None:
            n = self.model.meta["gear_ratio"]
            return np.array([self._pi.outputs["pitch_command"],
                             n * self._pi.outputs["gen_torque_command"] * max(x[0], 0.0)])
        if self.warm is not None:
            k = int(math.floor((self.t_last - self.t_warm) / self.dt + 1e-9))
            if 0 <= k < self.N:
                return self.warm.u[k]
        return self.u_ref_now()
