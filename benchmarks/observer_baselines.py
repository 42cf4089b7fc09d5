"""The disturbance observer as a non-learning baseline: regulation cost of each controller on two
plants whose joint effects the controllers' reduced model (cosim.models.pendulum) lacks.

    python benchmarks/observer_baselines.py [--plants springs mujoco nmpc_springs] [--stop-time 5]

springs: the pendulum FMU with joint springs k1 = k2 = 0.5 N m/rad (scenarios/pendulum_lqr.toml,
         the mismatch of Bottasso et al. 2006, Fig. 7), from theta1 = 0.1 rad, h = 0.01 s.
mujoco:  scenarios/pendulum_mujoco_nmpc_adaptive.toml (MuJoCo pendulum with springs, dampers,
         armature and cart friction), from theta1 = 0.1, hinge2 = -0.15 rad, h = 0.02 s.
nmpc_springs: scenarios/pendulum_nmpc_adaptive.toml (the pendulum FMU, k1 = k2 = 0.5 N m/rad),
         from theta1 = 0.1, theta2 = -0.05 rad, h = 0.02 s.
Columns (same plant, start and seed, the same measured states): LQR (the scenario's Q and R);
LQR + observer (default disturbance_states: the rate rows v, omega1, omega2; and omega1, omega2
only); on mujoco and nmpc_springs also NMPC learning off, NMPC + observer, adaptive NMPC (the
scenario's network), adaptive NMPC + observer, each observer column in both variants.
The cost is each scenario's ``regulation_cost`` metric (int x'Qx + u'Ru dt, its own Q, R).
Last line: one JSON object {plant: {column: {cost, failures}}}.
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
OBS = {"components.ctrl.parameters.disturbance_observer": True}
OMEGA = {**OBS, "components.ctrl.parameters.disturbance_states": ["omega1", "omega2"]}


def _lqr_in_place(sc: dict) -> dict:
    """The overrides that put an LQR (the scenario's Q and R) in the NMPC's place."""
    p = sc["components"]["ctrl"]["parameters"]
    conns = [c for c in sc["connections"] if "-> ctrl.der_" not in c]
    outputs = [v for v in sc["output"]["variables"] if not v.startswith("ctrl.") or v == "ctrl.force"]
    return {"components.ctrl.controller": "lqr", "connections": conns, "output.variables": outputs,
            "components.ctrl.parameters": {"model": "pendulum", "q": p["q"], "r": p["r"],
                                           "u_min": [-50.0], "u_max": [50.0]}}


def columns(plant: str) -> tuple[Path, dict, dict[str, dict]]:
    """Scenario file, common overrides and the overrides of each column."""
    if plant == "springs":
        common = {"components.plant.parameters.k1": 0.5, "components.plant.parameters.k2": 0.5}
        return SCENARIOS / "pendulum_lqr.toml", common, {
            "lqr": {}, "lqr+obs": OBS, "lqr+obs(omega)": OMEGA}
    name = {"mujoco": "pendulum_mujoco_nmpc_adaptive", "nmpc_springs": "pendulum_nmpc_adaptive"}
    path = SCENARIOS / f"{name[plant]}.toml"
    lqr = _lqr_in_place(tomllib.loads(path.read_text()))
    off = {"components.ctrl.parameters.adaptive": False}
    return path, {}, {
        "lqr": lqr, "lqr+obs": {**lqr, **OBS}, "lqr+obs(omega)": {**lqr, **OMEGA},
        "nmpc_off": off, "nmpc+obs": {**off, **OBS}, "nmpc+obs(omega)": {**off, **OMEGA},
        "adaptive": {}, "adaptive+obs": OBS, "adaptive+obs(omega)": OMEGA}


def run(plant: str, stop_time: float, out: Path) -> dict:
    from cosim.run.scenario_runner import run_scenario

    path, common, cols = columns(plant)
    results = {}
    for label, sets in cols.items():
        overrides = {**common, "simulation.stop_time": stop_time, **sets}
        if "components.ctrl.parameters" in sets:      # a whole table: fold the dotted keys in
            table = dict(sets["components.ctrl.parameters"])
            for k in [k for k in overrides if k.startswith("components.ctrl.parameters.")]:
                table[k.rsplit(".", 1)[1]] = overrides.pop(k)
            overrides["components.ctrl.parameters"] = table
        run_scenario(path, out / plant / label, overrides=overrides, plots=False)
        m = json.loads((out / plant / label / "metrics.json").read_text())
        results[label] = {"cost": m["regulation_cost"],
                          "failures": m.get("ctrl", {}).get("solver_failures", 0)}
        print(f"{plant:8s} {label:22s} cost {m['regulation_cost']:10.4f}  "
              f"failed solves {results[label]['failures']}", flush=True)
    return results


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plants", nargs="+", default=["springs", "mujoco", "nmpc_springs"],
                    choices=["springs", "mujoco", "nmpc_springs"])
    ap.add_argument("--stop-time", type=float, default=5.0)
    ap.add_argument("--out", type=Path, default=None, help="results root (default: a temp dir)")
    a = ap.parse_args(argv)
    out = a.out or Path(tempfile.mkdtemp(prefix="observer_baselines_"))
    table = {p: run(p, a.stop_time, out) for p in a.plants}
    print(json.dumps(table))
    return 0


if __name__ == "__main__":
    sys.exit(main())
