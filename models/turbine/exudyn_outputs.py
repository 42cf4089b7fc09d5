"""The outputs of the flexible NREL 5-MW (``exudyn_nrel5mw.FlexibleTurbine.outputs``): the
plant's ``OUTPUT_NAMES`` (``plant.py``) and ``EXTRA_OUTPUTS`` from exudyn's coordinates, the
blade-element loads and the actuator states.
"""
from __future__ import annotations

import math

import numpy as np

B = 3
EXTRA_OUTPUTS = ("tip_edge_disp_1", "tip_edge_disp_2", "tip_edge_disp_3",
                 "root_edge_moment_1", "root_edge_moment_2", "root_edge_moment_3")


def turbine_outputs(ft, wind=None) -> dict:
    """Output values (plant.OUTPUT_NAMES + EXTRA_OUTPUTS) of the FlexibleTurbine ``ft`` at its
    current state; wind (m/s): the hub wind, None: the one held over the last step."""
    p, mbs, t = ft.p, ft.mbs, ft.tree
    wind = ft.effective_wind(ft._wind if wind is None else wind)
    q, qd = ft.coordinates()
    e = ft.aero_loads(wind, ft.q)
    rp, dr = ft.geo.rp, ft.geo.dr
    om = float(qd[ft.i_gen] + qd[ft.i_shaft])
    wg = p.gear_ratio * float(qd[ft.i_gen])
    tg = ft.gen_torque
    aero_torque = float(np.sum(e["p_t"] * rp * dr))
    thrust = float(np.sum(e["p_n"] * dr) * math.cos(p.precone))
    pos, vel, a_rot = ft.kinematics()
    N = ft.geo.r.size
    frames = [a_rot @ rb for rb in ft.r_blade]
    top = [pos[-1], vel[-1], np.array(mbs.GetSensorValues(ft.s_top_acc))]
    az = math.fmod(float(q[ft.i_gen] + q[ft.i_shaft]), 2 * math.pi)
    y = {"rotor_speed": om, "gen_speed": wg, "azimuth": az + 2 * math.pi if az < 0 else az,
         "pitch": float(ft.pitch_state[0]), "pitch_rate": float(ft.pitch_state[1]),
         "gen_torque": tg, "elec_power": p.gen_efficiency * tg * wg,
         "aero_torque": aero_torque, "aero_power": aero_torque * om, "thrust": thrust,
         "tower_top_disp": float(top[0][0] - ft.top0[0]), "tower_top_vel": float(top[1][0]),
         "tower_top_acc": float(top[2][0]), "shaft_twist": float(q[ft.i_shaft]),
         "tip_speed_ratio": om * p.tip_radius / max(wind, 0.1),
         "rotor_speed_rate": ft._rotor_acc, "wind_speed_out": wind}
    th = float(ft.pitch_state[0])
    for b in range(B):
        rel = frames[b].T @ (pos[N + b] - pos[N + B + b])
        y[f"tip_flap_disp_{b + 1}"] = float(rel[0])
        y[f"tip_edge_disp_{b + 1}"] = float(-rel[1])
        i1, i2 = ft.i_root[b]
        m1 = ft._kp0[i1] * q[i1] + ft._kd0[i1] * qd[i1]    # about the hinge y (flap)
        m2 = ft._kp0[i2] * q[i2] + ft._kd0[i2] * qd[i2]    # about the hinge x (edge)
        ang = th + t.blade_disc.twist[0]        # hinge axes turned about -z by pitch + twist
        c, s = math.cos(ang), math.sin(ang)
        # out-of-plane (positive: tip downwind) and in-plane (positive: tip towards the
        # direction of rotation) moments at the innermost hinge, coned blade frame
        y[f"root_flap_moment_{b + 1}"] = float(m1 * c - m2 * s)
        y[f"root_edge_moment_{b + 1}"] = float(m1 * s + m2 * c)
    y.update({"der_rotor_speed": ft._rotor_acc, "der_tower_top_disp": y["tower_top_vel"],
              "der_tower_top_vel": y["tower_top_acc"], "der_pitch": y["pitch_rate"],
              "der_pitch_rate": float(ft.pitch_acc), "der_gen_torque": ft.torque_rate})
    return y
