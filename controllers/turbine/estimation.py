"""Turbine state and rotor-effective wind from measured signals only (equal information).

``RotorWindEKF``: the extended Kalman filter of ROSCO's wind-speed estimator (ROSCO 2.10.6,
``controller/src/ControllerBlocks.f90``, ``WindSpeedEstimator`` with ``WE_Mode = 2``, the mode
of its NREL-5MW ``DISCON.IN``): states (rotor speed Omega rad/s, turbulent wind v_t m/s, mean
wind v_m m/s), the rotor equation J dOmega/dt = M_a(Omega, theta, v_m + v_t) - N T_g as the
process model, the turbulent part a first-order process with a = pi v_m / (2 L), L = 6 R,
process noise Q = diag(1e-5, pi v_m^3 Ti^2 / L, 2^2 / 600) with Ti = 0.18, and the filtered
rotor speed as the measurement with noise R_m = 0.02 (all ROSCO's constants).  The aerodynamic
torque comes from the controller's own reduced model (its Cp table), as ROSCO's comes from its
Cp surface; one difference: the rotor pole F[0, 0] is the model's dM_a/dOmega / J at the current
estimate instead of ROSCO's table of steady-state poles (WE_FOPoles).

``TurbineStateEstimator``: the NMPC's measurement filter (``cosim.controllers.mpc.parts``) on
the measured generator speed, pitch, generator torque and tower-top fore-aft acceleration
(the inputs of ``TurbineSensors``):
- rotor speed: the measured generator speed / N, optionally through a drive-train notch
  (``notch_frequency`` rad/s, 0 = off; ``NotchFilter``), then low-pass filtered at ``speed_corner`` (rad/s,
  default 10: with the sensor noise of TurbineSensors a 0.1 s lag is enough; ROSCO's own
  F_LPFCornerFreq of 1.5708 rad/s lags 0.6 s), the same signal feeds the EKF; its rate (the
  training target of the defect network): the difference quotient of that signal;
- pitch: measured, low-pass filtered at ``pitch_corner``; pitch rate: difference quotient of it;
- generator torque: measured, low-pass filtered at ``torque_corner``;
- tower-top velocity: leaky integral of the measured acceleration (leak ``tower_leak`` rad/s,
  well below the 2.04 rad/s tower mode), its rate the measured acceleration low-pass filtered
  at ``acc_corner``; tower-top displacement: the model's thrust at the estimate / k_T low-passed
  at the leak frequency plus the leaky integral of the velocity (a complementary filter);
- the rates of the other rows from the reduced model with the last command (kinematic rows);
- wind (no wind sensor): ``wind_method = "inversion"`` (default): the v that balances the
  reduced model's rotor equation M_a(Omega, theta, v) = J dOmega/dt + N T_g with the measured
  signals above (Newton steps from the last estimate, ``cosim.controllers.turbine.nmpc.
  wind_estimator``): the fixed point that ROSCO's immersion-and-invariance estimator
  (WE_Mode = 1; Ortega, Mancilla-David and Jaramillo, Int. J. Adapt. Control Signal Process.
  27 (2013) 413-425) converges to, solved directly; ``"ekf"``: ROSCO's EKF above (on the
  NREL 5-MW in 18 m/s turbulence against the hub wind, measured with the PI: inversion error
  std 1.8 m/s, correlation 0.84; EKF 2.3 m/s, 0.67).  Both balance the rotor at the relative
  wind v - xdot_T; with ``wind_free_stream`` the estimated tower-top velocity is added back
  (the inversion is solved with it in x), so that the estimate is the free-stream v the reduced
  model's v_rel = w - xdot_T expects; off (default), the tower motion is counted twice: once in
  the estimate (lagged by the wind filter) and once in the model's v_rel.  Both start from the steady inversion
  (dOmega/dt = 0) at the first measurement.
- the flap variant's collective flap deflection and rate (no flap sensor): ``FlapObserver``, the
  model's flap row integrated open loop from the thrust at the estimate and the filtered
  tower-top acceleration (``flap_estimate = "observer"``), or the static deflection at the
  thrust at the estimate with rate 0 (``"quasi_static"``); in the wind inversion the flap rate
  is 0 unless ``wind_free_stream`` (as the tower velocity).
Every low-pass is first order, discretised exactly (a = exp(-h w_c)).  The notch is ROSCO's
(``NotchFilter`` below), so the speed the NMPC's torque law T = P / (N Omega) and the wind
inversion read is notched too.
"""
from __future__ import annotations

