"""The richer "multibody" rotorcraft plant: the reduced model's pieces (cosim.models.rotorcraft.longitudinal) plus
what it leaves out.  Physics only (CasADi expressions); the FMU is fmus/helicopter_slave.py.

Added to the reduced model:
- tip-path-plane flapping dynamics, first order (Chen, "A simplified rotor system mathematical
  model for piloted flight dynamics simulation", NASA TM 78575, 1979):
  tau_f a1' = a1_qs - a1, tau_f = 16 / (gamma Omega);
- dynamic uniform inflow (Pitt & Peters, Vertica 5(1), 1981): (8 / (3 pi)) lambda_i' / Omega =
  C_T(blade) - C_T(Glauert(lambda_i));
- ground effect with its forward-speed fade (Cheeseman & Bennett, "The effect of the ground on
  a helicopter rotor in forward flight", ARC R&M 3021, 1955; the form quoted by Leishman,
  "Principles of Helicopter Aerodynamics", 2nd ed. 2006, Sec. 5.11 (Ground effect)):
  T / T_inf = 1 / (1 - (R / (4 z))^2 / (1 + (V / v_i)^2)) at constant power, i.e. the induced
  inflow at the disc is k_G lambda_i with k_G = 1 - (R / (4 z))^2 / (1 + (V / v_i)^2); z = rotor
  height above the surface (clipped at 0.5 R), V / v_i = mu / lambda_i (in-plane speed over the
  induced velocity), so the cushion fades once the wake is swept behind the rotor (V >> v_i);
- two engines with first-order lags and a PI rotor-speed governor; at the failure one engine's
  command drops to zero (run-down lag) and the live one is limited to its OEI power;
- fuselage aerodynamics: drag area CDS = 1.5 m^2 (upper end of 1.26-1.5, REFERENCES s.5; the
  reduced model uses 1.26), rotor-wake download on the fuselage k_dl T cos^2(chi) (chi: wake skew
  angle, cos^2 chi = lambda^2 / (mu^2 + lambda^2)), horizontal-stabilator lift moment with pitch
  damping.

Plant state xp (12,) = (x, h, vx, vz, theta, q, Omega, a1 rad, lambda_i, P_1 W, P_2 W, I_gov W);
P_e = P_1 + P_2 is the reduced model's engine-power state.  Controls u = (collective, cyclic) rad.
``failed`` (0 or 1) says whether engine 1 has failed.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields

import casadi as ca

from cosim.models.rotorcraft import longitudinal as rc

PLANT_STATE_NAMES = ("x", "h", "vx", "vz", "theta", "q", "Omega", "a1", "lambda_i",
                     "P_1", "P_2", "I_gov")
REDUCED_STATE_INDEX = (0, 1, 2, 3, 4, 5, 6)  # + P_e = P_1 + P_2


@dataclass(frozen=True)
class PlantParams:
    """Extras of the plant (SI); ``base`` holds the shared rotorcraft parameters."""

    base: rc.RotorcraftParams = field(default_factory=rc.RotorcraftParams)
    drag_area: float = 1.5            # m^2, fuselage CDS (REFERENCES s.5 range upper end)
    download_fraction: float = 0.04   # fuselage download / thrust in hover; ASSUMED (typ. 3-6 %)
    stab_area: float = 4.2            # m^2, horizontal stabilator area; ASSUMED (UH-60-like)
    stab_arm: float = 9.0             # m, stabilator behind the c.g.; ASSUMED
    stab_lift_slope: float = 3.5      # 1/rad, low-aspect-ratio surface; ASSUMED
    ground_effect: float = 1.0        # 1 on, 0 off (Cheeseman & Bennett factor)
    aeo_power_each: float = 1.2e6     # W, max. continuous power of each engine; ASSUMED
    engine_lag: float = 0.6           # s, first-order lag of a running engine; ASSUMED
    rundown_lag: float = 0.3          # s, power decay of the failed engine; ASSUMED
    governor_kp: float = 4.0e5        # W per rad/s of rotor-speed error; ASSUMED
    governor_ki: float = 2.0e5        # W per rad of integrated error; ASSUMED
    antiwindup_lag: float = 0.3       # s, back-calculation time constant; ASSUMED

    ASSUMED = ("download_fraction", "stab_area", "stab_arm", "stab_lift_slope", "aeo_power_each",
               "engine_lag", "rundown_lag", "governor_kp", "governor_ki", "antiwindup_lag")

    def as_dict(self) -> dict:
        d = {k: v for k, v in asdict(self).items() if k != "base"}
        d["base"] = self.base.as_dict()
        return d

    @classmethod
    def from_dict(cls, values: dict) -> "PlantParams":
        values = dict(values)
        base = rc.RotorcraftParams.from_dict(values.pop("base", {}))
        known = {f.name for f in fields(cls)} - {"base"}
        unknown = set(values) - known
        if unknown:
            raise ValueError(f"unknown plant parameter(s): {', '.join(sorted(unknown))}")
        return cls(base=base, **{k: float(v) for k, v in values.items()})


def ground_factor(h, pp: PlantParams, speed_ratio=0.0):
    """Cheeseman-Bennett k_G = 1 - (R / (4 z))^2 / (1 + (V / v_i)^2), z = h + hub height (m,
    clipped at 0.5 R), ``speed_ratio`` = V / v_i (= mu / lambda_i; 0 in hover); 1 without ground
    effect.  Expressions or numbers."""
    p = pp.base
    z = ca.fmax(h + p.hub_height, 0.5 * p.radius)
    return 1.0 - pp.ground_effect * (p.radius / (4.0 * z)) ** 2 / (1.0 + speed_ratio ** 2)


def hover_trim(height: float, pp: PlantParams = PlantParams()):
    """Closed-form hover trim of the plant at c.g. height ``height`` (m): (xp[12], u[2], info).
    Download makes T = W / (1 - k_dl); ground effect scales the disc inflow by k_G.  Numbers
    give floats, CasADi expressions (height, parameters) expressions."""
    kg = ground_factor(height, pp)  # casadi's fmax of floats is a float
    x, u, info = rc.hover_trim(height, pp.base, thrust_factor=1.0 / (1.0 - pp.download_fraction),
                               induced_factor=kg)
    p_req = info["P_req"]
    xp = x[:7] + [0.0, info["lambda_i"], p_req / 2, p_req / 2, 0.0]
    return xp, u, {**info, "k_G": kg, "P_governor_ff": p_req}


def dynamics(xp, u, failed, p_ff, pp: PlantParams = PlantParams()):
    """Plant state rate xp' (12,) and outputs dict, for controls u (2,), failure flag ``failed``
    (0/1) and governor feed-forward power ``p_ff`` (W, the hover power set at trim)."""
    p = pp.base
    vx, vz, theta, q, omega = xp[2], xp[3], xp[4], xp[5], xp[6]
    a1, li, p1, p2, igov = xp[7], xp[8], xp[9], xp[10], xp[11]
    th0, thc = u[0], u[1]
    mu_c, _ = rc.disc_components(vx, vz, thc - theta, omega, p)
    kg = ground_factor(xp[1], pp, mu_c / ca.fmax(li, 1e-4))  # fades with V / v_i
    loads = rc.rotor_loads(th0, thc, vx, vz, theta, q, omega, li, a1, p, induced_factor=kg)
    # flapping: first-order TPP dynamics towards the quasi-steady flapping
    a1_qs = rc.flapping_quasi_steady(th0, q, omega, loads["mu"], loads["lam_c"], kg * li, p)
    tau_f = 16.0 / (p.lock_number * omega)
    a1d = (a1_qs - a1) / tau_f
    # dynamic inflow (Pitt-Peters uniform)
    mu_t, lam_t = rc.disc_components(vx, vz, loads["tpp_tilt"], omega, p)
    ct_mom = rc.thrust_coefficient_momentum(li, mu_t, lam_t)
    lid = omega * (loads["CT"] - ct_mom) / (8.0 / (3.0 * math.pi))
    # fuselage: download in the rotor wake (fades with wake skew), stabilator moment
    lam_tot = lam_t + li
    cos2chi = lam_tot ** 2 / (lam_tot ** 2 + mu_t ** 2 + 1e-8)
    dl = pp.download_fraction * loads["T"] * cos2chi
    tpp = loads["tpp_tilt"]
    u_b = vx * ca.cos(theta) + vz * ca.sin(theta)      # body-axis velocities (w_b down)
    w_b = vx * ca.sin(theta) - vz * ca.cos(theta)
    m_stab = (-0.5 * p.rho * pp.stab_area * pp.stab_lift_slope * pp.stab_arm
              * ca.sqrt(u_b ** 2 + 1e-4) * (w_b + pp.stab_arm * q))
    ax, az, qd = rc.body_rates(vx, vz, q, loads, p, drag_area=pp.drag_area,
                               extra_force=(-dl * ca.sin(tpp), -dl * ca.cos(tpp)),
                               extra_moment=m_stab)
    # engines and governor
    err = p.omega_nominal - omega
    p_cmd = p_ff + pp.governor_kp * err + igov
    share = ca.fmax(p_cmd / (2.0 - failed), 0.0)
    limit_live = (1.0 - failed) * pp.aeo_power_each + failed * p.oei_power
    cmd2 = ca.fmin(share, limit_live)
    cmd1 = (1.0 - failed) * ca.fmin(share, pp.aeo_power_each)
    p1d = (cmd1 - p1) / ((1.0 - failed) * pp.engine_lag + failed * pp.rundown_lag)
    p2d = (cmd2 - p2) / pp.engine_lag
    igovd = pp.governor_ki * err + (cmd1 + cmd2 - p_cmd) / pp.antiwindup_lag
    od = rc.rotor_speed_rate(omega, p1 + p2, loads["P_main"], p)
    xpd = ca.vertcat(vx, vz, ax, az, q, qd, od, a1d, lid, p1d, p2d, igovd)
    outs = {"P_e": p1 + p2, "P_req": (1.0 + p.power_loss_fraction) * loads["P_main"],
            "T": loads["T"], "lambda_i": li, "v_i": kg * li * omega * p.radius, "k_G": kg,
            "download": dl, "der_P_e": p1d + p2d}
    return xpd, outs


def reduced_state(xp):
    """The reduced model's state (8,) from a plant state: (x, h, vx, vz, theta, q, Omega, P_e)."""
    return ca.vertcat(*[xp[i] for i in REDUCED_STATE_INDEX], xp[9] + xp[10])
