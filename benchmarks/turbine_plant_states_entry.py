"""The exact-state turbine NMPC entry (the paper's setting: information = "plant_states", the
plant's six states, their exact ``der_*`` rates and the hub-height wind, no noise, no delay) as a
``--set`` for scenarios/wind_turbulence.toml or wind_ecg.toml.  It was those scenarios' ``nmpc``
sweep entry until they moved to equal information (every controller on turbine_sensors); the
benchmarks measured on it (turbine_default_seeds.py, fig3_nmpc_entry.py) keep reading it here.
"""
from __future__ import annotations

STATES = ("rotor_speed", "tower_top_disp", "tower_top_vel", "pitch", "pitch_rate", "gen_torque")

#: the ``--set`` of the exact-state adaptive NMPC (controllers/turbine/nmpc.py)
PLANT_STATES_NMPC = {
    "components.ctrl.controller": "nmpc_turbine",
    "components.ctrl.step": 0.05,
    "components.ctrl.parameters": {"adaptive": True, "information": "plant_states"},
    "connections": ["wind.wind_speed -> plant.wind_speed", "wind.wind_speed -> ctrl.wind_speed"]
    + [f"plant.{s} -> ctrl.{s}" for s in STATES]
    + [f"plant.der_{s} -> ctrl.der_{s}" for s in STATES]
    + ["ctrl.pitch_command -> plant.pitch_command",
       "ctrl.gen_torque_command -> plant.gen_torque_command"],
}


def plant_states_set() -> dict:
    """A fresh copy of PLANT_STATES_NMPC (callers update its parameters)."""
    return {k: (dict(v) if isinstance(v, dict) else list(v) if isinstance(v, list) else v)
            for k, v in PLANT_STATES_NMPC.items()}
