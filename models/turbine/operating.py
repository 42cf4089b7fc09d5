"""Steady operating points of the plant's rotor under the standard variable-speed law.

Region 2: generator torque K omega_g^2 with K = pi rho R^5 Cp_max / (2 lambda_opt^3 N^3) (the
optimal-mode gain, Jonkman 2009 sec. 7.3; computed here from the model's own Cp), capped at the
rated generator torque; region 2.5 (between the law at rated speed and rated torque): rated
speed, pitch 0, generator torque balancing the rotor; region 3: rated rotor speed with the pitch that balances rated torque.
``operating_point(turbine, wind_speed) -> dict(rotor_speed rad/s, pitch rad, gen_torque N m HSS,
region)``: useful initial conditions (``rotor_speed_0``, ``pitch_0``, ``gen_torque_0``).
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from .bem import SteadyRotor
from .params import TurbineParams, turbine_params


class OperatingPoints:
    """Steady operating points of one turbine (its steady BEM rotor built once, here).

    ``optimal_mode``: dict(cp_max, tsr_opt, k_opt N m s^2/rad^2 HSS) at pitch 0;
    ``__call__(wind_speed m/s)`` -> dict(rotor_speed rad/s, pitch rad, gen_torque N m HSS, region).
    """

    def __init__(self, turbine: str | TurbineParams):
        self.p = turbine_params(turbine) if isinstance(turbine, str) else turbine
        self.rotor = SteadyRotor(self.p)
        self.optimal_mode = self._optimal_mode()

    def _optimal_mode(self) -> dict:
        p, rot, V = self.p, self.rotor, 8.0
        res = minimize_scalar(lambda lam: -rot(V, lam * V / p.tip_radius, 0.0)["cp"],
                              bounds=(5.0, 10.0), method="bounded", options={"xatol": 1e-3})
        lam, cp = float(res.x), float(-res.fun)
        k = np.pi * p.air_density * p.tip_radius ** 5 * cp / (2 * lam ** 3 * p.gear_ratio ** 3)
        return {"cp_max": cp, "tsr_opt": lam, "k_opt": k}

    def __call__(self, wind_speed: float) -> dict:
        p, rot = self.p, self.rotor
        N = p.gear_ratio
        k = self.optimal_mode["k_opt"]

        def torque_law(om):
            return min(k * (N * om) ** 2, p.rated_gen_torque)

        def balance(om):
            return rot(wind_speed, om, 0.0)["torque"] - N * torque_law(om)

        om_r = p.rated_rotor_speed
        if balance(om_r) <= 0.0:     # below rated: speed where aero torque meets the torque law
            om = brentq(balance, 0.2 * om_r, om_r, xtol=1e-8)
            return {"rotor_speed": om, "pitch": 0.0, "gen_torque": torque_law(om), "region": 2}
        target = N * p.rated_gen_torque
        q0 = rot(wind_speed, om_r, 0.0)["torque"]
        if q0 <= target:             # transition (region 2.5): rated speed, torque balances rotor
            return {"rotor_speed": om_r, "pitch": 0.0, "gen_torque": q0 / N, "region": 2.5}
        th = brentq(lambda th: rot(wind_speed, om_r, th)["torque"] - target, 0.0, 0.6, xtol=1e-8)
        return {"rotor_speed": om_r, "pitch": th, "gen_torque": p.rated_gen_torque, "region": 3}


def optimal_mode(turbine: str) -> dict:
    """Cp_max, lambda_opt (pitch 0) and the region-2 gain K (N m s^2/rad^2 on the HSS)."""
    return OperatingPoints(turbine).optimal_mode


def operating_point(turbine: str, wind_speed: float) -> dict:
    """The steady operating point of ``turbine`` at ``wind_speed`` (m/s); see OperatingPoints
    (build one of those to compute many points)."""
    return OperatingPoints(turbine)(wind_speed)
