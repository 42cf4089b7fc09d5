"""TurbineNMPC: the adaptive transcription NMPC (``cosim.controllers.mpc.controller``) applied to a wind turbine.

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

Information (``information``): what the NMPC reads.
- ``"measured"`` (default; equal information with the PI and ROSCO): the noisy measured
  generator speed, pitch, generator torque and tower-top acceleration of ``turbine_sensors``
  (cosim.controllers.turbine.sensors); the state, its rates and the rotor-effective wind are
  estimated from them (``MeasuredStateEstimation`` -> cosim.controllers.turbine.estimation:
  filtered signals, leaky integration of the acceleration, the wind from the rotor-equation
  inversion or ROSCO's EKF, ``wind_method``), and the defect network trains on those
  measured, filtered rates.
- ``"preview"``: the same, with the wind taken from the ``wind_speed`` input: a preview sensor
  (connect it through turbine_sensors, whose ``wind_delay`` / ``wind_speed_noise`` set its
  delay and noise).
- ``"plant_states"``: the paper's setting (Bottasso et al. 2006, wind-turbine section): the
  plant's own reduced states, exact ``der_*`` rates and hub-height wind input, zero delay, no
  noise; with ``wind_estimator = true`` the wind input only starts an estimator balancing the
  rotor equation with the exact acceleration.
The wind is held constant over the prediction window at its latest value, low-pass filtered
with time constant ``wind_filter_tau`` (1 s by default).

References, updated at every solve from the operating point at the low-pass filtered wind
(``reference_tau``): x* = (Omega_op, x_T,op, 0, theta_op, 0, T_op) and u* = (theta_op, N T_op
Omega_op), from ``cosim.models.turbine.operating.operating_point`` (in region 3: rated rotor speed, the
steady pitch, rated torque).  Operating points are computed on a 0.5 m/s wind grid (in setup, once per
controller) and interpolated linearly between grid nodes.

Weights are given on scaled variables (``q_scaled`` / ``r_scaled``: diagonals for x / x_scale
and u / u_scale); the parent's ``q`` / ``r`` are derived from them.  After a failed solve the window is flown by
the baseline PI (``fallback = "pi"``, default) or by the previous successful plan, shifted
(``fallback = "hold"``).

Adaptive variant: ``adaptive = true`` trains the parent's defect network on the rotor-speed and
tower-velocity rows (``defect_states``) from the rates the measurement piece gives; icing or any
other plant/model mismatch is learned on-line (see scenarios/wind_icing.toml).

Flap variant (``model = "nrel5mw_flap"`` or ``"nrel5mw_exudyn_flap"``; cosim.models.turbine.flap):
two more states, the collective blade-flap deflection and rate, estimated from the same
measurements by an open-loop internal model (``estimation.FlapObserver``; ``flap_estimate =
"quasi_static"``: the static deflection at the estimated thrust, rate 0); the schedule's
reference adds their static values (deflection at the operating thrust, rate 0); ``q_scaled``
may keep its 6 values (weight 0 on the flap states); x_scale 1 m and 1 m/s; no bounds on them;
the defect network takes them as inputs (their rates are the observer's, not learnt).  Not with
``information = "plant_states"`` (the plant has no such outputs).

Composition: ``TurbineNMPC`` is the generic ``NMPCController`` given four pieces (no method of it
is overridden): ``OperatingSchedule`` (reference), ``MeasuredStateEstimation`` or
``PlantStateMeasurement`` with a ``WindFilter`` (measurement), ``PIFallback`` or ``PlanFallback`` (fallback), ``PowerToTorque``
(actuation: torque command from the power command, extra outputs).

Settings (``TurbineNMPCSettings``): every ``NMPCSettings`` key (defaults changed: model "nrel5mw",
prediction_window 4 s, steering_window 0.2 s, grid_step 0.2 s, solver "ipopt", max_iter 30,
solver_options {"ipopt": {tol 1e-6, acceptable_tol 1e-4, acceptable_iter 2, mu_init 1e-3}}
(warm-started interior point: no failure in the measured runs; sqpmethod with qrqp was 3x
faster per median solve but had rare 1-4 s solves and failures; the fast paths are
``jit = true, warm_start = "primal-dual"`` -- the same NLP and IPOPT, compiled functions and
shifted multipliers --, ``solver = "fatrop"`` (with ``jit = true``) -- the same NLP in
explicit-stage form, cosim.controllers.mpc.stage_problem -- and ``solver = "rti"``, real-time
iterations (fastest with ``jit = true`` and solver_options {"rti": {"condense": true, "qpsol":
"daqp"}}: a dense QP in the controls), see benchmarks/turbine_nmpc_rtf.py; the adaptive NLP has
several local optima (the defect network; benchmarks/turbine_nmpc_optima.py), converged to the
same optimum at every sample (solver_options
{"ipopt": {tol 1e-10, acceptable_iter 0}}, max_iter 200) the jit + primal-dual path reproduces
IPOPT's closed loop to 1e-9 rad/s on the ECG and with adaptive = false; the adaptive turbulent
closed loop amplifies any difference, so there two converged solvers part), fallback "pi",
defect_states (rotor_speed, tower_top_vel)), plus power_max (W, None = rated shaft power),
q_scaled (6, or 8 with the flap variant), r_scaled (2), weight_schedule (None; below), reference_tau (s, default 5), wind_filter_tau (s, default 1; 0 = the
raw hub-height wind).  The default weights keep the power near its bound
(r on power 1e3 against 1e4 on the rotor speed, both scaled) so the speed is regulated by pitch.
and the information keys (information, wind_method, speed_corner, notch_frequency,
notch_beta_num, notch_beta_den, pitch_corner, torque_corner, acc_corner, tower_leak,
wind_free_stream, flap_estimate, wind_defect).

Gain-scheduled weights (``weight_schedule``, default None: constant ``q_scaled``): e.g.
``{variable = "wind", points = [15, 18, 22], pitch_rate = [1, 3, 10]}`` interpolates the scaled
pitch-rate weight linearly in the wind, clamped outside the points, the other entries at
``q_scaled``; or ``q_scaled = [[6 values], ...]`` one row per point.  ``variable = "wind"``: the
references' wind (the wind estimate low-passed with ``reference_tau``, the same wind that
schedules the operating point, so weights and references move together and slowly);
``"pitch"``: the estimated pitch (deg; ROSCO's scheduling variable).  Both come from the
measurements every controller gets.  The weights are an NLP parameter (every solver path;
the NLP is built and compiled once; the jit cache key is the NLP with the parameter).
metrics() then also gives q_scaled_mean_<state>.

Wind inversion and the defect network (``wind_defect``): with ``wind_defect = true`` the
inversion balances the adaptive model's rotor equation, M_a(v) = J (dOmega/dt - d_net) + N T_g
(``RotorDefect``).  It is off by default because, with the wind estimated from the rotor
equation, a rotor-torque defect and a wind change are not separately identifiable: the network's
rotor-row target xdot - f(x, u, v_hat) is then d_net itself (up to the wind filter's lag), so
the pair (v_hat, d_net) drifts along the unobservable direction (measured on wind_icing: v_hat
16 -> 10 m/s within 40 s on the clean plant); with the reduced model's inversion the target is ~0
instead and the rotor row learns nothing.  With the sensors of turbine_sensors (no
low-frequency thrust measurement: the tower displacement is the model's thrust / k_T), only a
wind measurement (``information = "preview"`` or ``"plant_states"``) makes a quasi-steady
rotor defect observable.
Inputs: measured: gen_speed (rad/s HSS), pitch (rad), gen_torque (N m HSS), tower_top_acc
(m/s^2) (+ wind_speed for preview); plant_states: the six states, der_<state>, wind_speed.
Outputs: pitch_command (rad), gen_torque_command (N m HSS), gen_power_command (W),
rotor_speed_ref (rad/s), wind_filtered (m/s), solve_time_ms, prediction_error.
metrics(): the parent's (n_solves, solver_failures, solve_time_median_ms, solve_time_p95_ms,
prediction_error_first/_last, training_loss_first/_last, mean_iterations).
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Callable

import casadi as ca
import numpy as np

from cosim.models.arrays import vector
from cosim.controllers.mpc.controller import NMPCController, NMPCSettings, parse_settings
from cosim.controllers.mpc.parts import (Fallback, FallbackContext, PlanFallback,
                                          StateMeasurement)
from cosim.models.reduced import ReducedModel
from cosim.models.turbine.operating import OperatingPoints
from cosim.models.turbine.reduced import TurbineModelParams
from cosim.controllers.turbine.sensors import CHANNEL_UNITS
from cosim.controllers.mpc.weight_schedule import WeightSchedule, parse_weight_schedule
from cosim.settings import setting

#: wind-speed grid step of the operating-point table (m/s)
OP_GRID = 0.5
#: wind range of the operating-point table (m/s)
OP_RANGE = (3.0, 30.0)


class OperatingTable:
    """(rotor speed rad/s, pitch rad, gen torque N m HSS) of ``OperatingPoints`` on a 0.5 m/s
    wind grid, linearly interpolated between nodes (exact on them); wind clipped to 3-30 m/s.
    Nodes are computed on first use, or all at once by ``fill()`` (cached on disk by content)."""

    def __init__(self, turbine: str):
        self._points: OperatingPoints | None = None
        self.turbine = turbine
        self._nodes: dict[float, tuple[float, float, float]] = {}

    def _node(self, wind: float) -> tuple[float, float, float]:
        if wind not in self._nodes:
            if self._points is None:
                self._points = OperatingPoints(self.turbine)
            op = self._points(wind)
            self._nodes[wind] = (op["rotor_speed"], op["pitch"], op["gen_torque"])
        return self._nodes[wind]

    def fill(self) -> None:
        """Every node, read from the cache file ``table_cache_path()`` when it exists (the
        nodes were computed by this code from these turbine parameters), else computed (about
        55 steady BEM balances, seconds) and written there."""
        path = self.table_cache_path()
        try:
            self._nodes.update({float(v): tuple(n) for v, n in json.loads(path.read_text())})
        except (OSError, ValueError, TypeError):
            pass
        missing = [round(k * OP_GRID, 6) for k in range(round(OP_RANGE[0] / OP_GRID),
                                                         round(OP_RANGE[1] / OP_GRID) + 1)
                   if round(k * OP_GRID, 6) not in self._nodes]
        for v in missing:
            self._node(v)
        if missing:
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
                tmp = path.with_suffix(f".{os.getpid()}.tmp")
                tmp.write_text(json.dumps(sorted(self._nodes.items())))
                os.replace(tmp, path)        # atomic: a concurrent run reads whole files only
            except OSError:                  # a read-only cache: computed again next time
                pass

    def table_cache_path(self) -> Path:
        """operating-<sha256>.json in ``jit_cache_dir()``: the digest of the turbine's parameters
        (every field, arrays by their bytes), the grid, and the source of the modules that
        compute the nodes (steady BEM, operating points), so that a change to either is a new
        file."""
        from cosim.controllers.mpc.jit import jit_cache_dir
        from cosim.models.turbine import bem, operating
        from cosim.models.turbine.params import turbine_params

        h = hashlib.sha256()
        _digest(h, turbine_params(self.turbine))
        h.update(repr((OP_GRID, OP_RANGE)).encode())
        for mod in (bem, operating):
            h.update(Path(mod.__file__).read_bytes())
        return jit_cache_dir() / f"operating-{self.turbine}-{h.hexdigest()[:32]}.json"

    def __call__(self, wind: float) -> tuple[float, float, float]:
        v = min(max(float(wind), OP_RANGE[0]), OP_RANGE[1])
        k = math.floor(v / OP_GRID + 1e-9)
        v0 = k * OP_GRID
        a = (v - v0) / OP_GRID
        lo = self._node(round(v0, 6))
        if a < 1e-9:
            return lo
        hi = self._node(round(v0 + OP_GRID, 6))
        return tuple((1 - a) * l + a * h for l, h in zip(lo, hi))


def _digest(h, obj) -> None:
    """Feed ``obj`` (dataclasses, arrays, sequences, dicts, scalars) into the hash ``h``."""
    if dataclasses.is_dataclass(obj):
        h.update(type(obj).__name__.encode())
        for f in dataclasses.fields(obj):
            h.update(f.name.encode())
            _digest(h, getattr(obj, f.name))
    elif isinstance(obj, np.ndarray):
        h.update(f"{obj.dtype}{obj.shape}".encode())
        h.update(np.ascontiguousarray(obj).tobytes())
    elif isinstance(obj, (list, tuple)):
        h.update(f"{type(obj).__name__}{len(obj)}".encode())
        for o in obj:
            _digest(h, o)
    elif isinstance(obj, dict):
        for k in sorted(obj, key=repr):
            h.update(repr(k).encode())
            _digest(h, obj[k])
    else:
        h.update(repr(obj).encode())


def operating_reference(turbine: str, wind: float) -> tuple[float, float, float]:
    """(rotor speed rad/s, pitch rad, gen torque N m HSS) at ``wind`` (m/s), interpolated on
    the 0.5 m/s grid of ``OperatingTable`` (build one of those for many calls)."""
    return OperatingTable(turbine)(wind)


def turbine_params_of(model: ReducedModel) -> TurbineModelParams:
    """The model's TurbineModelParams; ValueError when it is not a turbine reduced model."""
    if not isinstance(model.params, TurbineModelParams):
        raise ValueError(f"model '{model.name}' is not a turbine reduced model")
    return model.params


