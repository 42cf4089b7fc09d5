"""Blade-element momentum aerodynamics as CasADi expressions (vectorised over blade elements).

Formulation (Hansen, "Aerodynamics of Wind Turbines", 2nd ed. 2008, ch. 6 and 10, unsteady BEM):
relative velocity at an element V_ax = V_0n - u_n, V_tan = Omega r cos(cone) + u_t, with u_n and u_t
the axial and tangential induced velocities (states of the dynamic-inflow model); inflow angle
phi = atan2(V_ax, V_tan), angle of attack alpha = phi - (twist + pitch); Cl, Cd from the airfoil
polars (linear interpolation, icing degradation Cl x (1 - 0.3 ice), Cd x (1 + 2 ice), an assumption
of this project: rime ice on the leading edge lowers lift and raises drag); normal and tangential
loads per unit length p_n = q c (Cl cos phi + Cd sin phi), p_t = q c (Cl sin phi - Cd cos phi).

Quasi-steady induced velocities from momentum balance on the annulus with Prandtl tip and hub
losses F and Buhl's high-induction correction (Buhl, NREL/TP-500-36834, 2005): with the momentum
thrust C_T(a) = 4 F a h(a), h = 1 - a for a <= 0.4 and h = (8/9 + (4F - 40/9) a + (50/9 - 4F) a^2)
/ (4 F a) above (Buhl's parabola, continuous in value and slope at a = 0.4),
    u_n,qs = B p_n / (4 pi rho r F V_0n h(a)),  u_t,qs = B p_t / (4 pi rho r F V_0n h(a)),
a = u_n / V_0n (Hansen's velocity form of BEM, drag included as in AeroDyn and CCBlade).
Dynamic inflow (Øye, Hansen eq. 10.x) filters u_qs through two first-order stages with
tau_1 = 1.1 R / ((1 - 1.3 a) V_0), tau_2 = (0.39 - 0.26 (r/R)^2) tau_1, k = 0.6, written without the
derivative of u_qs via y = W_int - k u_qs:  dy/dt = ((1 - k) u_qs - y)/tau_1,
du/dt = (y + k u_qs - u)/tau_2.  Steady state: u = u_qs.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .params import TurbineParams

A_BUHL = 0.4       # induction above which Buhl's empirical C_T(a) replaces momentum theory
OYE_K = 0.6        # Øye's k


def polar_function(p: TurbineParams) -> ca.Function:
    """'polar': [alpha (rad), airfoil id] -> [cl, cd], piecewise-linear in alpha (exact on the
    union of the source alpha grids), selecting the airfoil by its integer id."""
    polars = p.blade.polars
    grid = np.unique(np.concatenate([a for a, _, _ in polars]))
    ids = np.arange(len(polars), dtype=float)
    cl = np.array([np.interp(grid, a, c) for a, c, _ in polars])   # (n_af, n_alpha)
    cd = np.array([np.interp(grid, a, d) for a, _, d in polars])
    # CasADi expects values with the first grid dimension running fastest, outputs interleaved
    vals = np.stack([cl.T, cd.T], axis=-1)                           # (n_alpha, n_af, 2)
    vals = np.transpose(vals, (1, 0, 2)).reshape(-1)                 # id slowest, alpha, output
    return ca.interpolant("polar", "linear", [grid, ids], vals)


@dataclass(frozen=True)
class ElementGeometry:
    """Constant geometry of N elements (all blades stacked, shape (N,))."""

    r: np.ndarray        # radius along the blade, m
    rp: np.ndarray       # radius projected on the rotor plane, r cos(cone), m
    dr: np.ndarray
    chord: np.ndarray
    twist: np.ndarray
    airfoil: np.ndarray
    tip_radius: float
    hub_radius: float
    n_blades: int


def element_geometry(p: TurbineParams, n_copies: int = 1) -> ElementGeometry:
    b = p.blade
    t = lambda v: np.tile(np.asarray(v, dtype=float), n_copies)
    return ElementGeometry(r=t(b.r), rp=t(b.r * np.cos(p.precone)), dr=t(b.dr), chord=t(b.chord),
                           twist=t(b.twist), airfoil=t(b.airfoil), tip_radius=p.tip_radius,
                           hub_radius=p.hub_radius, n_blades=p.n_blades)


def element_aero(geo: ElementGeometry, polar: ca.Function, v0n, omega, pitch, u_n, u_t, ice, rho):
    """Loads and quasi-steady induction of N elements (CasADi column vectors of size N, or scalars
    broadcast for omega, pitch, ice, rho).

    v0n: axial wind at the element relative to the moving blade (m/s, positive downwind), u_n/u_t
    induced velocities (m/s).  Returns dict: p_n, p_t (N/m), phi, alpha (rad), F, u_n_qs, u_t_qs,
    a (axial induction factor).
    """
    N = geo.r.size
    v_ax = v0n - u_n
    v_tan = omega * geo.rp + u_t
    w2 = v_ax ** 2 + v_tan ** 2
    phi = ca.atan2(v_ax, v_tan)
    alpha = phi - (geo.twist + pitch)
    alpha = ca.atan2(ca.sin(alpha), ca.cos(alpha))                     # wrap to (-pi, pi]
    coeffs = polar.map(N)(ca.vertcat(alpha.T, ca.DM(geo.airfoil).T))   # (2, N)
    cl = coeffs[0, :].T * (1 - 0.3 * ice)
    cd = coeffs[1, :].T * (1 + 2.0 * ice)
    q = 0.5 * rho * w2 * geo.chord
    cphi, sphi = ca.cos(phi), ca.sin(phi)
    p_n = q * (cl * cphi + cd * sphi)
    p_t = q * (cl * sphi - cd * cphi)
    # Prandtl tip and hub losses
    s = ca.fmax(ca.fabs(sphi), 1e-3)
    B = geo.n_blades
    f_tip = B / 2 * (geo.tip_radius - geo.r) / (geo.r * s)
    f_hub = B / 2 * (geo.r - geo.hub_radius) / (geo.hub_radius * s)
    F = (2 / np.pi) ** 2 * ca.acos(ca.exp(-f_tip)) * ca.acos(ca.exp(-f_hub))
    F = ca.fmax(F, 1e-2)
    v0 = ca.fmax(v0n, 0.1)
    a = u_n / v0
    # momentum C_T(a) = 4 F a h(a): h = 1 - a below A_BUHL, Buhl's (2005) parabola above
    a_s = ca.fmax(a, A_BUHL)
    h_buhl = (8 / 9 + (4 * F - 40 / 9) * a_s + (50 / 9 - 4 * F) * a_s ** 2) / (4 * F * a_s)
    h = ca.if_else(a > A_BUHL, h_buhl, 1 - a)
    den = 4 * np.pi * rho * geo.rp * F * v0 * ca.fmax(h, 0.05)
    return {"p_n": p_n, "p_t": p_t, "phi": phi, "alpha": alpha, "F": F, "a": a,
            "u_n_qs": B * p_n / den, "u_t_qs": B * p_t / den, "cl": cl, "cd": cd}


def oye_time_constants(geo: ElementGeometry, a, v_hub):
    """Øye's tau_1 (rotor) and tau_2 (per element), s."""
    a_c = ca.fmin(ca.fmax(a, 0.0), 0.5)
    tau1 = 1.1 * geo.tip_radius / ((1 - 1.3 * a_c) * ca.fmax(v_hub, 1.0))
    tau2 = (0.39 - 0.26 * (geo.r / geo.tip_radius) ** 2) * tau1
    return tau1, tau2


