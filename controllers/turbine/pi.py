"""Baseline variable-speed, variable-pitch wind-turbine controller (Jonkman et al. 2009).

Jonkman, Butterfield, Musial, Scott, "Definition of a 5-MW Reference Wind Turbine for Offshore
System Development", NREL/TP-500-38060 (2009), chapter 7 and table 7-2, and the baseline
Bladed-style DISCON routine published with it.  Structure (per step of length h):

1. generator-speed low-pass filter, single pole, corner 0.25 Hz (1.570796 rad/s):
   Omega_f <- (1 - a) Omega + a Omega_f, a = exp(-h w_c);
2. generator torque from Omega_f: region 1 (0 below cut-in), 1.5 (linear ramp), 2
   (K Omega^2), 2.5 (linear, induction-generator-like slope to rated), 3 (constant power
   T = P_0 / Omega_f, or constant torque P_0 / Omega_ref); region 3 also whenever the pitch
   command is above VS_Rgn3MP; torque clipped to T_max and rate-limited;
3. collective pitch: gain-scheduled PI on the speed error e = Omega_f - Omega_ref,
   GK = 1 / (1 + theta / theta_K), theta = last pitch command; integrator clamped so that the
   integral term stays inside the pitch limits (anti-windup); command clipped to the pitch
   limits and rate-limited (8 deg/s), rate referred to the last command or measured pitch.

All speeds HSS rad/s, torques HSS N m, angles rad inside; the gain law of section 7.4
K_P = 2 I Omega_0 zeta omega_n / (N (-dP/dtheta)), K_I = I Omega_0 omega_n^2 / (N (-dP/dtheta))
is ``pi_gains``.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, replace

from cosim.core.component import PythonComponent
from cosim.core.settings import setting

RPM = 2.0 * math.pi / 60.0


@dataclass(frozen=True)
class BaselinePIParams:
    """Settings of the baseline controller (HSS quantities, SI units)."""

    corner_freq: float        # rad/s, speed filter corner
    kp0: float                # s, pitch proportional gain at theta = 0 (rad per rad/s HSS)
    ki0: float                # -, pitch integral gain at theta = 0
    theta_k: float            # rad, pitch at which the sensitivity doubles (GK = 1/2)
    ref_gen_speed: float      # rad/s, pitch-controller reference (rated generator speed)
    pitch_min: float          # rad
    pitch_max: float          # rad
    max_pitch_rate: float     # rad/s
    cut_in_speed: float       # rad/s, VS_CtInSp (region 1 -> 1.5)
    region2_speed: float      # rad/s, VS_Rgn2Sp (region 1.5 -> 2)
    region2_k: float          # N m / (rad/s)^2, VS_Rgn2K
    rated_torque_speed: float  # rad/s, VS_RtGnSp (start of region 3 in the torque law)
    rated_power: float        # W, mechanical, VS_RtPwr
    region3_min_pitch: float  # rad, VS_Rgn3MP
    slip_percent: float       # %, VS_SlPc (region 2.5 slope)
    max_torque: float         # N m, VS_MaxTq
    max_torque_rate: float    # N m / s, VS_MaxRat
    gearbox_ratio: float      # -, N

    # --- derived torque-law constants (Jonkman's DISCON formulas) ---------------------------
    @property
    def sync_speed(self) -> float:
        """VS_SySp = VS_RtGnSp / (1 + 0.01 VS_SlPc)."""
        return self.rated_torque_speed / (1.0 + 0.01 * self.slip_percent)

    @property
    def slope15(self) -> float:
        """VS_Slope15 = K VS_Rgn2Sp^2 / (VS_Rgn2Sp - VS_CtInSp)."""
        return self.region2_k * self.region2_speed**2 / (self.region2_speed - self.cut_in_speed)

    @property
    def slope25(self) -> float:
        """VS_Slope25 = (VS_RtPwr / VS_RtGnSp) / (VS_RtGnSp - VS_SySp)."""
        return (self.rated_power / self.rated_torque_speed) / (self.rated_torque_speed - self.sync_speed)

    @property
    def transition_speed(self) -> float:
        """VS_TrGnSp: where K Omega^2 meets the region-2.5 line."""
        s25, k = self.slope25, self.region2_k
        if k == 0.0:
            return self.sync_speed
        return (s25 - math.sqrt(s25 * (s25 - 4.0 * k * self.sync_speed))) / (2.0 * k)


def pi_gains(inertia: float, rotor_speed: float, gearbox_ratio: float, dp_dtheta: float,
             omega_n: float = 0.6, zeta: float = 0.7) -> tuple[float, float]:
    """Pitch PI gains at theta = 0 from the single-DOF drivetrain model (Jonkman 2009, 7.4).

    inertia: drivetrain inertia cast to the LSS [kg m^2]; rotor_speed: rated rotor speed
    [rad/s]; dp_dtheta: aerodynamic power sensitivity at theta = 0 [W/rad] (negative).
    Returns (K_P [s], K_I [-]) acting on the HSS speed error.
    """
    if dp_dtheta >= 0:
        raise ValueError("dp_dtheta must be negative (power falls as pitch rises)")
    den = gearbox_ratio * (-dp_dtheta)
    return (2.0 * inertia * rotor_speed * zeta * omega_n / den,
            inertia * rotor_speed * omega_n**2 / den)


# NREL 5-MW: numbers of Jonkman et al. 2009 table 7-2 and the baseline DISCON routine
# (CornerFreq 1.570796 rad/s, PC_KP 0.01882681 s, PC_KI 0.008068634, PC_KK 0.1099965 rad
# = 6.302336 deg, PC_RefSpd 122.9096 rad/s = 1173.7 rpm, PC_MaxRat 0.1396263 rad/s = 8 deg/s,
# PC_MaxPit 1.570796 rad, VS_CtInSp 70.16224 rad/s = 670 rpm, VS_Rgn2Sp 91.21091 rad/s =
# 871 rpm, VS_Rgn2K 2.332287 N m/(rad/s)^2 = 0.0255764 N m/rpm^2, VS_RtGnSp 121.6805 rad/s
# = 99 % of rated, VS_RtPwr 5296610 W, VS_Rgn3MP 0.01745329 rad, VS_SlPc 10 %, VS_MaxTq
# 47402.91 N m, VS_MaxRat 15000 N m/s; gearbox 97).
NREL5MW = BaselinePIParams(
    corner_freq=1.570796, kp0=0.01882681, ki0=0.008068634, theta_k=math.radians(6.302336),
    ref_gen_speed=122.9096, pitch_min=0.0, pitch_max=1.570796, max_pitch_rate=0.1396263,
    cut_in_speed=70.16224, region2_speed=91.21091, region2_k=2.332287,
    rated_torque_speed=121.6805, rated_power=5296610.0, region3_min_pitch=0.01745329,
    slip_percent=10.0, max_torque=47402.91, max_torque_rate=15000.0, gearbox_ratio=97.0,
)
#: NREL 5-MW drivetrain inertia cast to the LSS used in the gain law (Jonkman 2009, 7.4:
#: 43,784,725 kg m^2 = rotor + 97^2 x 534.116 generator); dP/dtheta(0) = -25.52e6 W/rad.
NREL5MW_GAIN_DATA = {"inertia": 43784725.0, "rotor_speed": 12.1 * RPM, "gearbox_ratio": 97.0,
                     "dp_dtheta": -25.52e6}


#: WindPACT 1.5 MW numbers computed from the project's WindPACT rotor (cosim.models.turbine, blade
#: scaled from the 5-MW; steady BEM) by ``pitch_sensitivity("windpact15")`` and
#: ``optimal_region2_k("windpact15")`` (tests/controllers/test_turbine_pi.py recomputes them).  The same two
#: procedures on the 5-MW give dP/dtheta(0) = -23.75e6 W/rad, theta_K = 5.50 deg (published
#: -25.52e6, 6.302336) and K = 2.235 N m/(rad/s)^2 (published 2.332287).
WINDPACT15_GAIN_DATA = {"dp_dtheta": -6.481e6, "theta_k_deg": 5.8334, "region2_k": 0.15404}


def _windpact15() -> BaselinePIParams:
    """WindPACT 1.5 MW with the 5-MW tuning law (omega_n = 0.6 rad/s, zeta = 0.7).

    Published data (REFERENCES.md section 3; WISDEM/Ref_Turbines WindPACT, FAST CertTest 13):
    gearbox 87.965, rated generator speed 1800 rpm (rotor 20.463 rpm), rated generator torque
    8376.58 N m, rotor inertia 2,962,444 kg m^2 (blades + hub, as in cosim.models.turbine.params),
    generator 56.442 kg m^2.  Computed (WINDPACT15_GAIN_DATA): dP/dtheta(0), theta_K and the
    region-2 K.  ASSUMPTIONS (no public WindPACT baseline DISCON was available): speeds of
    regions 1 / 1.5 and VS_RtGnSp at the 5-MW's fractions of rated speed (670, 871 and
    1161.96 of 1173.7 rpm), max torque 1.1 x rated, torque rate 15000 N m/s x the rated-torque
    ratio, pitch 0-90 deg at 8 deg/s, 10 % slip in region 2.5.
    """
    n = 87.965
    w_rated = 1800.0 * RPM
    t_rated = 8376.58
    p_rated = t_rated * w_rated
    inertia = 2962444.0 + 56.442 * n**2
    kp, ki = pi_gains(inertia, 20.463 * RPM, n, WINDPACT15_GAIN_DATA["dp_dtheta"])
    frac = lambda x: x / NREL5MW.ref_gen_speed * w_rated  # noqa: E731
    return replace(
        NREL5MW, kp0=kp, ki0=ki, theta_k=math.radians(WINDPACT15_GAIN_DATA["theta_k_deg"]),
        ref_gen_speed=w_rated, cut_in_speed=frac(NREL5MW.cut_in_speed),
        region2_speed=frac(NREL5MW.region2_speed), region2_k=WINDPACT15_GAIN_DATA["region2_k"],
        rated_torque_speed=frac(NREL5MW.rated_torque_speed), rated_power=p_rated,
        max_torque=1.1 * t_rated, max_torque_rate=15000.0 * t_rated / 43093.55, gearbox_ratio=n)


def pitch_sensitivity(turbine: str, wind_speeds=None, d_theta: float = 0.002):
    """Jonkman's (2009, 7.4) region-3 pitch sensitivity from the project's steady BEM rotor.

    At each wind speed (default: rated to 25 m/s) the pitch theta_op that gives rated
    mechanical power at rated rotor speed is found; dP/dtheta is then taken with the induced
    velocities frozen (frozen wake, as in a FAST linearisation) by a central difference of
    +-d_theta [rad]; a straight line dP/dtheta = a + b theta fitted through the points gives
    dP/dtheta(0) = a [W/rad] and theta_K = a / b [rad] (the pitch where it doubles).
    Returns (a, theta_K, rows) with rows (wind m/s, theta_op rad, dP/dtheta W/rad).
    """
    import numpy as np
    from scipy.optimize import brentq

    from cosim.models.turbine.bem import SteadyRotor  # lazy: pulls casadi, numpy
    from cosim.models.turbine.params import turbine_params  # lazy: pulls casadi, numpy

    p = turbine_params(turbine)
    rotor = SteadyRotor(p)
    w = p.rated_rotor_speed
    power = p.rated_gen_torque * p.gear_ratio * w
    if wind_speeds is None:
        wind_speeds = [p.rated_wind_speed] + list(np.arange(12.0, 25.01, 1.0))
    rows = []
    for v in wind_speeds:
        f = lambda th: rotor(v, w, th)["power"] - power  # noqa: E731
        th = 0.0 if f(0.0) < 0 else brentq(f, 0.0, 0.7, xtol=1e-6)
        r = rotor(v, w, th)
        q = lambda t: float(rotor.qs(r["u_n"], r["u_t"], v, w, t, 0.0, rotor.rho)[2]) * w  # noqa
        rows.append((float(v), th, (q(th + d_theta) - q(th - d_theta)) / (2 * d_theta)))
    rows = np.array(rows)
    b, a = np.polyfit(rows[:, 1], rows[:, 2], 1)
    return float(a), float(a / b), rows


def optimal_region2_k(turbine: str, wind_speed: float = 8.0) -> tuple[float, float, float]:
    """Region-2 K = 0.5 rho pi R^5 Cp_max / (TSR_opt^3 N^3) [N m/(rad/s)^2 HSS] from the steady
    BEM at pitch 0.  Returns (K, Cp_max, TSR_opt)."""
    from scipy.optimize import minimize_scalar

    from cosim.models.turbine.bem import SteadyRotor  # lazy: pulls casadi, numpy
    from cosim.models.turbine.params import turbine_params  # lazy: pulls casadi, numpy

    p = turbine_params(turbine)
    rotor = SteadyRotor(p)
    res = minimize_scalar(lambda lam: -rotor(wind_speed, lam * wind_speed / p.tip_radius, 0.0)["cp"],
                          bounds=(4.0, 11.0), method="bounded", options={"xatol": 1e-3})
    lam, cp = float(res.x), float(-res.fun)
    k = 0.5 * rotor.rho * math.pi * p.tip_radius**5 * cp / (lam**3 * p.gear_ratio**3)
    return k, cp, lam


TURBINES: dict[str, BaselinePIParams] = {"nrel5mw": NREL5MW, "windpact15": _windpact15()}


def gain_schedule(theta: float, theta_k: float) -> float:
    """GK = 1 / (1 + theta / theta_K) (Jonkman 2009, eq. in 7.4), theta clipped at >= 0."""
    return 1.0 / (1.0 + max(theta, 0.0) / theta_k)


def torque_law(p: BaselinePIParams, gen_speed: float, pitch_command: float,
               region3: str = "constant_power") -> float:
    """Generator torque demand [N m] before the rate limit, from the filtered generator speed
    [rad/s] and the last pitch command [rad] (clipped to the maximum torque)."""
    if gen_speed >= p.rated_torque_speed or pitch_command >= p.region3_min_pitch:
        if region3 == "constant_power":
            tq = p.rated_power / max(gen_speed, 1e-6)
        else:
            tq = p.rated_power / p.ref_gen_speed
    elif gen_speed <= p.cut_in_speed:
        tq = 0.0
    elif gen_speed < p.region2_speed:
        tq = p.slope15 * (gen_speed - p.cut_in_speed)
    elif gen_speed < p.transition_speed:
        tq = p.region2_k * gen_speed**2
    else:
        tq = p.slope25 * (gen_speed - p.sync_speed)
    return min(tq, p.max_torque)


#: unit and one-line doc of each BaselinePIParams field (a TurbinePI setting overriding it)
_GAIN_DOCS = {
    "corner_freq": ("rad/s", "corner of the generator-speed low-pass filter"),
    "kp0": ("s", "pitch proportional gain at theta = 0 (rad per rad/s HSS)"),
    "ki0": ("", "pitch integral gain at theta = 0"),
    "theta_k": ("rad", "pitch at which the pitch sensitivity doubles (GK = 1/2)"),
    "ref_gen_speed": ("rad/s", "pitch-controller reference generator speed"),
    "pitch_min": ("rad", "smallest pitch command"),
    "pitch_max": ("rad", "largest pitch command"),
    "max_pitch_rate": ("rad/s", "pitch-rate limit"),
    "cut_in_speed": ("rad/s", "VS_CtInSp: generator speed of region 1 -> 1.5"),
    "region2_speed": ("rad/s", "VS_Rgn2Sp: generator speed of region 1.5 -> 2"),
    "region2_k": ("N m s^2/rad^2", "VS_Rgn2K: region-2 torque gain"),
    "rated_torque_speed": ("rad/s", "VS_RtGnSp: start of region 3 in the torque law"),
    "rated_power": ("W", "VS_RtPwr: rated mechanical power"),
    "region3_min_pitch": ("rad", "VS_Rgn3MP: pitch above which region 3 applies"),
    "slip_percent": ("%", "VS_SlPc: region-2.5 slip"),
    "max_torque": ("N m", "VS_MaxTq: largest generator torque (HSS)"),
    "max_torque_rate": ("N m/s", "VS_MaxRat: generator torque-rate limit"),
    "gearbox_ratio": ("", "gearbox ratio N"),
}


def _pi_settings_class():
    """TurbinePISettings: the controller's own keys plus an optional override (None: the
    turbine's value) for every BaselinePIParams field."""
    own = [
        ("turbine", str, setting("nrel5mw", choices=tuple(TURBINES),
                                 doc="parameter set of the baseline controller")),
        ("region3", str, setting("constant_power", choices=("constant_power", "constant_torque"),
                                 doc="torque law above rated speed")),
        ("pitch_feedback", str, setting("command", choices=("command", "measured"),
                                        doc="pitch the rate limit is referred to")),
        ("speed_input", str, setting("gen_speed", choices=("gen_speed", "rotor_speed"),
                                     doc="measured speed input used")),
        ("pitch_0", float | None, setting(None, unit="rad", doc="initial pitch (None: the "
                                          "measured pitch input)")),
    ]
    gains = [(f, float | None, setting(None, unit=u, doc=f"{d} (None: the turbine's)"))
             for f, (u, d) in _GAIN_DOCS.items()]
    cls = dataclasses.make_dataclass("TurbinePISettings", own + gains)
    cls.__module__ = __name__
    return cls