import math
from typing import Mapping

import casadi as ca
import numpy as np

from cosim.controllers.turbine.rotor_wind import wind_estimator
from cosim.models.reduced import ReducedModel

#: ROSCO's EKF constants (ControllerBlocks.f90, WindSpeedEstimator, WE_Mode = 2)
ROSCO_TI = 0.18
ROSCO_RM = 0.02
ROSCO_Q_OMEGA = 1e-5
ROSCO_Q_MEAN = 2.0 ** 2 / 600.0


def _lowpass(prev: float | None, value: float, h: float, corner: float) -> float:
    """One step of a first-order low-pass (corner rad/s) from ``prev`` (None: start at value)."""
    if prev is None or corner <= 0:
        return value
    a = math.exp(-h * corner)
    return a * prev + (1 - a) * value


class NotchFilter:
    """ROSCO's notch filter (ROSCO 2.10.6, ``controller/src/Filters.f90``, ``NotchFilter``):
    H(s) = (s^2 + 2 beta_num w s + w^2) / (s^2 + 2 beta_den w s + w^2), w the notch frequency
    (rad/s), discretised by the bilinear (Tustin) transform s = K (z - 1) / (z + 1), K = 2 / h,
    without pre-warping (ROSCO's coefficients nf_b2, nf_b1, nf_b0, nf_a1, nf_a0).  Gain 1 at
    s = 0 and s -> infinity, beta_num / beta_den at s = j w; ROSCO's toolbox (``controller.py``)
    tunes beta_num = 0 and beta_den = 0.25 for its tower notch.

    ``step(value, h)``: one sample with step h (s); the first sample starts the filter at rest
    at that value (ROSCO's reset); h <= 0 (a repeated sample time) returns the last output.
    """

    def __init__(self, frequency: float, beta_num: float, beta_den: float):
        self.w, self.beta_num, self.beta_den = float(frequency), float(beta_num), float(beta_den)
        self._h: float | None = None
        self._x: tuple[float, float] | None = None
        self._y = (0.0, 0.0)

    def coefficients(self, h: float) -> tuple[np.ndarray, np.ndarray]:
        """Discrete (b, a) in powers of z^-1 (a[0] = 1) for step h (s)."""
        k, w = 2.0 / h, self.w
        den = k * k + 2.0 * w * self.beta_den * k + w * w
        b = np.array([k * k + 2.0 * w * self.beta_num * k + w * w, 2.0 * (w * w - k * k),
                      k * k - 2.0 * w * self.beta_num * k + w * w]) / den
        a = np.array([den, 2.0 * (w * w - k * k), k * k - 2.0 * w * self.beta_den * k + w * w]) / den
        return b, a

    def step(self, value: float, h: float) -> float:
        if self._x is None:
            self._x = self._y = (value, value)
        if h <= 0:
            return self._y[0]
        if self._h is None or not math.isclose(h, self._h, rel_tol=1e-9):
            self._h, (self._b, self._a) = h, self.coefficients(h)
        b, a = self._b, self._a
        y = (b[0] * value + b[1] * self._x[0] + b[2] * self._x[1]
             - a[1] * self._y[0] - a[2] * self._y[1])
        self._x, self._y = (value, self._x[0]), (y, self._y[0])
        return y


