"""Double inverted pendulum on a cart (physics only, CasADi expressions).

Equations: Bogdanov, "Optimal control of a double inverted pendulum on a cart", OGI technical
report CSE-04-006, 2004:  D(q) qdd + C(q, qd) qd + G(q) = H u,  q = (x, theta1, theta2), angles
measured from upright, uniform rods.  Optional torsional springs and dampers act at the two
revolute joints (cart-link1 on theta1, link1-link2 on the relative angle theta2 - theta1); they
are the plant/model mismatch of the paper (Bottasso et al. 2006, Fig. 7).

State  x = (cart position m, theta1 rad, theta2 rad, cart velocity m/s, theta1 rate rad/s,
           theta2 rate rad/s), shape (6,).  Control u = horizontal force on the cart, N, shape (1,).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import casadi as ca

from cosim.models.parameters import from_dict
from cosim.models.reduced import ReducedModel

STATE_NAMES = ("x", "theta1", "theta2", "v", "omega1", "omega2")
CONTROL_NAMES = ("force",)
#: units of the states and the control (FMI spelling, see ``cosim.models.units``)
UNITS = {"x": "m", "theta1": "rad", "theta2": "rad", "v": "m/s", "omega1": "rad/s",
         "omega2": "rad/s", "force": "N"}


@dataclass(frozen=True)
class PendulumParams:
    """Physical parameters (SI).  Defaults: Bogdanov 2004, Sec. 2 (m0 = 1.5, m1 = 0.5, m2 = 0.75 kg,
    L1 = 0.5, L2 = 0.75 m, g = 9.8 m/s^2).  Joint springs/dampers default to zero (no mismatch)."""

    m0: float = 1.5      # cart mass, kg
    m1: float = 0.5      # lower link mass, kg
    m2: float = 0.75     # upper link mass, kg
    L1: float = 0.5      # lower link length, m
    L2: float = 0.75     # upper link length, m
    g: float = 9.8       # gravity, m/s^2
    k1: float = 0.0      # joint-1 spring (cart-link1), N m/rad
    k2: float = 0.0      # joint-2 spring (link1-link2 relative angle), N m/rad
    c1: float = 0.0      # joint-1 damper, N m s/rad
    c2: float = 0.0      # joint-2 damper, N m s/rad
    cart_friction: float = 0.0  # viscous cart friction, N s/m

    def as_dict(self) -> dict[str, float]:
        return asdict(self)

    @classmethod
    def from_dict(cls, values: dict) -> "PendulumParams":
        """The parameters from a dict of numbers (ValueError for unknown keys)."""
        return from_dict(cls, values, "pendulum")


def mass_matrix(q, p: PendulumParams):
    """D(q), 3x3 CasADi expression."""
    d1 = p.m0 + p.m1 + p.m2
    d2 = (p.m1 / 2 + p.m2) * p.L1
    d3 = p.m2 * p.L2 / 2
    d4 = (p.m1 / 3 + p.m2) * p.L1 ** 2
    d5 = p.m2 * p.L1 * p.L2 / 2
    d6 = p.m2 * p.L2 ** 2 / 3
    c1, c2, c12 = ca.cos(q[1]), ca.cos(q[2]), ca.cos(q[1] - q[2])
    return ca.vertcat(
        ca.horzcat(d1, d2 * c1, d3 * c2),
        ca.horzcat(d2 * c1, d4, d5 * c12),
        ca.horzcat(d3 * c2, d5 * c12, d6),
    )


def generalized_forces(q, qd, u, p: PendulumParams):
    """Right-hand side H u - C(q, qd) qd - G(q) + joint spring/damper torques, 3x1 expression."""
    d2 = (p.m1 / 2 + p.m2) * p.L1
    d3 = p.m2 * p.L2 / 2
    d5 = p.m2 * p.L1 * p.L2 / 2
    f1 = (p.m1 / 2 + p.m2) * p.L1 * p.g
    f2 = p.m2 * p.L2 * p.g / 2
    s1, s2, s12 = ca.sin(q[1]), ca.sin(q[2]), ca.sin(q[1] - q[2])
    Cqd = ca.vertcat(
        -d2 * s1 * qd[1] ** 2 - d3 * s2 * qd[2] ** 2,
        d5 * s12 * qd[2] ** 2,
        -d5 * s12 * qd[1] ** 2,
    )
    G = ca.vertcat(0, -f1 * s1, -f2 * s2)
    # joint torques: spring/damper on joint 1 (absolute theta1) and joint 2 (theta2 - theta1)
    rel = q[2] - q[1]
    rel_d = qd[2] - qd[1]
    tau1 = -p.k1 * q[1] - p.c1 * qd[1]
    tau2 = -p.k2 * rel - p.c2 * rel_d
    joint = ca.vertcat(-p.cart_friction * qd[0], tau1 - tau2, tau2)
    return ca.vertcat(u[0], 0, 0) - Cqd - G + joint


def dynamics(x, u, p: PendulumParams = PendulumParams()):
    """State derivative xdot = f(x, u), 6x1 CasADi expression (x: 6, u: 1)."""
    q, qd = x[0:3], x[3:6]
    qdd = ca.solve(mass_matrix(q, p), generalized_forces(q, qd, u, p))
    return ca.vertcat(qd, qdd)


def dynamics_function(p: PendulumParams = PendulumParams()) -> ca.Function:
    """CasADi Function f(x[6], u[1]) -> xdot[6]."""
    x = ca.SX.sym("x", 6)
    u = ca.SX.sym("u", 1)
    return ca.Function("pendulum_dynamics", [x, u], [dynamics(x, u, p)], ["x", "u"], ["xdot"])


def linearize(p: PendulumParams = PendulumParams(), x0=None, u0=None):
    """A (6x6), B (6x1) numpy arrays of the dynamics at (x0, u0), default upright at rest."""
    import numpy as np

    x = ca.SX.sym("x", 6)
    u = ca.SX.sym("u", 1)
    f = dynamics(x, u, p)
    jac = ca.Function("pendulum_jacobians", [x, u], [ca.jacobian(f, x), ca.jacobian(f, u)])
    x0 = np.zeros(6) if x0 is None else np.asarray(x0, float)
    u0 = np.zeros(1) if u0 is None else np.asarray(u0, float)
    A, B = jac(x0, u0)
    return np.array(A), np.array(B)


def reduced_model(p: PendulumParams | None = None, force_limit: float = 50.0, **params):
    """The pendulum as a ``ReducedModel`` (no disturbances); force bounded by +-force_limit N.

    Parameters are a ``PendulumParams`` or its field names as keywords (``k1=30.0``)."""
    if p is None:
        p = PendulumParams.from_dict(params)
    elif params:
        p = PendulumParams.from_dict({**p.as_dict(), **params})

    x = ca.SX.sym("x", 6)
    u = ca.SX.sym("u", 1)
    w = ca.SX.sym("w", 0)
    f = ca.Function("pendulum_f", [x, u, w], [dynamics(x, u, p)], ["x", "u", "w"], ["xdot"])
    return ReducedModel(
        name="pendulum",
        state_names=STATE_NAMES,
        control_names=CONTROL_NAMES,
        f=f,
        u_lb=[-force_limit],
        u_ub=[force_limit],
        x_scale=[0.5, 0.2, 0.2, 1.0, 1.0, 1.0],
        u_scale=[10.0],
        params=p,
        units=dict(UNITS),
    )
