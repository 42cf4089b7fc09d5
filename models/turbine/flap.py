"""Collective blade-flap mode for the reduced turbine model (``reduced.py``, ``flap=True``).

The structural data are the plant's (``structure.modal_props``: the ``nrel5mw`` plant couples the
tower fore-aft mode with the first flap mode of every blade through the same ModalProps).  With
all three blades flapping together (q_1 = q_2 = q_3 = q, tip-normalised tip deflection, m) the
plant's mass matrix [[M_T, m_c, m_c, m_c], [m_c, m_f, 0, 0], ...] reduces to

    [[M_T, B m_c], [m_c, m_f]] (xddot_T, qddot) = (F_T - c_T xdot_T - k_T x_T,
                                                   f_b - c_f qdot - (k_f + k_cf Omega^2) q)

(first row: the tower equation; second row: one blade's flap equation), the collective subspace
of the plant's 4 x 4 system: its two frequencies are the plant's tower and collective-flap
frequencies (``collective_matrices``).

Aerodynamic coupling, three constants from the plant's own BEM and mode shape
(``flap_coupling``), computed at region-3 operating points (12, 15, 18, 22 m/s) and averaged:
- load fraction gamma: the flap generalised force of one blade is f_b = gamma F / (B
  cos(precone)), F the rotor thrust (the plant's f_blade = sum(f_n phi), thrust = cos(precone)
  times the sum over blades of sum(f_n); f_n the elements' normal loads, phi the plant's mode
  shape at the aerodynamic elements ``ModalProps.phi_el``).  Only changes of f_b act (the steady
  deflection is in the tables, below), so gamma is the incremental fraction d sum(f_n phi) /
  d sum(f_n): 0.33-0.34 for a wind step and 0.41-0.43 for a pitch step at 12-22 m/s (the mean
  of the two is used, 0.38); the static fraction sum(f_n phi) / sum(f_n) falls from 0.39 to
  0.13 over the same winds, as the outboard load unloads with pitch, so it would be wrong here;
- velocity factors eta_T, eta_Q: an element moving with the flap velocity phi qdot sees the wind
  lowered by phi qdot; the rotor-effective reduction is eta qdot, with eta the ratio of the
  thrust (torque) change for v0n_i = V - eps phi_i to that for V - eps (quasi-steady induction,
  the same equilibrium as the Cp/Ct tables; central differences): eta_T 0.33, eta_Q 0.35.
  (eta_T equals the wind-step load fraction to 0.1 %: BEM annuli are independent, so the
  element-load Jacobian is diagonal and the two ratios are the same sum.)  The reduced model
  reads the thrust at v_T = w - xdot_T - eta_T qdot and the torque at v_Q = w - xdot_T -
  eta_Q qdot.
- residual aerodynamic damping c_a: through v_T the mode damps itself by gamma eta_T dF/dv per
  blade, but the BEM's self-damping is sum(d f_n / dv phi^2), larger (Cauchy-Schwarz: the product
  of two weighted means of phi is below the weighted mean of phi^2): 4.7-4.9 kN s/m against
  3.2-3.4 kN s/m at 15-22 m/s.  The difference c_a = sum(d f_n / dv phi^2) - gamma eta_T
  d sum(f_n) / dv (1.5 kN s/m, 0.18 of critical at rated speed) is added to the flap row as a
  viscous term -c_a qdot.  Without it the model's flap resonance is too sharp: on the exudyn
  plant in open loop at 22 m/s (``benchmarks/turbine_pitch_response.py``) the 0.7 Hz flap
  amplitude per pitch is 1.53x the plant's, with it about 1.0x.

The coupling acts through the flap velocity only: the Cp/Ct tables were identified from the
flexible plants in steady state, so the steady flap deflection is already in them; at rest
(qdot = 0) the variant's rotor, tower, pitch and torque rows equal the 6-state model's.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from .bem import element_aero, element_geometry, polar_function, solve_induction
from .params import TurbineParams, turbine_params
from .structure import ModalProps, modal_props

#: region-3 winds (m/s) at which the coupling constants are computed and averaged
COUPLING_WINDS = (12.0, 15.0, 18.0, 22.0)


@dataclass(frozen=True)
class FlapCoupling:
    """Aerodynamic coupling constants of the collective flap mode (dimensionless).

    load_fraction: gamma; thrust_factor, torque_factor: eta_T, eta_Q; residual_damping: c_a
    (N s/m) (means over ``winds``); per_wind: dict name -> (n,) values at each wind of ``winds``
    (m/s).
    """

    load_fraction: float
    thrust_factor: float
    torque_factor: float
    residual_damping: float
    winds: tuple
    per_wind: dict


@dataclass(frozen=True)
class FlapModel:
    """What the reduced model needs of the flap mode: the plant's ModalProps, the coupling
    constants, the number of blades and the precone (rad)."""

    modal: ModalProps
    coupling: FlapCoupling
    n_blades: int
    precone: float

    def flap_stiffness(self, rotor_speed):
        """k_f + k_cf Omega^2 (N/m); rotor_speed rad/s (float or CasADi)."""
        return self.modal.k_f + self.modal.k_cf * rotor_speed ** 2

    @property
    def flap_damping(self) -> float:
        """c_f + c_a (N s/m): the plant's structural flap damping plus the residual aerodynamic
        self-damping of the mode (``FlapCoupling.residual_damping``)."""
        return self.modal.c_f + self.coupling.residual_damping

    def flap_force(self, thrust):
        """One blade's flap generalised force f_b = gamma F / (B cos(precone)) (N); F in N."""
        return self.coupling.load_fraction * thrust / (self.n_blades * np.cos(self.precone))

    def static_deflection(self, thrust, rotor_speed):
        """Steady collective tip deflection q = f_b / (k_f + k_cf Omega^2) (m)."""
        return self.flap_force(thrust) / self.flap_stiffness(rotor_speed)