class RotorWindEKF:
    """ROSCO's wind-speed EKF (module docstring) on a turbine ReducedModel's rotor equation.

    ``update(h, omega, pitch, gen_torque)``: one step of h (s) with the (filtered) measured rotor
    speed (rad/s), pitch (rad) and generator torque (N m HSS); returns the wind estimate (m/s).
    ``start(omega, wind)``: initial state (ROSCO: v_m = v_h = the initial wind, v_t = 0).
    """

    def __init__(self, model: ReducedModel):
        prm = model.params
        self.J = prm.turbine.drivetrain_inertia
        self.N = prm.gear_ratio
        self.L = 6.0 * prm.turbine.tip_radius
        om, th, tg, v = (ca.MX.sym(n) for n in ("om", "th", "tg", "v"))
        x = ca.vertcat(om, 0, 0, th, 0, tg, *([0] * (model.nx - 6)))   # flap variant: at rest
        torque = prm.aero(x, v)[0]
        self._f = ca.Function("ekf_terms", [om, th, tg, v],
                              [torque, ca.jacobian(torque, om) / self.J,
                               ca.jacobian(torque, v) / self.J])
        self.xh = np.zeros(3)
        self.P = np.diag([0.01, 0.01, 1.0])
        self.K = np.zeros(3)

    def start(self, omega: float, wind: float) -> None:
        self.xh = np.array([omega, 0.0, max(wind, 3.0)])
        self.P = np.diag([0.01, 0.01, 1.0])
        self.K = np.zeros(3)

    @property
    def wind(self) -> float:
        return float(self.xh[1] + self.xh[2])

    def update(self, h: float, omega: float, pitch: float, gen_torque: float) -> float:
        om_prev, v_t, v_m = self.xh
        v_h = v_t + v_m
        torque, a_op, b_op = (float(v) for v in self._f(omega, pitch, gen_torque, v_h))
        a = math.pi * v_m / (2.0 * self.L)
        F = np.array([[a_op, b_op, b_op],
                      [0.0, -a, -math.pi * v_t / (2.0 * self.L)],
                      [0.0, 0.0, 0.0]])
        Q = np.diag([ROSCO_Q_OMEGA, math.pi * v_m ** 3 * ROSCO_TI ** 2 / self.L, ROSCO_Q_MEAN])
        dx = np.array([(torque - self.N * gen_torque) / self.J, -a * v_t, 0.0])
        self.xh = self.xh + h * dx
        self.P = self.P + h * (F @ self.P + self.P @ F.T + Q - ROSCO_RM * np.outer(self.K, self.K))
        self.K = self.P[:, 0] / (self.P[0, 0] + ROSCO_RM)
        self.xh = self.xh + self.K * (omega - om_prev)          # ROSCO: innovation on om_r
        self.P = (np.eye(3) - np.outer(self.K, [1.0, 0.0, 0.0])) @ self.P
        self.xh[0] = max(self.xh[0], 1e-6)
        if not np.all(np.isfinite(self.xh)):
            self.start(omega, 3.0)
        return self.wind


def steady_wind(model: ReducedModel, omega: float, pitch: float, gen_torque: float,
                guess: float = 12.0) -> float:
    """Wind (m/s) at which the rotor is in equilibrium at (omega, pitch, gen_torque): the
    reduced model's M_a(omega, pitch, v) = N T_g, by Newton steps from ``guess``."""
    x = np.zeros(model.nx)        # the flap variant's flap states at rest (no effect on M_a)
    x[[0, 3, 5]] = omega, pitch, gen_torque
    return float(wind_estimator(model, newton_steps=12)(x, 0.0, guess))