def power_controlled_model(base: ReducedModel, power_max: float | None = None) -> ReducedModel:
    """``base`` (a turbine ReducedModel) with controls (pitch_command rad, gen_power_command W):
    T_c = P_c / (N max(Omega, 0.1 Omega*)).  power_max default: rated shaft power P_e / eta."""
    prm = turbine_params_of(base)
    n, om_r, p_rated = prm.gear_ratio, prm.rated_rotor_speed, prm.rated_shaft_power
    pmax = p_rated if power_max is None else float(power_max)
    x = ca.MX.sym("x", base.nx)
    u = ca.MX.sym("u", base.nu)
    w = ca.MX.sym("w", base.nw)
    tg_c = u[1] / (n * ca.fmax(x[0], 0.1 * om_r))
    f = ca.Function(f"{base.name}_power_ctrl", [x, u, w], [base.f(x, ca.vertcat(u[0], tg_c), w)],
                    ["x", "u", "w"], ["xdot"])
    dp = n * om_r * prm.turbine.gen_torque_rate_max
    return ReducedModel(
        name=f"{base.name}_power", state_names=base.state_names,
        control_names=("pitch_command", "gen_power_command"),
        disturbance_names=base.disturbance_names, f=f,
        x_lb=base.x_lb, x_ub=base.x_ub,
        u_lb=np.array([base.u_lb[0], 0.0]), u_ub=np.array([base.u_ub[0], pmax]),
        du_lb=np.array([base.du_lb[0], -dp]), du_ub=np.array([base.du_ub[0], dp]),
        x_scale=base.x_scale, u_scale=np.array([base.u_scale[0], p_rated]),
        params=replace(prm, power_max=pmax),
        units={**{k: u for k, u in base.units.items() if k != "gen_torque_command"},
               "gen_power_command": "W"})