def collective_matrices(mp: ModalProps, n_blades: int, rotor_speed: float = 0.0):
    """(M, K, C) (2 x 2, coordinates (x_T, q)) of the collective tower-flap system: rows tower and
    one blade, M = [[M_T, B m_c], [m_c, m_f]] (not symmetric: the tower row carries all B
    blades), K = diag(k_T, k_f + k_cf Omega^2), C = diag(c_T, c_f)."""
    M = np.array([[mp.M_T, n_blades * mp.m_c], [mp.m_c, mp.m_f]])
    K = np.diag([mp.k_T, mp.k_f + mp.k_cf * rotor_speed ** 2])
    C = np.diag([mp.c_T, mp.c_f])
    return M, K, C


def _operating_pitch(p: TurbineParams, wind: float) -> tuple[float, float]:
    from .operating import OperatingPoints  # lazy: pulls scipy

    op = OperatingPoints(p)(wind)
    return op["rotor_speed"], op["pitch"]


def coupling_at(p: TurbineParams, mp: ModalProps, wind: float, rotor_speed: float,
                pitch: float, eps: float = 0.05, eps_pitch: float = 1e-3) -> dict:
    """The coupling constants of one blade (module docstring) in uniform steady wind ``wind``
    (m/s, free stream) at ``rotor_speed`` (rad/s) and ``pitch`` (rad): the plant's element
    aerodynamics (``bem.element_aero``) with the induction at its quasi-steady fixed point;
    central differences with steps eps (m/s) and eps_pitch (rad).

    Returns dict: load_fraction_static sum(f_n phi) / sum(f_n); load_fraction_wind and
    load_fraction_pitch, the ratio of the changes d sum(f_n phi) / d sum(f_n) for a uniform wind
    step and for a pitch step; thrust_factor, torque_factor (eta_T, eta_Q); self_damping
    sum(d f_n / dv phi^2) (N s/m, the mode's own aerodynamic damping: the change of
    sum(f_n phi) per unit flap velocity); thrust_slope d sum(f_n) / dv (N s/m, one blade)."""
    geo = element_geometry(p)
    n = geo.r.size
    phi = np.asarray(mp.phi_el, float)
    un, ut, v0n = ca.MX.sym("u_n", n), ca.MX.sym("u_t", n), ca.MX.sym("v0n", n)
    th = ca.MX.sym("pitch")
    e = element_aero(geo, polar_function(p), v0n, rotor_speed, th, un, ut, 0.0,
                     p.air_density)
    fn = e["p_n"] * ca.DM(geo.dr)
    qs = ca.Function("flap_qs", [un, ut, v0n, th],
                     [e["u_n_qs"], e["u_t_qs"], ca.sum1(fn),
                      ca.sum1(e["p_t"] * ca.DM(geo.rp * geo.dr)), ca.sum1(fn * ca.DM(phi))])
    v_free = wind * np.cos(p.precone) * np.cos(p.shaft_tilt) * np.ones(n)

    def loads(v, theta=pitch):
        """(sum f_n N, torque N m, sum f_n phi N) at element winds v (n,), pitch theta"""
        u_n, u_t, _ = solve_induction(lambda a, b: qs(a, b, v, theta), 0.3 * v, np.zeros(n),
                                      relax=0.3, tol=1e-9, max_iter=5000)
        return np.array([float(c) for c in qs(u_n, u_t, v, theta)[2:]])

    base = loads(v_free)
    # changes per unit velocity of the structure (the wind lowered): uniform and mode-shaped
    uni = (loads(v_free - eps) - loads(v_free + eps)) / (2 * eps)
    mode = (loads(v_free - eps * phi) - loads(v_free + eps * phi)) / (2 * eps)
    dth = loads(v_free, pitch + eps_pitch) - loads(v_free, pitch - eps_pitch)
    return {"load_fraction_static": base[2] / base[0], "load_fraction_wind": uni[2] / uni[0],
            "load_fraction_pitch": dth[2] / dth[0], "thrust_factor": mode[0] / uni[0],
            "torque_factor": mode[1] / uni[1], "self_damping": -mode[2], "thrust_slope": -uni[0]}