class FlapObserver:
    """Collective flap (q m, qdot m/s) of the flap variant (``reduced_model(..., flap=True)``)
    from the measurements every controller gets: an internal-model (open-loop) prediction of
    the flap row of ``models/turbine/flap.py``,

        m_f qddot = gamma F(x, v) / (B cos(precone)) - (c_f + c_a) qdot - (k_f + k_cf Omega^2) q
                    - m_c a_T,

    driven by the model's thrust F at the current state estimate and wind estimate v (the
    thrust falls with qdot through eta_T: the mode's aerodynamic damping, 37 % of critical at
    0.71-0.73 Hz on the 5-MW at 15-22 m/s) and by the measured, filtered tower-top acceleration
    a_T (the tower row's coupling mass).  No flap sensor is read; the flap mode is so strongly
    damped that the prediction forgets its start within about 1 s (1 / (zeta omega)), so an
    open-loop observer converges without a correction term.  Started at the static deflection
    F / stiffness with qdot = 0; integrated by ``substeps`` semi-implicit Euler steps per sample.
    """

    def __init__(self, model: ReducedModel, substeps: int = 5):
        fm = model.params.flap
        mp = fm.modal
        x, w, a = ca.MX.sym("x", model.nx), ca.MX.sym("w", model.nw), ca.MX.sym("a")
        thrust = model.params.aero(x, w)[1]
        g_f = fm.flap_force(thrust) - fm.flap_damping * x[7] - fm.flap_stiffness(x[0]) * x[6]
        self._qdd = ca.Function("flap_acc", [x, w, a], [(g_f - mp.m_c * a) / mp.m_f])
        self._thrust = ca.Function("flap_thrust", [x, w], [thrust])
        self.fm, self.substeps = fm, int(substeps)
        self.q = self.qd = self.qdd = 0.0

    def start(self, x: np.ndarray, v: float) -> None:
        z = np.array(x, float)
        z[7] = 0.0
        self.q = float(self.fm.static_deflection(float(self._thrust(z, [v])), z[0]))
        self.qd = self.qdd = 0.0

    def step(self, h: float, x: np.ndarray, v: float, acc: float) -> None:
        """Advance over h (s) at state estimate x (nx,; its flap entries are replaced), wind v
        (m/s) and tower-top acceleration acc (m/s^2)."""
        z = np.array(x, float)
        dt = h / self.substeps
        for _ in range(self.substeps):
            z[6], z[7] = self.q, self.qd
            self.qdd = float(self._qdd(z, [v], acc))
            self.qd += dt * self.qdd
            self.q += dt * self.qd


