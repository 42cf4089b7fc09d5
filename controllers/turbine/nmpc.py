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
prediction_window 4 s, steering_window 0.2 s, grid_step 0.2 s, solver "rti", max_iter 30,
solver_options {"rti": {condense true, qpsol "daqp", guard ["pitch", "pitch_command"]},
"ipopt": {tol 1e-6, acceptable_tol 1e-4, acceptable_iter 2, mu_init 1e-3}}: real-time
iterations (one condensed Gauss-Newton QP per sample) whose plans with the pitch on a bound are
re-solved by the warm-started IPOPT rescue -- a Gauss-Newton step cannot leave the bound KKT
point below the Cp maximum, where the model's rotor acceleration rises with pitch (the
run-away of the unguarded RTI on the ECG, docs/results/speed.md) -- measured against a converged
IPOPT with benchmarks/turbine_default_seeds.py; before session 10 the default was solver "ipopt"
with those ipopt options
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

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

import cosim.models
from cosim.controllers.mpc.controller import NMPCController, NMPCSettings, parse_settings
from cosim.controllers.mpc.parts import PlanFallback
from cosim.controllers.mpc.weight_schedule import WeightSchedule, parse_weight_schedule
from cosim.controllers.turbine.nmpc_parts import (
    MeasuredStateEstimation,
    OperatingSchedule,
    PIFallback,
    PlantStateMeasurement,
    PowerToTorque,
    WindFilter,
)
from cosim.controllers.turbine.operating_table import OperatingTable, operating_reference  # noqa: F401
from cosim.controllers.turbine.power_model import power_controlled_model, turbine_params_of
from cosim.controllers.turbine.rotor_wind import RotorDefect, wind_estimator  # noqa: F401
from cosim.controllers.turbine.sensors import CHANNEL_UNITS
from cosim.core.settings import setting
from cosim.models.arrays import vector
from cosim.models.reduced import ReducedModel


@dataclass
class TurbineNMPCSettings(NMPCSettings):
    """Scenario keys of ``TurbineNMPC``: the NMPC's (turbine defaults) and the turbine's own."""

    model: str = setting("nrel5mw", doc="turbine reduced model (cosim.reduced_models)")
    prediction_window: float = setting(4.0, unit="s", min=0.0, doc="prediction horizon Tp")
    steering_window: float = setting(0.2, unit="s", min=0.0, doc="re-solve period Ts")
    grid_step: float | None = setting(0.2, unit="s", doc="NLP grid step dt")
    solver: str = setting("rti", choices=("sqp", "ipopt", "rti", "fatrop"),
                          doc="NLP solver (rti: one Gauss-Newton QP step per solve, the "
                          "pitch-bound samples by the IPOPT rescue; ipopt: the interior "
                          "point to convergence; fatrop: the explicit-stage form)")
    max_iter: int | None = setting(30, min=1, doc="iteration limit per solve")
    solver_options: dict = setting(
        {"rti": {"condense": True, "qpsol": "daqp", "guard": ["pitch", "pitch_command"]},
         "ipopt": {"tol": 1e-6, "acceptable_tol": 1e-4, "acceptable_iter": 2, "mu_init": 1e-3}},
        doc="CasADi nlpsol options: rti (condensed dense QP by daqp; guard: a plan with the "
        "pitch on a bound is re-solved by IPOPT, the real-time iteration's pitch-bound trap) "
        "and ipopt (the rescue's, or the solver's with solver = 'ipopt')")
    fallback: str = setting("pi", choices=("hold", "pi"),
                            doc="after a failed solve: the baseline PI or the last plan")
    defect_states: list[str] | None = setting(["rotor_speed", "tower_top_vel"],
                                              doc="states whose rates the network corrects")
    defect_update: str = setting("paper", choices=("paper", "rls", "nlms"),
                                 doc="how the network learns (the NMPC's default is 'rls'; the "
                                 "turbine keeps the paper's steepest descent, Eqs. 6-8, whose "
                                 "seeds criterion it was measured on)")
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