@lru_cache(maxsize=None)
def flap_coupling(turbine: str = "nrel5mw", winds: tuple = COUPLING_WINDS) -> FlapCoupling:
    """The coupling constants of ``turbine`` (``coupling_at``) at its operating points (rated
    rotor speed and the steady pitch, ``operating.OperatingPoints``) at ``winds`` (m/s),
    averaged.  Computed once per process (about a second)."""
    p = turbine_params(turbine)
    mp = modal_props(p)
    rows = [coupling_at(p, mp, v, *_operating_pitch(p, v)) for v in winds]
    per = {k: np.array([r[k] for r in rows]) for k in rows[0]}
    gamma = 0.5 * (per["load_fraction_wind"].mean() + per["load_fraction_pitch"].mean())
    eta_t = per["thrust_factor"].mean()
    per["residual_damping"] = per["self_damping"] - gamma * eta_t * per["thrust_slope"]
    return FlapCoupling(load_fraction=float(gamma), residual_damping=float(
                        per["residual_damping"].mean()),
                        thrust_factor=float(per["thrust_factor"].mean()),
                        torque_factor=float(per["torque_factor"].mean()),
                        winds=tuple(winds), per_wind=per)


def flap_model(turbine: str = "nrel5mw") -> FlapModel:
    """The FlapModel of ``turbine``: the plant's ModalProps (``structure.modal_props``, the same
    function the ``nrel5mw`` plant calls) and ``flap_coupling``."""
    p = turbine_params(turbine)
    return FlapModel(modal=modal_props(p), coupling=flap_coupling(turbine),
                     n_blades=p.n_blades, precone=p.precone)