def wind_estimator(model: ReducedModel, newton_steps: int = 4) -> ca.Function:
    """Function (x (6,), rotor acceleration (rad/s^2), guess (m/s)) -> rotor-effective wind
    (m/s): the v that balances the reduced model's rotor equation
    M_a(Omega, theta, v - xdot_T) = J dOmega/dt + N T_g, by ``newton_steps`` Newton steps from the
    guess (steps limited to +-3 m/s, +3 m/s where dM_a/dv <= 0; the result clipped to 3-40 m/s)."""
    prm = turbine_params_of(model)
    x = ca.MX.sym("x", model.nx)
    acc = ca.MX.sym("acc")
    v = ca.MX.sym("v")
    target = prm.turbine.drivetrain_inertia * acc + prm.gear_ratio * x[5]
    r = prm.aero(x, v)[0] - target
    newton = ca.Function("newton", [x, acc, v], [r, ca.jacobian(r, v)])
    vk = v
    for _ in range(newton_steps):
        rk, dk = newton(x, acc, vk)
        # the physical branch is the one where the torque grows with the wind; below it (the
        # clipped high-TSR end of the table at large pitch) the torque falls with the wind and
        # Newton would walk down: step up by 3 m/s instead
        step = ca.if_else(dk > 1.0, rk / dk, -3.0)
        vk = ca.fmin(ca.fmax(vk - ca.fmin(ca.fmax(step, -3.0), 3.0), 3.0), 40.0)
    return ca.Function("wind_estimator", [x, acc, v], [vk])