def solve_induction(qs: ca.Function, u_n0, u_t0, *args, relax=0.3, tol=1e-6, max_iter=2000):
    """Fixed point u = u_qs(u) by under-relaxed iteration (numeric, for initialisation and steady
    evaluation).  qs: Function (u_n, u_t, *args) -> (u_n_qs, u_t_qs, ...).  Returns (u_n, u_t,
    residual)."""
    u_n, u_t = np.array(u_n0, float).ravel(), np.array(u_t0, float).ravel()
    res = np.inf
    for _ in range(max_iter):
        out = qs(u_n, u_t, *args)
        un_q, ut_q = np.array(out[0]).ravel(), np.array(out[1]).ravel()
        res = max(np.max(np.abs(un_q - u_n)), np.max(np.abs(ut_q - u_t)))
        u_n = u_n + relax * (un_q - u_n)
        u_t = u_t + relax * (ut_q - u_t)
        if res < tol:
            break
    return u_n, u_t, res


class SteadyRotor:
    """Steady, uniform-inflow BEM of a rigid rotor (no shear, shadow or structural motion): the
    plant's own aerodynamics at equilibrium of the dynamic-inflow states.

    ``SteadyRotor(p)(wind_speed, rotor_speed, pitch, ice=0) -> dict(torque N m, thrust N,
    power W, cp, ct, tsr)``.  Thrust is along the shaft, per the element normal loads.
    """

    def __init__(self, p: TurbineParams, rho: float | None = None):
        self.p = p
        self.rho = p.air_density if rho is None else rho
        self.geo = element_geometry(p)
        n = self.geo.r.size
        un, ut = ca.MX.sym("u_n", n), ca.MX.sym("u_t", n)
        v, om, th, ice, rho = (ca.MX.sym(s) for s in ("v", "om", "th", "ice", "rho"))
        v0n = v * np.cos(p.precone) * np.cos(p.shaft_tilt) * ca.DM.ones(n)
        e = element_aero(self.geo, polar_function(p), v0n, om, th, un, ut, ice, rho)
        B = p.n_blades
        torque = B * ca.sum1(e["p_t"] * self.geo.rp * self.geo.dr)
        thrust = B * ca.sum1(e["p_n"] * np.cos(p.precone) * self.geo.dr)
        self.qs = ca.Function("qs", [un, ut, v, om, th, ice, rho],
                              [e["u_n_qs"], e["u_t_qs"], torque, thrust])

    def __call__(self, wind_speed, rotor_speed, pitch, ice=0.0):
        n = self.geo.r.size
        args = (wind_speed, rotor_speed, pitch, ice, self.rho)
        u_n, u_t, res = solve_induction(self.qs, 0.3 * wind_speed * np.ones(n), np.zeros(n), *args)
        _, _, torque, thrust = self.qs(u_n, u_t, *args)
        torque, thrust = float(torque), float(thrust)
        q = 0.5 * self.rho * self.p.rotor_area * wind_speed ** 2
        return {"torque": torque, "thrust": thrust, "power": torque * rotor_speed,
                "cp": torque * rotor_speed / (q * wind_speed), "ct": thrust / q,
                "tsr": rotor_speed * self.p.tip_radius / wind_speed, "residual": res,
                "u_n": u_n, "u_t": u_t}
