"""The rotor-effective wind from the reduced model's rotor equation (``wind_estimator``) and the
defect network's learnt rotor acceleration that the inversion subtracts (``RotorDefect``).
"""
from __future__ import annotations

from typing import Any, Callable

import casadi as ca
import numpy as np

from cosim.controllers.turbine.power_model import turbine_params_of
from cosim.models.reduced import ReducedModel


def wind_estimator(model: ReducedModel, newton_steps: int = 4) -> ca.Function:
    """Function (x (6,), rotor acceleration (rad/s^2), guess (m/s)) -> rotor-effective wind
    (m/s): the v that balances the reduced model's rotor equation
    M_a(Omega, theta, v - xdot_T) = J dOmega/dt + N T_g, by ``newton_steps`` Newton steps from the
    guess (steps limited to +-3 m/s, +3 m/s where dM_a/dv <= 0; the result clipped to 3-40 m/s)."""
    prm = turbine_params_of(model)
    x = ca.MX.sym("x", model.nx)
    acc = ca.MX.sym("acc")
    v = ca.MX.sym("v")
    target = prm.turbine.drivetrain_inertia * acc + prm.gear_ratio * x[5]
    r = prm.aero(x, v)[0] - target
    newton = ca.Function("newton", [x, acc, v], [r, ca.jacobian(r, v)])
    vk = v
    for _ in range(newton_steps):
        rk, dk = newton(x, acc, vk)
        # the physical branch is the one where the torque grows with the wind; below it (the
        # clipped high-TSR end of the table at large pitch) the torque falls with the wind and
        # Newton would walk down: step up by 3 m/s instead
        step = ca.if_else(dk > 1.0, rk / dk, -3.0)
        vk = ca.fmin(ca.fmax(vk - ca.fmin(ca.fmax(step, -3.0), 3.0), 3.0), 40.0)
    return ca.Function("wind_estimator", [x, acc, v], [vk])


class RotorDefect:
    """The defect network's learnt rotor acceleration d_net (rad/s^2) at (x, u): the term that
    makes the adaptive reduced model's rotor equation J dOmega/dt = M_a(Omega, theta, v) -
    N T_g + J d_net, so that the wind inversion balances the augmented model (pass
    dOmega/dt - d_net as the acceleration to ``wind_estimator``; with learning off, or before
    the network exists, d_net = 0 and the inversion is the reduced model's).

    model: the NMPC's ReducedModel; network: callable returning (DefectNetwork or None, its
    current parameters p_m or None).  The network's rate inputs are the kinematic rows'
    f(x, u, w), which do not depend on the wind (``w`` only fills the call); 0 when the rotor
    speed is not among its defect states.
    """

    def __init__(self, model: ReducedModel, network: Callable[[], tuple[Any, Any]]):
        self.model, self._network = model, network

    def __call__(self, x: np.ndarray, u: np.ndarray, w: np.ndarray | None = None) -> float:
        net, p_m = self._network()
        if net is None or p_m is None or 0 not in net.defect_idx:
            return 0.0
        w = np.zeros(self.model.nw) if w is None else w
        xdot = np.array(self.model.f(x, u, w)).ravel()
        i = np.concatenate([xdot[list(net.xdot_idx)], x, u])
        return float(net.predict(i, p_m)[net.defect_idx.index(0)])