class RotorDefect:
    """The defect network's learnt rotor acceleration d_net (rad/s^2) at (x, u): the term that
    makes the adaptive reduced model's rotor equation J dOmega/dt = M_a(Omega, theta, v) -
    N T_g + J d_net, so that the wind inversion balances the augmented model (pass
    dOmega/dt - d_net as the acceleration to ``wind_estimator``; with learning off, or before
    the network exists, d_net = 0 and the inversion is the reduced model's).

    model: the NMPC's ReducedModel; network: callable returning (DefectNetwork or None, its
    current parameters p_m or None).  The network's rate inputs are the kinematic rows'
    f(x, u, w), which do not depend on the wind (``w`` only fills the call); 0 when the rotor
    speed is not among its defect states.
    """

    def __init__(self, model: ReducedModel, network: Callable[[], tuple[Any, Any]]):
        self.model, self._network = model, network

    def __call__(self, x: np.ndarray, u: np.ndarray, w: np.ndarray | None = None) -> float:
        net, p_m = self._network()
        if net is None or p_m is None or 0 not in net.defect_idx:
            return 0.0
        w = np.zeros(self.model.nw) if w is None else w
        xdot = np.array(self.model.f(x, u, w)).ravel()
        i = np.concatenate([xdot[list(net.xdot_idx)], x, u])
        return float(net.predict(i, p_m)[net.defect_idx.index(0)])