class TurbineStateEstimator:
    """Measurement filter of the turbine NMPC on measured signals (module docstring).

    model: the NMPC's (power-controlled) turbine ReducedModel; settings: callable returning the
    controller's settings (fields speed_corner, pitch_corner, torque_corner, acc_corner,
    tower_leak in rad/s); wind: callable (t, v_estimate) -> NLP disturbance (the WindFilter);
    method: "inversion" or "ekf" (the wind estimator); defect: None or callable (x (6,), u (2,))
    -> the defect network's rotor acceleration d_net (rad/s^2): the inversion then balances the
    augmented rotor equation M_a = J (dOmega/dt - d_net) + N T_g (the adaptive reduced model's).
    """

    input_names = ("gen_speed", "pitch", "gen_torque", "tower_top_acc")

    def __init__(self, model: ReducedModel, settings, wind, method: str = "inversion",
                 defect=None):

        self.model, self.prm = model, model.params
        self._settings, self._wind = settings, wind
        self.ekf = RotorWindEKF(model) if method == "ekf" else None
        self._invert = wind_estimator(model)
        self._defect = defect
        self.flap = FlapObserver(model) if getattr(self.prm, "flap", None) is not None else None
        self.reset(0.0)

    def reset(self, t0: float) -> None:
        self._t = None
        self.wind_estimate: float | None = None
        self._f: dict[str, float | None] = dict.fromkeys(
            ("omega", "pitch", "torque", "acc", "vel", "disp", "static"))
        self._prev_omega = self._prev_pitch = None
        self._notch: NotchFilter | None = None      # built at the first sample (settings)

    def _filter(self, s, inputs: Mapping[str, float], h: float, first: bool) -> None:
        """The filtered rotor speed (notch, then low-pass), pitch, torque and tower-top
        acceleration into ``self._f`` (the notch built at the first sample)."""
        f = self._f
        om_m = inputs["gen_speed"] / self.prm.gear_ratio
        if first and s.notch_frequency > 0:
            self._notch = NotchFilter(s.notch_frequency, s.notch_beta_num, s.notch_beta_den)
        if self._notch is not None:
            om_m = self._notch.step(om_m, h)
        f["omega"] = _lowpass(f["omega"], om_m, h, s.speed_corner)
        f["pitch"] = _lowpass(f["pitch"], inputs["pitch"], h, s.pitch_corner)
        f["torque"] = _lowpass(f["torque"], inputs["gen_torque"], h, s.torque_corner)
        f["acc"] = _lowpass(f["acc"], inputs["tower_top_acc"], h, s.acc_corner)

    def _estimate_wind(self, s, inputs: Mapping[str, float], x: np.ndarray, h: float,
                       om_rate: float, u_last: np.ndarray) -> float:
        """The wind estimate (m/s) after an interval h > 0: the flap observer and the tower's
        integrated velocity and displacement advanced over it, then the EKF or the inversion of
        the rotor equation (x's flap and tower-velocity entries are set on the way)."""
        f, flap = self._f, self.flap
        if flap is not None:      # over the interval just ended, with the last wind estimate
            z = x.copy()
            z[1], z[2] = (f["static"] or 0.0) + f["disp"], f["vel"]
            if getattr(s, "flap_estimate", "observer") == "quasi_static":
                flap.start(z, self.wind_estimate)
            else:
                flap.step(h, z, self.wind_estimate, f["acc"])
            # the inversion sees the flap velocity as the tower's (free stream only)
            x[6], x[7] = flap.q, (flap.qd if s.wind_free_stream else 0.0)
        f["vel"] += h * (inputs["tower_top_acc"] - s.tower_leak * f["vel"])
        f["disp"] += h * (f["vel"] - s.tower_leak * f["disp"])
        # free stream: the rotor sees v - xdot_T, so v = (relative wind) + xdot_T
        vel = f["vel"] if s.wind_free_stream else 0.0
        if self.ekf is not None:
            return self.ekf.update(h, f["omega"], f["pitch"], f["torque"]) + vel
        d = 0.0 if self._defect is None else self._defect(
            np.r_[x[0], (f["static"] or 0.0) + f["disp"], f["vel"], x[3:]], u_last)
        x[2] = vel
        return float(self._invert(x, om_rate - d, self.wind_estimate))

    def measure(self, t: float, inputs: Mapping[str, float], u_last: np.ndarray):
        """(x (nx,), xdot (nx,), w): the estimated state, its rates and the NLP disturbance at
        t from the measured ``inputs`` (``input_names``) and the last applied control."""
        s, prm = self._settings(), self.prm
        h = 0.0 if self._t is None else max(t - self._t, 0.0)
        f = self._f
        first = f["omega"] is None
        self._filter(s, inputs, h, first)
        om_rate = 0.0 if h <= 0 else (f["omega"] - self._prev_omega) / h
        p_rate = 0.0 if h <= 0 else (f["pitch"] - self._prev_pitch) / h
        x = np.zeros(self.model.nx)
        x[[0, 3, 4, 5]] = f["omega"], f["pitch"], p_rate, f["torque"]
        flap = self.flap
        if first:
            v = steady_wind(self.model, f["omega"], f["pitch"], f["torque"])
            if self.ekf is not None:
                self.ekf.start(f["omega"], v)
            f["vel"], f["disp"] = 0.0, 0.0
            if flap is not None:
                flap.start(x, v)
                x[6] = flap.q
        elif h > 0:
            v = self._estimate_wind(s, inputs, x, h, om_rate, u_last)
        else:
            v = self.wind_estimate
        self.wind_estimate = v
        x[2] = f["vel"]
        if flap is not None:
            x[6], x[7] = flap.q, flap.qd
        static = float(prm.aero(x, [v])[1]) / prm.turbine.tower_stiffness
        f["static"] = _lowpass(f["static"], static, h, s.tower_leak)   # complementary to disp
        x[1] = f["static"] + f["disp"]
        w = self._wind(t, v)
        xd = np.array(self.model.f(x, u_last, w)).ravel()
        xd[0], xd[2] = om_rate, f["acc"]
        if flap is not None:
            xd[6], xd[7] = flap.qd, flap.qdd
        self._prev_omega, self._prev_pitch, self._t = f["omega"], f["pitch"], t
        return x, xd, w
