"""The exudyn NREL 5-MW plant FMU (``nrel5mw_exudyn`` in ``cosim.plants``) and its real-time
benchmark helper.  Built and cached like ``cosim.fmus.turbine`` (``cosim.fmi.builder.build_fmu``
with ``cosim.models`` and ``cosim.fmus`` bundled: the slave extends the ``nrel5mw`` slave); exudyn itself is imported from the running environment."""
from __future__ import annotations

from pathlib import Path

from cosim.fmi.builder import build_fmu

SLAVE_SCRIPT = Path(__file__).with_name("exudyn_slave.py")


#: units of the variables this plant adds to the ``nrel5mw`` slave's (``turbine_slave.UNITS``)
EXTRA_UNITS = {**{f"tip_edge_disp_{k}": "m" for k in (1, 2, 3)},
               **{f"root_edge_moment_{k}": "N.m" for k in (1, 2, 3)}, "settle_time": "s",
               "blade_torsion": "1"}


def build(force: bool = False) -> Path:
    """Path of the (cached) exudyn NREL 5-MW plant FMU."""
    from cosim.fmus.turbine_slave import DISPLAY_UNITS, UNITS  # lazy: pulls casadi

    display = {**DISPLAY_UNITS, **{f"root_edge_moment_{k}": "kN.m" for k in (1, 2, 3)}}
    return build_fmu(SLAVE_SCRIPT, packages=("cosim.core", "cosim.models", "cosim.fmus"),
                     units={**UNITS, **EXTRA_UNITS}, display_units=display, force=force)


STEADY_OUTPUTS = ("rotor_speed", "elec_power", "aero_power", "thrust", "tower_top_disp",
                  "tip_flap_disp_1")


def steady_run(build_fn, wind: float, t_end: float = 10.0, extra=(), step: float = 0.05,
               start=None):
    """Run a turbine plant FMU (``build_fn()`` -> path) in fmpy with fixed inputs at the
    ``nrel5mw`` operating point of ``wind`` (m/s) (``start``: further start values, e.g.
    ``{"blade_torsion": 1}``); return (means of STEADY_OUTPUTS over the last 4 s, the full
    result array)."""
    import numpy as np
    from fmpy import simulate_fmu

    from cosim.models.turbine.operating import operating_point  # lazy: pulls casadi, scipy

    op = operating_point("nrel5mw", wind)
    start = {"rotor_speed_0": op["rotor_speed"], "pitch_0": op["pitch"],
             "gen_torque_0": op["gen_torque"], "wind_speed": wind,
             "pitch_command": op["pitch"], "gen_torque_command": op["gen_torque"], **(start or {})}
    res = simulate_fmu(str(build_fn()), stop_time=t_end, step_size=step, output_interval=step,
                       start_values=start, output=list(STEADY_OUTPUTS) + list(extra))
    late = res["time"] > t_end - 4.0
    return {k: float(np.mean(res[k][late])) for k in STEADY_OUTPUTS}, res