# --- the injected pieces ------------------------------------------------------------------------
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
        from cosim.controllers.turbine.estimation import TurbineStateEstimator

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
        from cosim.controllers.turbine.pi import TurbinePI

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


@dataclass
class TurbineNMPCSettings(NMPCSettings):
    """Scenario keys of ``TurbineNMPC``: the NMPC's (turbine defaults) and the turbine's own."""

    model: str = setting("nrel5mw", doc="turbine reduced model (cosim.reduced_models)")
    prediction_window: float = setting(4.0, unit="s", min=0.0, doc="prediction horizon Tp")
    steering_window: float = setting(0.2, unit="s", min=0.0, doc="re-solve period Ts")
    grid_step: float | None = setting(0.2, unit="s", doc="NLP grid step dt")
    solver: str = setting("ipopt", choices=("sqp", "ipopt", "rti", "fatrop"),
                          doc="NLP solver (rti: one Gauss-Newton QP step per solve; fatrop: "
                          "the explicit-stage form)")
    max_iter: int | None = setting(30, min=1, doc="iteration limit per solve")
    solver_options: dict = setting(
        {"ipopt": {"tol": 1e-6, "acceptable_tol": 1e-4, "acceptable_iter": 2, "mu_init": 1e-3}},
        doc="CasADi nlpsol options (warm-started interior point)")
    fallback: str = setting("pi", choices=("hold", "pi"),
                            doc="after a failed solve: the baseline PI or the last plan")
    defect_states: list[str] | None = setting(["rotor_speed", "tower_top_vel"],
                                              doc="states whose rates the network corrects")
    power_max: float | None = setting(None, unit="W", min=0.0,
                                      doc="shaft-power bound (None: rated shaft power)")
    q_scaled: list[float] = setting([1.0e4, 0.0, 1.0, 0.0, 1.0, 0.0],
                                    doc="diagonal of Q on x / x_scale (6 values; a model with "
                                    "flap states: 8, or 6 and weight 0 on the flap states)")
    r_scaled: list[float] = setting([0.1, 1000.0], doc="diagonal of R on u / u_scale (2 values)")
    weight_schedule: dict | None = setting(
        None, doc="gain-scheduled q_scaled: {variable = 'wind' (m/s, the references' filtered "
        "wind) | 'pitch' (deg, the estimated pitch), points = [...], and per-state lists "
        "(e.g. pitch_rate = [...]) or q_scaled = [[6 values] per point]}, linear and clamped "
        "(cosim.controllers.mpc.weight_schedule; None: constant q_scaled)")
    reference_tau: float = setting(5.0, unit="s", min=0.0,
                                   doc="low-pass time constant of the references' wind")
    wind_filter_tau: float = setting(1.0, unit="s", min=0.0,
                                     doc="low-pass time constant of the NLP's wind (0: raw)")
    wind_estimator: bool = setting(False, doc="plant_states only: estimate the rotor-effective "
                                   "wind from the rotor equation instead of the wind input")
    information: str = setting("measured", choices=("measured", "preview", "plant_states"),
                               doc="what the NMPC reads: measured signals (TurbineSensors), the "
                               "same plus a preview wind sensor, or the plant's exact states")
    speed_corner: float = setting(10.0, unit="rad/s", min=0.0, doc="low-pass corner of the "
                                  "measured generator speed")
    notch_frequency: float = setting(0.0, unit="rad/s", min=0.0, doc="drive-train notch on the "
                                     "measured generator speed before the low-pass (ROSCO's "
                                     "F_NotchFreqs; 0: off)")
    notch_beta_num: float = setting(0.0, min=0.0, doc="notch numerator damping (ROSCO's "
                                    "F_NotchBetaNum: depth)")
    notch_beta_den: float = setting(0.25, min=0.0, doc="notch denominator damping (ROSCO's "
                                    "F_NotchBetaDen: width)")
    pitch_corner: float = setting(6.0, unit="rad/s", min=0.0, doc="low-pass corner of the "
                                  "measured pitch")
    torque_corner: float = setting(10.0, unit="rad/s", min=0.0, doc="low-pass corner of the "
                                   "measured generator torque")
    acc_corner: float = setting(10.0, unit="rad/s", min=0.0, doc="low-pass corner of the "
                                "measured tower-top acceleration")
    wind_method: str = setting("inversion", choices=("inversion", "ekf"), doc="measured: the "
                               "rotor-effective wind estimator (cosim.controllers.turbine.estimation)")
    tower_leak: float = setting(0.1, unit="rad/s", min=0.0, doc="leak of the integrators "
                                "giving tower-top velocity and displacement")
    wind_free_stream: bool = setting(False, doc="measured: estimate the free-stream wind "
                                     "(the rotor's relative wind plus the estimated tower-top "
                                     "velocity), the w of the model's v_rel = w - xdot_T; off: "
                                     "the relative wind (tower motion counted twice)")
    flap_estimate: str = setting("observer", choices=("observer", "quasi_static"), doc="flap "
                                 "variant: its flap states from the open-loop internal model, or "
                                 "the static deflection at the estimated thrust with rate 0")
    wind_defect: bool = setting(False, doc="measured, inversion: balance the augmented rotor "
                                "equation (reduced model + the network's rotor defect); off by "
                                "default: the two are not separately identifiable (README, icing)")


