"""Model Exchange of the compiled plant FMUs against their Co-Simulation RK4, by sub-step.

    python benchmarks/compiled_me_accuracy.py [--plant nrel5mw windpact15 helicopter] [--json]

For each plant: fmpy's CVode on the ME interface (rtol 1e-10, and 1e-12 for CVode's own error)
and the CS interface at RK4 sub-steps of 2, 1, 0.5 and 0.25 ms, 2 s (turbines: 14 m/s from a
steady inflow, inputs constant, with and without the tower shadow) or 4 s (helicopter: 8600 kg,
5 m hover, engine 1 failing at 0.3 s, collective 0.19 rad, cyclic 0.004 rad).  Printed: the
largest |ME - CS(h)| over the signals, each scaled by its largest |CS| (the figures quoted in
tests/fmus/test_compiled_model_exchange.py and docs/howto/bundled-plants.md).
"""
from __future__ import annotations

import argparse
import json

import numpy as np

TURBINE = (["rotor_speed", "tower_top_disp", "thrust", "aero_torque", "root_flap_moment_1",
            "elec_power", "azimuth", "gen_torque"],
           {"rotor_speed_0": 1.25, "pitch_0": 0.08, "gen_torque_0": 40000.0, "wind_speed": 14.0,
            "pitch_command": 0.08, "gen_torque_command": 41000.0}, 2.0)
HELICOPTER = (["x", "h", "vx", "vz", "theta", "q", "Omega", "a1", "lambda_i", "P_1", "P_2",
               "I_gov", "P_e", "T", "k_G"],
              {"mass": 8600.0, "failure_time": 0.3, "hover_height": 5.0}, 4.0)
STEPS = (2e-3, 1e-3, 5e-4, 2.5e-4)


def _error(a, b, names) -> float:
    return max(float(np.max(np.abs(a[n][1:] - b[n][1:])) / np.max(np.abs(b[n]))) for n in names)


def compare(path: str, names, start: dict, stop: float, signal=None) -> dict:
    """{"me_rtol": CVode 1e-10 vs 1e-12, "<h>": |ME - CS(h)|} (relative, see the docstring)."""
    from fmpy import simulate_fmu

    def me(rtol):
        return simulate_fmu(path, fmi_type="ModelExchange", stop_time=stop, output_interval=0.01,
                            relative_tolerance=rtol, start_values=start, output=names,
                            record_events=False, input=signal)

    ref = me(1e-10)
    out = {"me_rtol": _error(me(1e-12), ref, names)}
    for h in STEPS:
        cs = simulate_fmu(path, stop_time=stop, step_size=0.01, output_interval=0.01,
                          start_values={**start, "internal_step": h}, output=names, input=signal)
        out[f"{h * 1e3:g} ms"] = _error(ref, cs, names)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plant", nargs="+", default=["nrel5mw", "windpact15", "helicopter"])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rows = {}
    for plant in args.plant:
        if plant == "helicopter":
            from cosim.fmus.helicopter import build_compiled

            names, start, stop = HELICOPTER
            signal = np.array([(0.0, 0.19, 0.004), (stop, 0.19, 0.004)],
                              dtype=[("time", float), ("collective", float), ("cyclic", float)])
            rows[plant] = compare(str(build_compiled()), names, start, stop, signal)
        else:
            from cosim.fmus.turbine import build_compiled as build_turbine

            names, start, stop = TURBINE
            path = str(build_turbine(plant))
            rows[plant] = compare(path, names, start, stop)
            rows[f"{plant} (no tower shadow)"] = compare(path, names,
                                                         {**start, "tower_shadow": 0.0}, stop)
    for name, row in rows.items():
        print(f"{name:30s} " + "  ".join(f"{k} {v:.2e}" for k, v in row.items()))
    if args.json:
        print(json.dumps(rows))


if __name__ == "__main__":
    main()
