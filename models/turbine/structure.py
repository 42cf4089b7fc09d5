"""Modal structural properties: first blade flap mode and the tower fore-aft mode coupled to it.

Blade: assumed-mode model with the ElastoDyn first flap shape phi(x) = sum c_k x^k (k = 2..6,
x = span fraction, tip-normalised); modal mass m_f = int m phi^2, coupling mass m_c = int m phi,
bending stiffness k_f = int EI (phi'')^2 and centrifugal stiffening k_cf Omega^2 with
k_cf = int N1(s) phi'(s)^2 ds, N1(s) = int_s^L m(sigma) (r_hub + sigma) dsigma (Rayleigh-Ritz).

Tower + 3 blades: generalised coordinates (x_T, q_1, q_2, q_3) with mass matrix
[[M_T, m_c, m_c, m_c], [m_c, m_f, 0, 0], ...] (blade flap accelerates with the tower top) and
stiffness diag(k_T, k_f, k_f, k_f).  M_T is chosen so that the lowest coupled frequency at
standstill equals the published first tower fore-aft frequency (*derived*).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .params import TurbineParams


@dataclass(frozen=True)
class ModalProps:
    m_f: float        # kg, blade flap modal mass (tip-normalised)
    m_c: float        # kg, int m phi ds
    k_f: float        # N/m, flap bending stiffness
    k_cf: float       # N s^2/m (x Omega^2), centrifugal stiffening
    c_f: float        # N s/m, flap structural damping
    M_T: float        # kg, tower-top generalised mass (includes the blades' rigid mass)
    k_T: float        # N/m
    c_T: float        # N s/m
    phi_el: np.ndarray    # mode shape at the aerodynamic elements (ne,)
    mass_el: np.ndarray   # lumped blade mass at the aerodynamic elements, kg (ne,)
    f_flap0: float    # Hz, flap frequency at standstill (uncoupled)


def _shape(x, c):
    phi = sum(ck * x ** (k + 2) for k, ck in enumerate(c))
    d1 = sum((k + 2) * ck * x ** (k + 1) for k, ck in enumerate(c))
    d2 = sum((k + 2) * (k + 1) * ck * x ** k for k, ck in enumerate(c))
    return phi, d1, d2


def modal_props(p: TurbineParams) -> ModalProps:
    b = p.blade
    L = p.tip_radius - p.hub_radius
    x = np.linspace(0.0, 1.0, 2001)
    s = x * L
    m = np.interp(x, b.struct_x, b.struct_mass)
    ei = np.interp(x, b.struct_x, b.struct_ei_flap)
    phi, d1, d2 = _shape(x, b.flap_shape)
    d1, d2 = d1 / L, d2 / L ** 2
    m_f = np.trapezoid(m * phi ** 2, s)
    m_c = np.trapezoid(m * phi, s)
    k_f = np.trapezoid(ei * d2 ** 2, s)
    # N1(s) = int_s^L m (r_hub + sigma) dsigma  (centrifugal force per Omega^2)
    g = m * (p.hub_radius + s)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (g[1:] + g[:-1]) * np.diff(s))])
    n1 = cum[-1] - cum
    k_cf = np.trapezoid(n1 * d1 ** 2, s)
    c_f = 2.0 * b.flap_damping * np.sqrt(k_f * m_f)
    # tower generalised mass from the coupled standstill frequency
    k_T = p.tower_stiffness
    w_t = 2 * np.pi * p.tower_freq
    B = p.n_blades
    # det([[k_T - w^2 M, -w^2 m_c B], [-w^2 m_c, k_f - w^2 m_f]]) = 0 for the collective flap mode
    M_T = (k_T - w_t ** 2 * B * w_t ** 2 * m_c ** 2 / (k_f - w_t ** 2 * m_f)) / w_t ** 2
    c_T = 2.0 * p.tower_damping * np.sqrt(k_T * M_T)
    xe = (b.r - p.hub_radius) / L
    phi_el = _shape(xe, b.flap_shape)[0]
    mass_el = np.interp(xe, b.struct_x, b.struct_mass) * b.dr
    return ModalProps(m_f=m_f, m_c=m_c, k_f=k_f, k_cf=k_cf, c_f=c_f, M_T=M_T, k_T=k_T, c_T=c_T,
                      phi_el=phi_el, mass_el=mass_el, f_flap0=np.sqrt(k_f / m_f) / (2 * np.pi))


def structural_frequencies(p: TurbineParams, rotor_speed: float = 0.0) -> dict:
    """Undamped natural frequencies (Hz) of the structural model: tower (lowest coupled),
    collective and asymmetric flap, and the free-free drive-train torsion."""
    mp = modal_props(p)
    B = p.n_blades
    M = np.diag([mp.M_T] + [mp.m_f] * B)
    M[0, 1:] = mp.m_c
    M[1:, 0] = mp.m_c
    kf = mp.k_f + mp.k_cf * rotor_speed ** 2
    K = np.diag([mp.k_T] + [kf] * B)
    w2 = np.sort(np.real(np.linalg.eigvals(np.linalg.solve(M, K))))
    f = np.sqrt(w2) / (2 * np.pi)
    J_g_lss = p.gear_ratio ** 2 * p.gen_inertia
    w_dt = np.sqrt(p.shaft_stiffness * (1 / p.rotor_inertia + 1 / J_g_lss))
    return {"tower": f[0], "flap_asym": f[1], "flap_coll": f[-1], "drivetrain": w_dt / (2 * np.pi)}