#: scheduling variables of ``weight_schedule``: "wind" (m/s), "pitch" (deg)
SCHEDULE_VARIABLES = ("wind", "pitch")


def weight_schedule(name: str, s: TurbineNMPCSettings, model: ReducedModel,
                    wind: WindFilter) -> WeightSchedule:
    """The ``WeightSchedule`` of the ``weight_schedule`` setting: q_scaled interpolated in
    ``variable`` ("wind": the references' low-passed wind estimate, ``reference_tau``, m/s, the
    rated wind before the first sample; "pitch": the estimated pitch state, deg), returned as
    the diagonal of Q in model units (q_scaled / x_scale^2).  ValueError on a bad schedule."""
    if s.q is not None:
        raise ValueError(f"component '{name}': weight_schedule schedules q_scaled; leave q unset")
    try:
        variable, points, table = parse_weight_schedule(
            s.weight_schedule, model.state_names, vector(s.q_scaled, model.nx, "q_scaled"),
            SCHEDULE_VARIABLES)
    except ValueError as exc:
        raise ValueError(f"component '{name}': {exc}") from None
    rated = float(turbine_params_of(model).turbine.rated_wind_speed)
    if variable == "wind":
        read = lambda t, x: rated if wind.reference_wind is None else wind.reference_wind  # noqa: E731
    else:
        read = lambda t, x: math.degrees(float(x[3]))  # noqa: E731
    return WeightSchedule(points, table / np.asarray(model.x_scale, float) ** 2, variable, read)


