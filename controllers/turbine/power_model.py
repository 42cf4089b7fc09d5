"""The turbine reduced model with the generator power command as its second control
(``power_controlled_model``), and ``turbine_params_of`` (the turbine parameters of a reduced model).
"""
from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np

from cosim.models.reduced import ReducedModel
from cosim.models.turbine.reduced import TurbineModelParams


def turbine_params_of(model: ReducedModel) -> TurbineModelParams:
    """The model's TurbineModelParams; ValueError when it is not a turbine reduced model."""
    if not isinstance(model.params, TurbineModelParams):
        raise ValueError(f"model '{model.name}' is not a turbine reduced model")
    return model.params


def power_controlled_model(base: ReducedModel, power_max: float | None = None) -> ReducedModel:
    """``base`` (a turbine ReducedModel) with controls (pitch_command rad, gen_power_command W):
    T_c = P_c / (N max(Omega, 0.1 Omega*)).  power_max default: rated shaft power P_e / eta."""
    prm = turbine_params_of(base)
    n, om_r, p_rated = prm.gear_ratio, prm.rated_rotor_speed, prm.rated_shaft_power
    pmax = p_rated if power_max is None else float(power_max)
    x = ca.MX.sym("x", base.nx)
    u = ca.MX.sym("u", base.nu)
    w = ca.MX.sym("w", base.nw)
    tg_c = u[1] / (n * ca.fmax(x[0], 0.1 * om_r))
    f = ca.Function(f"{base.name}_power_ctrl", [x, u, w], [base.f(x, ca.vertcat(u[0], tg_c), w)],
                    ["x", "u", "w"], ["xdot"])
    dp = n * om_r * prm.turbine.gen_torque_rate_max
    return ReducedModel(
        name=f"{base.name}_power", state_names=base.state_names,
        control_names=("pitch_command", "gen_power_command"),
        disturbance_names=base.disturbance_names, f=f,
        x_lb=base.x_lb, x_ub=base.x_ub,
        u_lb=np.array([base.u_lb[0], 0.0]), u_ub=np.array([base.u_ub[0], pmax]),
        du_lb=np.array([base.du_lb[0], -dp]), du_ub=np.array([base.du_ub[0], dp]),
        x_scale=base.x_scale, u_scale=np.array([base.u_scale[0], p_rated]),
        params=replace(prm, power_max=pmax),
        units={**{k: u for k, u in base.units.items() if k != "gen_torque_command"},
               "gen_power_command": "W"})
