"""Largest differences between the FMI 3.0 FMUs and what they reproduce (no timings).

``python benchmarks/fmi3_agreement.py`` prints one JSON object:

- ``plants``: each compiled plant's FMI 3.0 FMU against its FMI 2.0 compiled FMU, in fmpy's
  ``simulate_fmu`` (0.3 s, 10 ms output, Co-Simulation; the pendulum and the helicopter also
  Model Exchange under CVode, rtol 1e-10): max |a - b| / (1 + |b|) over every output and time;
- ``pendulum_lqr_plant``: ``cosim run scenarios/pendulum_lqr.toml`` (1 s) with the compiled
  pendulum as FMI 3.0 vs FMI 2.0 FMU (``cs``, and ``me`` under CVode), max absolute difference
  over every result column;
- ``controllers``: the LQR (1 s) and neural controller (0.3 s) exported with ``--fmi 3`` in
  ``cosim run`` in place of the Python controller, jacobi and gauss-seidel, max absolute
  difference over every result column but timings.
"""
from __future__ import annotations

import json
import sys
import tempfile
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
START = {"pendulum": {"theta1_0": 0.1, "k1": 3.0}, "nrel5mw": {"rotor_speed_0": 1.25, "pitch_0": 0.08},
         "windpact15": {"pitch_0": 0.1},
         "helicopter": {"mass": 8600.0, "hover_height": 10.0, "failure_time": 0.1, "internal_step": 0.004}}
INPUTS = {"pendulum": {"force": 2.0},
          "nrel5mw": {"wind_speed": 14.0, "pitch_command": 0.08, "gen_torque_command": 41000.0},
          "windpact15": {"wind_speed": 16.0, "pitch_command": 0.1},
          "helicopter": {"collective": 0.18, "cyclic": 0.0}}


def _builders(plant):
    from cosim.fmus import helicopter, pendulum, turbine

    if plant in ("pendulum", "helicopter"):
        return lambda fmi: (pendulum if plant == "pendulum" else helicopter).build_compiled(fmi=fmi)
    return lambda fmi: turbine.build_compiled(plant, fmi=fmi)


def plant_difference(plant: str, fmi_type: str) -> float:
    from fmpy import simulate_fmu

    u = INPUTS[plant]
    table = np.array([(0.0, *u.values()), (1.0, *u.values())],
                     dtype=[("time", float)] + [(k, float) for k in u])
    kw = dict(fmi_type=fmi_type, stop_time=0.3, output_interval=0.01, relative_tolerance=1e-10,
              start_values=START[plant], input=table)
    build = _builders(plant)
    a, b = simulate_fmu(str(build(3)), **kw), simulate_fmu(str(build(2)), **kw)
    names = [n for n in b.dtype.names if n != "time"]
    a, b = np.array([a[n] for n in names]), np.array([b[n] for n in names])
    return float(np.max(np.abs(a - b) / (1.0 + np.abs(b))))


def _max_diff(a, b) -> float:
    keys = [k for k in a.series if not k.endswith("_ms")]
    assert keys == [k for k in b.series if not k.endswith("_ms")]
    return float(max(np.max(np.abs(np.asarray(a.series[k]) - np.asarray(b.series[k]))) for k in keys))


def _scenario(name: str, stop: float) -> dict:
    sc = tomllib.loads((ROOT / "scenarios" / name).read_text())
    sc.pop("procedure", None)
    sc["simulation"]["stop_time"] = stop
    return sc


def plant_in_cosim_run(tmp: Path, interface: str) -> float:
    from cosim.fmus import pendulum
    from cosim.run.scenario_runner import run_scenario

    runs = []
    for fmi in (2, 3):
        sc = _scenario("pendulum_lqr.toml", 1.0)
        sc["components"]["plant"] = {"fmu": str(pendulum.build_compiled(fmi=fmi)),
                                     "parameters": {"theta1_0": 0.1}, "interface": interface}
        runs.append(run_scenario(sc, tmp / f"plant{fmi}-{interface}", plots=False))
    return _max_diff(*runs)


def controller_differences(name: str, stop: float, tmp: Path) -> dict:
    from cosim.core import toml_writer as tomlwrite
    from cosim.export.controller_fmu import export_component
    from cosim.run.scenario_runner import run_scenario

    sc = _scenario(name, stop)
    src = tmp / name
    src.write_text(tomlwrite.dumps(sc))
    fmu = export_component(src, "ctrl", tmp / f"{Path(name).stem}3.fmu", fmi=3)
    out = {}
    for algorithm in ("jacobi", "gauss-seidel"):
        sc["simulation"]["algorithm"] = algorithm
        ours = run_scenario(sc, tmp / f"{name}-py-{algorithm}", plots=False)
        theirs = run_scenario({**sc, "components": {**sc["components"], "ctrl": {"fmu": str(fmu)}}},
                              tmp / f"{name}-fmu-{algorithm}", plots=False)
        out[algorithm] = _max_diff(ours, theirs)
    return out


def main() -> None:
    result: dict = {"plants": {}}
    for plant in START:
        result["plants"][plant] = {"CoSimulation": plant_difference(plant, "CoSimulation")}
    for plant in ("pendulum", "helicopter"):
        result["plants"][plant]["ModelExchange"] = plant_difference(plant, "ModelExchange")
    with tempfile.TemporaryDirectory() as tmp:
        result["pendulum_lqr_plant"] = {i: plant_in_cosim_run(Path(tmp), i) for i in ("cs", "me")}
        result["controllers"] = {"lqr": controller_differences("pendulum_lqr.toml", 1.0, Path(tmp)),
                                 "neural": controller_differences("pendulum_neural.toml", 0.3, Path(tmp))}
    json.dump(result, sys.stdout, indent=1)
    print()


if __name__ == "__main__":
    main()