class TurbineNMPC(NMPCController):
    """Adaptive NMPC of collective pitch and generator torque; see the module docstring.

    The generic ``NMPCController`` with the turbine's pieces injected; ``schedule.at(wind)``
    gives the references at a wind speed.
    """

    Settings = TurbineNMPCSettings

    def __init__(self, name: str, **parameters: Any):
        import cosim.models

        s = parse_settings(self.Settings, name, parameters)
        base = cosim.models.reduced_model(s.model, **dict(s.model_parameters))
        try:
            model = power_controlled_model(base, s.power_max)
        except ValueError as exc:
            raise ValueError(f"component '{name}': {exc}") from None
        params = dict(parameters)
        q_scaled = list(s.q_scaled)
        if model.params.flap is not None:
            if s.information == "plant_states":
                raise ValueError(f"component '{name}': model '{s.model}' has flap states, which "
                                 "the plant does not output; use information = 'measured' or "
                                 "'preview'")
            if len(q_scaled) == 6:    # the 6-state weights: no weight on the flap states
                s = replace(s, q_scaled=q_scaled + [0.0, 0.0])
        for key, n, scale in (("q_scaled", model.nx, model.x_scale),
                              ("r_scaled", model.nu, model.u_scale)):
            try:
                v = vector(getattr(s, key), n, key)
            except ValueError as exc:
                raise ValueError(f"component '{name}': {exc}") from None
            if getattr(s, key[0]) is None:
                params[key[0]] = list(v / scale ** 2)
        wind = WindFilter(lambda: self.settings)
        weights = None
        if s.weight_schedule is not None:
            weights = weight_schedule(name, s, model, wind)
        if s.information == "plant_states":
            measurement = PlantStateMeasurement(model, wind, estimator=s.wind_estimator)
        else:
            network = lambda: (getattr(self, "net", None), getattr(self, "p_m", None))  # noqa: E731
            measurement = MeasuredStateEstimation(model, lambda: self.settings, wind,
                                                  preview=s.information == "preview",
                                                  method=s.wind_method,
                                                  defect=RotorDefect(model, network)
                                                  if s.wind_defect else None)
        schedule = OperatingSchedule(model, base.name, lambda: wind.reference_wind)
        fallback = (PIFallback(f"{name}_pi", base.name, model.params.gear_ratio)
                    if s.fallback == "pi" else PlanFallback())
        super().__init__(name, reduced_model=model, schedule=schedule, measurement=measurement,
                         fallback_policy=fallback, actuation=PowerToTorque(model, schedule),
                         weights=weights, **params)
        # measured channels in: the sensors' units (the outputs' come from the model and actuation)
        self.units.update({k: u for k, u in CHANNEL_UNITS.items() if k in self.inputs})
