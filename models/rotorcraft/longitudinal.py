"""Longitudinal rigid-body rotorcraft of the 9 t class (UH-60A-like), physics only (CasADi).

Reduced model for the continued take-off (CTO) after one engine fails (Bottasso et al. 2006,
Sec. "Application to maneuvering rotorcraft vehicles"; Chen & Zhao, NASA TM 110400, 1996).
Rotor/body equations after the TU Delft AE4314 UH-60A material (see /work/shared/REFERENCES.md
section 5), rewritten in earth axes with the disc velocities projected exactly (no atan, smooth at
hover):

  x forward, h up (height of the c.g. above the take-off surface), pitch theta nose-up positive,
  longitudinal cyclic thc > 0 tilts the control plane forward.
  control plane forward tilt in earth axes   tau  = thc - theta
  tip-path plane (TPP) forward tilt          tau' = thc - a1 - theta   (a1: backward flapping)
  mu = (vx cos tau - vz sin tau) / (Omega R),  lambda_c = (vx sin tau + vz cos tau) / (Omega R)
  a1 = (-16 q / (gamma Omega) + 8/3 mu th0 - 2 mu (lambda_c + lambda_i)) / (1 - mu^2 / 2)
  C_T (blade element) = a sigma / 4 (2/3 th0 (1 + 3/2 mu^2) - (lambda_c + lambda_i))
  C_T (Glauert)       = 2 lambda_i sqrt(mu'^2 + (lambda_c' + lambda_i)^2)   (TPP components ')
  T = C_T rho (Omega R)^2 pi R^2 along the TPP normal, fuselage drag D = 1/2 rho CDS V^2
  M vx' = T sin tau' - 1/2 rho CDS V vx,     M vz' = T cos tau' - 1/2 rho CDS V vz - M g
  I_y q' = -T h_hub sin(thc - a1),           theta' = q
  I_R Omega Omega' = P_e - (1 + k_loss) P_main,
  P_main = T (Omega R)(lambda_c' + lambda_i) + rho A (Omega R)^3 sigma Cd0 / 8 (1 + 4.65 mu^2)
  P_e' = (P_OEI - P_e) / tau_e          (the live engine's power after the failure, with a lag)
The term T (Omega R) lambda_c' is the work rate of the thrust on the vehicle, i.e. parasite +
climb (+ acceleration) power; induced = T v_i, profile from Leishman, "Principles of Helicopter
Aerodynamics", 2nd ed. 2006, Eq. 5.35 (the 4.65 mu^2 factor).

Quasi-steady uniform inflow: lambda_i solves C_T(blade element) = C_T(Glauert) with a1(lambda_i)
inside; solved in the expression by ``INFLOW_NEWTON_ITERATIONS`` unrolled Newton steps (the
residual decreases monotonically in lambda_i, one root).

State  x = (x m, h m, vx m/s, vz m/s, theta rad, q rad/s, Omega rad/s, P_e W), shape (8,).
Control u = (collective th0 rad, longitudinal cyclic thc rad), shape (2,).
The plant (``cosim.models.rotorcraft.plant``) reuses these pieces and adds flapping dynamics, dynamic
inflow, ground effect, engines + governor and fuselage aerodynamics.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import casadi as ca

from cosim.models.parameters import from_dict
from cosim.models.reduced import ReducedModel

STATE_NAMES = ("x", "h", "vx", "vz", "theta", "q", "Omega", "P_e")
CONTROL_NAMES = ("collective", "cyclic")
#: units of the states and controls (FMI spelling, see ``cosim.models.units``)
UNITS = {"x": "m", "h": "m", "vx": "m/s", "vz": "m/s", "theta": "rad", "q": "rad/s",
         "Omega": "rad/s", "P_e": "W", "collective": "rad", "cyclic": "rad"}
INFLOW_NEWTON_ITERATIONS = 8
_EPS_V2 = 1e-4  # (m/s)^2, keeps sqrt smooth at zero airspeed


@dataclass(frozen=True)
class RotorcraftParams:
    """UH-60A-class parameters (SI).  Sources in the comments; ``ASSUMED`` lists the numbers for
    which no citable figure was found (stated assumptions)."""

    mass: float = 9979.0            # kg, UH-60A max. gross weight (TU Delft AE4314; REFERENCES s.5)
    radius: float = 8.18            # m, main rotor radius (AE4314)
    n_blades: int = 4               # (AE4314)
    chord: float = 0.527            # m (AE4314)
    solidity: float = 0.082         # sigma = Nb c / (pi R) (AE4314)
    omega_nominal: float = 27.0     # rad/s, tip speed 221 m/s (AE4314)
    lift_slope: float = 5.73        # 1/rad (AE4314)
    lock_number: float = 8.19       # gamma (AE4314)
    pitch_inertia: float = 54233.0  # kg m^2, I_y (AE4314)
    drag_area: float = 1.26         # m^2, CDS, low end of 1.26-1.5 (AE4314; REFERENCES s.5)
    hub_height: float = 1.6         # m, hub above c.g. (AE4314)
    rho: float = 1.225              # kg/m^3, ISA sea level
    g: float = 9.80665              # m/s^2
    cd0: float = 0.01               # blade profile drag coefficient; ASSUMED (typical 0.008-0.012,
                                    # Leishman 2006 ch. 5)
    rotor_inertia: float = 12000.0  # kg m^2, rotor polar inertia; ASSUMED: 4 uniform blades of
                                    # ~116 kg (Nb m R^2/3 = 10.4e3) + 15 % hub
    power_loss_fraction: float = 0.10  # tail rotor + transmission + accessories as a fraction of
                                       # main-rotor power; ASSUMED
    oei_power: float = 1.40e6       # W, one engine's contingency power at the shaft after the
                                    # failure; ASSUMED (T700-class engine, ~1.4 MW)
    engine_lag: float = 1.0         # s, first-order lag of the live engine's power; ASSUMED

    ASSUMED = ("cd0", "rotor_inertia", "power_loss_fraction", "oei_power", "engine_lag")

    @property
    def disc_area(self):
        return math.pi * self.radius ** 2

    def as_dict(self) -> dict[str, float]:
        return {k: v for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, values: dict) -> "RotorcraftParams":
        """The parameters from a dict of numbers (ValueError for unknown keys)."""
        return from_dict(cls, values, "rotorcraft")


# --- rotor pieces (shared with the plant) -----------------------------------------------------
def disc_components(vx, vz, tilt, omega, p: RotorcraftParams):
    """(mu, lambda_c) of the velocity (vx, vz) relative to a plane tilted forward by ``tilt`` (rad,
    earth axes): in-plane advance ratio and inflow through the plane (down positive)."""
    vt = omega * p.radius
    mu = (vx * ca.cos(tilt) - vz * ca.sin(tilt)) / vt
    lam = (vx * ca.sin(tilt) + vz * ca.cos(tilt)) / vt
    return mu, lam


def flapping_quasi_steady(th0, q, omega, mu, lam_c, lam_i, p: RotorcraftParams):
    """Quasi-steady longitudinal flapping a1 (rad, backward positive) relative to the control plane."""
    num = -16.0 * q / (p.lock_number * omega) + 8.0 / 3.0 * mu * th0 - 2.0 * mu * (lam_c + lam_i)
    return num / (1.0 - mu ** 2 / 2.0)


def thrust_coefficient_blade(th0, mu, lam_c, lam_i, p: RotorcraftParams):
    """Blade-element C_T (uniform inflow lam_c + lam_i through the control plane)."""
    return p.lift_slope * p.solidity / 4.0 * (
        2.0 / 3.0 * th0 * (1.0 + 1.5 * mu ** 2) - (lam_c + lam_i))


def thrust_coefficient_momentum(lam_i, mu_tpp, lam_c_tpp):
    """Glauert momentum C_T = 2 lam_i sqrt(mu'^2 + (lam_c' + lam_i)^2) (TPP components)."""
    return 2.0 * lam_i * ca.sqrt(mu_tpp ** 2 + (lam_c_tpp + lam_i) ** 2 + 1e-10)


def hover_inflow_guess(p: RotorcraftParams):
    """sqrt(C_T/2) at hover with T = W (a start for the inflow iteration)."""
    ct = p.mass * p.g / (p.rho * p.disc_area * (p.omega_nominal * p.radius) ** 2)
    return math.sqrt(ct / 2.0)


def _inflow_residual(li, th0, thc, vx, vz, theta, q, omega, p: RotorcraftParams):
    """(C_T blade - C_T Glauert, a1) for induced inflow li."""
    mu_c, lam_c = disc_components(vx, vz, thc - theta, omega, p)
    a1 = flapping_quasi_steady(th0, q, omega, mu_c, lam_c, li, p)
    mu_t, lam_t = disc_components(vx, vz, thc - a1 - theta, omega, p)
    return (thrust_coefficient_blade(th0, mu_c, lam_c, li, p)
            - thrust_coefficient_momentum(li, mu_t, lam_t)), a1


def _newton_step(p: RotorcraftParams) -> ca.Function:
    """SX Function (li, th0, thc, vx, vz, theta, q, omega) -> (li_next, a1(li)): one Newton step
    on the inflow residual (built per expression, a few ms; inlined when called on SX)."""
    a = ca.SX.sym("a", 8)
    r, a1 = _inflow_residual(*[a[i] for i in range(8)], p)
    dr = ca.jacobian(r, a[0])
    return ca.Function("inflow_newton", [a], [ca.fmax(a[0] - r / dr, 1e-4), a1])


def quasi_steady_inflow(th0, thc, vx, vz, theta, q, omega, p: RotorcraftParams,
                        iterations: int = INFLOW_NEWTON_ITERATIONS):
    """Uniform induced inflow lambda_i and flapping a1 (rad) with C_T(blade) = C_T(Glauert):
    ``iterations`` unrolled Newton steps from the hover value (expressions, SX/MX/numbers)."""
    step = _newton_step(p)
    li = hover_inflow_guess(p) + 0.0 * vx
    for _ in range(iterations):
        li, _ = step(ca.vertcat(li, th0, thc, vx, vz, theta, q, omega))
    _, a1 = step(ca.vertcat(li, th0, thc, vx, vz, theta, q, omega))
    return li, a1


def rotor_loads(th0, thc, vx, vz, theta, q, omega, lam_i, a1, p: RotorcraftParams,
                induced_factor=1.0):
    """Thrust and powers for given inflow and flapping.

    induced_factor scales lam_i where it acts at the disc (blade element and induced power); the
    plant uses it for ground effect.  Returns dict: T (N), tpp_tilt (rad, forward, earth axes),
    hub_tilt (thc - a1, rad), mu, lam_c (control plane), P_induced, P_work (T . v), P_profile,
    P_main (W), CT."""
    vt = omega * p.radius
    mu_c, lam_c = disc_components(vx, vz, thc - theta, omega, p)
    tpp = thc - a1 - theta
    mu_t, lam_t = disc_components(vx, vz, tpp, omega, p)
    li_eff = induced_factor * lam_i
    ct = thrust_coefficient_blade(th0, mu_c, lam_c, li_eff, p)
    area = p.disc_area
    T = ct * p.rho * area * vt ** 2
    p_ind = T * vt * li_eff
    p_work = T * vt * lam_t
    p_prof = p.rho * area * vt ** 3 * p.solidity * p.cd0 / 8.0 * (1.0 + 4.65 * mu_c ** 2)
    return {"T": T, "CT": ct, "tpp_tilt": tpp, "hub_tilt": thc - a1, "mu": mu_c, "lam_c": lam_c,
            "P_induced": p_ind, "P_work": p_work, "P_profile": p_prof,
            "P_main": p_ind + p_work + p_prof}


def body_rates(vx, vz, q, loads: dict, p: RotorcraftParams, drag_area=None,
               extra_force=(0.0, 0.0), extra_moment=0.0):
    """(vx', vz', q') of the rigid body under rotor thrust, fuselage drag (area ``drag_area``,
    default p.drag_area) and optional extra earth-axis force (N) / pitching moment (N m)."""
    cds = p.drag_area if drag_area is None else drag_area
    V = ca.sqrt(vx ** 2 + vz ** 2 + _EPS_V2)
    T, tpp = loads["T"], loads["tpp_tilt"]
    ax = (T * ca.sin(tpp) - 0.5 * p.rho * cds * V * vx + extra_force[0]) / p.mass
    az = (T * ca.cos(tpp) - 0.5 * p.rho * cds * V * vz + extra_force[1]) / p.mass - p.g
    qd = (-T * p.hub_height * ca.sin(loads["hub_tilt"]) + extra_moment) / p.pitch_inertia
    return ax, az, qd


def rotor_speed_rate(omega, p_engine, p_main, p: RotorcraftParams):
    """Omega' from I_R Omega Omega' = P_e - (1 + k_loss) P_main (rad/s^2)."""
    return (p_engine - (1.0 + p.power_loss_fraction) * p_main) / (p.rotor_inertia * omega)


# --- the reduced model ----------------------------------------------------------------------
def dynamics(x, u, p: RotorcraftParams = RotorcraftParams()):
    """xdot = f(x, u) of the reduced model after the engine failure, (8,) expression."""
    vx, vz, theta, q, omega, pe = x[2], x[3], x[4], x[5], x[6], x[7]
    th0, thc = u[0], u[1]
    li, a1 = quasi_steady_inflow(th0, thc, vx, vz, theta, q, omega, p)
    loads = rotor_loads(th0, thc, vx, vz, theta, q, omega, li, a1, p)
    ax, az, qd = body_rates(vx, vz, q, loads, p)
    od = rotor_speed_rate(omega, pe, loads["P_main"], p)
    ped = (p.oei_power - pe) / p.engine_lag
    return ca.vertcat(vx, vz, ax, az, q, qd, od, ped)


def outputs(x, u, p: RotorcraftParams = RotorcraftParams()):
    """Named algebraic outputs of the reduced model at (x, u): dict of expressions
    (T N, lambda_i, v_i m/s, a1 rad, P_req W (total incl. losses), P_induced, P_profile,
    P_parasite = D V, P_climb = W vz)."""
    vx, vz, theta, q, omega = x[2], x[3], x[4], x[5], x[6]
    th0, thc = u[0], u[1]
    li, a1 = quasi_steady_inflow(th0, thc, vx, vz, theta, q, omega, p)
    loads = rotor_loads(th0, thc, vx, vz, theta, q, omega, li, a1, p)
    V = ca.sqrt(vx ** 2 + vz ** 2 + _EPS_V2)
    return {"T": loads["T"], "lambda_i": li, "v_i": li * omega * p.radius, "a1": a1,
            "P_req": (1.0 + p.power_loss_fraction) * loads["P_main"],
            "P_main": loads["P_main"], "P_induced": loads["P_induced"],
            "P_profile": loads["P_profile"], "P_parasite": 0.5 * p.rho * p.drag_area * V ** 3,
            "P_climb": p.mass * p.g * vz}


def output_function(p: RotorcraftParams = RotorcraftParams()) -> ca.Function:
    """CasADi Function (x[8], u[2]) -> the ``outputs`` dict entries, in their order."""
    x = ca.SX.sym("x", 8)
    u = ca.SX.sym("u", 2)
    out = outputs(x, u, p)
    return ca.Function("rotorcraft_outputs", [x, u], list(out.values()), ["x", "u"], list(out))


def dynamics_function(p: RotorcraftParams = RotorcraftParams()) -> ca.Function:
    """CasADi Function f(x[8], u[2]) -> xdot[8]."""
    x = ca.SX.sym("x", 8)
    u = ca.SX.sym("u", 2)
    return ca.Function("rotorcraft_dynamics", [x, u], [dynamics(x, u, p)], ["x", "u"], ["xdot"])


def hover_trim(height: float, p: RotorcraftParams = RotorcraftParams(), thrust_factor=1.0,
               induced_factor=1.0):
    """Closed-form hover trim of the rotor: (x[8], u[2], info).

    At hover (mu = 0, q = 0) a1 = 0, so thc = theta = 0; T = thrust_factor * W, lambda_i =
    sqrt(C_T/2) (Glauert), th0 from the blade-element C_T with the disc inflow
    induced_factor * lambda_i; P_e = total power required (both engines running).  thrust_factor
    and induced_factor serve the plant (download, ground effect); the reduced model uses 1, 1.
    Numbers give floats; CasADi expressions (height, parameters) give expressions (the compiled
    helicopter FMU's trim, ``fmus/helicopter.py``)."""
    vt = p.omega_nominal * p.radius
    T = thrust_factor * p.mass * p.g
    ct = T / (p.rho * p.disc_area * vt ** 2)
    li = ca.sqrt(ct / 2.0)  # a float for a float (std::sqrt, as math.sqrt)
    th0 = 1.5 * (4.0 * ct / (p.lift_slope * p.solidity) + induced_factor * li)
    p_main = T * vt * induced_factor * li + p.rho * p.disc_area * vt ** 3 * p.solidity * p.cd0 / 8
    p_req = (1.0 + p.power_loss_fraction) * p_main
    x = [0.0, 1.0 * height, 0.0, 0.0, 0.0, 0.0, p.omega_nominal, p_req]  # 1.0 *: float(int)
    u = [th0, 0.0]
    return x, u, {"T": T, "CT": ct, "lambda_i": li, "v_i": li * vt, "P_req": p_req}


def reduced_model(p: RotorcraftParams | None = None, collective_deg=(0.0, 22.0),
                  cyclic_deg=(-12.0, 12.0), rate_deg_s=(15.0, 15.0), omega_range=(0.90, 1.05),
                  **overrides):
    """The rotorcraft as a ``ReducedModel`` (no disturbances).

    Bounds: collective and cyclic (deg), their rates (deg/s) and rotor speed as a fraction of
    nominal are ASSUMED operating limits (UH-60-like).  ``overrides`` replace RotorcraftParams
    fields (e.g. oei_power=1.3e6)."""
    p = p or RotorcraftParams()
    if overrides:
        p = RotorcraftParams.from_dict({**p.as_dict(), **overrides})
    x = ca.SX.sym("x", 8)
    u = ca.SX.sym("u", 2)
    w = ca.SX.sym("w", 0)
    f = ca.Function("rotorcraft_f", [x, u, w], [dynamics(x, u, p)], ["x", "u", "w"], ["xdot"])
    d2r = math.pi / 180.0
    inf = math.inf
    on = p.omega_nominal
    return ReducedModel(
        name="rotorcraft",
        state_names=STATE_NAMES,
        control_names=CONTROL_NAMES,
        f=f,
        x_lb=[-inf, -inf, -inf, -inf, -inf, -inf, omega_range[0] * on, 0.0],
        x_ub=[inf, inf, inf, inf, inf, inf, omega_range[1] * on, inf],
        u_lb=[collective_deg[0] * d2r, cyclic_deg[0] * d2r],
        u_ub=[collective_deg[1] * d2r, cyclic_deg[1] * d2r],
        du_lb=[-rate_deg_s[0] * d2r, -rate_deg_s[1] * d2r],
        du_ub=[rate_deg_s[0] * d2r, rate_deg_s[1] * d2r],
        x_scale=[10.0, 5.0, 10.0, 2.0, 0.1, 0.1, 1.0, 2.0e5],
        u_scale=[0.05, 0.05],
        params=p,
        units=dict(UNITS),
    )
