"""Speed of the bundled wind-turbine plant FMU alone: wall time per communication step and
real-time factor of a run through the same component and master as ``cosim run``
(``cosim.run.run_scenario``), with the baseline PI (Jonkman et al. 2009, cosim.controllers.turbine.pi)
in a sinusoidally varying wind (18 +- 2 m/s, period 20 s).

    python benchmarks/turbine_plant_speed.py [--turbine nrel5mw] [--stop 300] [--step 0.02]

Last line: one JSON object (turbine, steps, step, wall_s, ms_per_step, plant_ms_per_step, rtf).
"""
from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path


def scenario(turbine: str, stop: float, step: float) -> dict:
    return {
        "name": "turbine_plant_speed", "seed": 0,
        "connections": ["wind.value -> plant.wind_speed", "plant.gen_speed -> ctrl.gen_speed",
                        "plant.pitch -> ctrl.pitch", "ctrl.pitch_command -> plant.pitch_command",
                        "ctrl.gen_torque_command -> plant.gen_torque_command"],
        "simulation": {"stop_time": stop, "step": step, "algorithm": "gauss-seidel",
                       "component_timing": True},
        "components": {
            "plant": {"plant": turbine, "parameters": {"pitch_0": 0.25, "init_steady": 1}},
            "wind": {"source": "sine", "parameters": {"offset": 18.0, "amplitude": 2.0,
                                                       "frequency_hz": 0.05}},
            "ctrl": {"controller": "turbine_pi", "parameters": {"turbine": turbine}},
        },
        "output": {"plots": False},
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--turbine", default="nrel5mw")
    ap.add_argument("--stop", type=float, default=300.0)
    ap.add_argument("--step", type=float, default=0.02)
    args = ap.parse_args(argv)
    from cosim.run.scenario_runner import run_scenario

    with tempfile.TemporaryDirectory() as tmp:
        res = run_scenario(scenario(args.turbine, args.stop, args.step), Path(tmp) / "run")
        if not res.ok:
            raise SystemExit(f"run failed: {res.error}")
        m = json.loads((Path(tmp) / "run" / "metrics.json").read_text())
    steps = round(args.stop / args.step)
    wall = m["wall_time_s"]
    plant = m["component_wall_time_s"]["plant"]
    out = {"turbine": args.turbine, "steps": steps, "step": args.step, "wall_s": wall,
           "ms_per_step": 1e3 * wall / steps, "plant_ms_per_step": 1e3 * plant / steps,
           "rtf": wall / args.stop}
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