TurbinePISettings = _pi_settings_class()


class TurbinePI(PythonComponent):
    """Baseline turbine controller (filter + torque law + gain-scheduled PI pitch).

    Inputs: gen_speed [rad/s HSS] (or rotor_speed [rad/s] with speed_input = "rotor_speed"),
    pitch [rad] (used with pitch_feedback = "measured" and to initialise).
    Outputs: pitch_command [rad], gen_torque_command [N m HSS], gen_speed_filtered [rad/s].
    Settings: ``TurbinePISettings`` (turbine, region3, pitch_feedback, speed_input, pitch_0
    and an override of any BaselinePIParams field); ``self.gains`` is the resulting
    BaselinePIParams.
    """

    INPUTS = {"gen_speed": 0.0, "rotor_speed": 0.0, "pitch": 0.0}
    OUTPUTS = {"pitch_command": 0.0, "gen_torque_command": 0.0, "gen_speed_filtered": 0.0}
    Settings = TurbinePISettings
    UNITS = {"gen_speed": "rad/s", "rotor_speed": "rad/s", "pitch": "rad", "pitch_command": "rad",
             "gen_torque_command": "N.m", "gen_speed_filtered": "rad/s"}

    def __init__(self, name: str, **parameters):
        super().__init__(name, **parameters)
        overrides = {f: float(self.p(f)) for f in BaselinePIParams.__dataclass_fields__
                     if self.p(f) is not None}
        self.gains = replace(TURBINES[self.p("turbine")], **overrides)
        self._speed_f = 0.0
        self._int_err = 0.0
        self._pitch = 0.0
        self._torque = 0.0

    # --- helpers --------------------------------------------------------------------------
    def _speed(self) -> float:
        if self.p("speed_input") == "rotor_speed":
            return self.inputs["rotor_speed"] * self.gains.gearbox_ratio
        return self.inputs["gen_speed"]

    def _initial_pitch(self) -> float:
        if self.p("pitch_0") is not None:
            return float(self.p("pitch_0"))
        return float(self.inputs["pitch"])

    def _publish(self) -> None:
        self.outputs["pitch_command"] = self._pitch
        self.outputs["gen_torque_command"] = self._torque
        self.outputs["gen_speed_filtered"] = self._speed_f

    # --- life cycle -----------------------------------------------------------------------
    def setup(self, t0: float) -> None:
        self._speed_f = 0.0
        self._int_err = 0.0
        self._pitch = float(self.p("pitch_0") or 0.0)
        self._torque = 0.0
        self._publish()

    def init_outputs(self, t0: float) -> None:
        """First call (DISCON iStatus = 0): filter state = measured speed, integrator set so
        the PI output equals the current pitch, torque from the law without rate limit."""
        s = self.gains
        self._speed_f = self._speed()
        self._pitch = min(max(self._initial_pitch(), s.pitch_min), s.pitch_max)
        gk = gain_schedule(self._pitch, s.theta_k)
        self._int_err = self._pitch / (gk * s.ki0)
        self._torque = torque_law(s, self._speed_f, self._pitch, self.p("region3"))
        self._publish()

    def step(self, t: float, h: float) -> None:
        s = self.gains
        a = math.exp(-h * s.corner_freq)
        self._speed_f = (1.0 - a) * self._speed() + a * self._speed_f

        # torque (uses the last pitch command, as the baseline DISCON does)
        tq = torque_law(s, self._speed_f, self._pitch, self.p("region3"))
        rate = min(max((tq - self._torque) / h, -s.max_torque_rate), s.max_torque_rate)
        self._torque = self._torque + rate * h

        # pitch: gain-scheduled PI with integrator clamp (anti-windup)
        gk = gain_schedule(self._pitch, s.theta_k)
        err = self._speed_f - s.ref_gen_speed
        self._int_err += err * h
        self._int_err = min(max(self._int_err, s.pitch_min / (gk * s.ki0)),
                            s.pitch_max / (gk * s.ki0))
        cmd = gk * s.kp0 * err + gk * s.ki0 * self._int_err
        cmd = min(max(cmd, s.pitch_min), s.pitch_max)
        ref = self.inputs["pitch"] if self.p("pitch_feedback") == "measured" else self._pitch
        prate = min(max((cmd - ref) / h, -s.max_pitch_rate), s.max_pitch_rate)
        self._pitch = min(max(ref + prate * h, s.pitch_min), s.pitch_max)
        self._publish()

    def get_state(self):
        return (self._speed_f, self._int_err, self._pitch, self._torque)

    def set_state(self, state) -> None:
        self._speed_f, self._int_err, self._pitch, self._torque = state
        self._publish()

    def metrics(self) -> dict:
        s = self.gains
        return {"kp0_s": s.kp0, "ki0": s.ki0, "theta_k_deg": math.degrees(s.theta_k),
                "ref_gen_speed_rad_s": s.ref_gen_speed}
