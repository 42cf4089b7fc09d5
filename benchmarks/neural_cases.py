"""Neural control on six pendulum cases beside its learning-off twin, the LQR and the LQR with a
disturbance observer: the table of benchmarks/records/neural/README.md.

Cases (plant parameters of the bundled pendulum FMU, or the MuJoCo plant; controller model: the
spring-less, damper-less cosim.models.pendulum with Bogdanov 2004 masses):
  f6     no mismatch, theta1 = 0.15 rad (Fig. 6)          f6big  no mismatch, theta = (0.2, -0.1)
  f7     joint springs k1 = 0.5, k2 = 0.2 N m/rad (Fig. 7)  m50   masses m0, m1, m2 +50 %
  damp   joint dampers 0.05 N m s/rad, cart friction 1 N s/m   mj  scenarios/pendulum_mujoco_neural.toml
Columns (same start, seed, measurements and 10 s cost; the adaptive model (defect network) on
in every mismatched case, off in f6/f6big as in the Fig. 6 scenario):
  lqr, lqr_observer (lqr with disturbance_observer = true), neural_off (learning_rate =
  defect_learning_rate = 0), neural (default settings), neural_paper (variant = "paper", eta =
  0.1), neural_fig6 (the learning keys of scenarios/pendulum_neural.toml).

    python benchmarks/neural_cases.py [--cases f6 f7 ...] [--columns lqr neural ...] [--stop 10]
Each run writes /tmp/neural_cases/<column>_<case>/ and one JSON line to stdout.
"""
from __future__ import annotations

import argparse
import json
import tomllib
from pathlib import Path

from cosim.run.scenario_runner import run_scenario

SC = Path(__file__).resolve().parents[1] / "scenarios"
PROBLEM = dict(model="pendulum", q=[10.0, 100.0, 100.0, 1.0, 1.0, 1.0], r=[0.1], u_min=[-50.0],
               u_max=[50.0], prediction_window=1.5, grid_step=0.02, n_nodes=6, shape="hat", seed=0)
CASES = {  # name: (scenario giving connections and metrics, plant parameters (None: the file's), adaptive)
    "f6": ("pendulum_neural.toml", {"theta1_0": 0.15}, False),
    "f6big": ("pendulum_neural.toml", {"theta1_0": 0.2, "theta2_0": -0.1}, False),
    "f7": ("pendulum_window_sweep.toml", {"theta1_0": 0.1, "k1": 0.5, "k2": 0.2}, True),
    "m50": ("pendulum_window_sweep.toml", {"theta1_0": 0.1, "m0": 2.25, "m1": 0.75, "m2": 1.125}, True),
    "damp": ("pendulum_window_sweep.toml", {"theta1_0": 0.1, "c1": 0.05, "c2": 0.05, "cart_friction": 1.0}, True),
    "mj": ("pendulum_mujoco_neural.toml", None, True),
}
FIG6 = dict(terminal_weight="lqr", hidden=16, learning_rate=1.0, step_rule="cauchy",
            iterations_per_step=5, replay_states=3, v_max=[30.0], gate=False)
COLUMNS = {
    "lqr": ("lqr", {}), "lqr_observer": ("lqr", {"disturbance_observer": True}),
    "neural_off": ("neural", {"learning_rate": 0.0, "defect_learning_rate": 0.0}),
    "neural": ("neural", {}), "neural_paper": ("neural", {"variant": "paper", "learning_rate": 0.1}),
    "neural_fig6": ("neural", FIG6),
}


def scenario(case: str, column: str) -> dict:
    """The scenario dict of one (case, column) run."""
    file, plant, adaptive = CASES[case]
    sc = tomllib.loads((SC / file).read_text())
    for key in ("procedure", "sweep"):
        sc.pop(key, None)
    sc["base_dir"] = str(SC)
    sc["metrics"] = {k: v for k, v in sc["metrics"].items() if k in ("regulation_cost", "final_state_norm")}
    if plant is not None:
        sc["components"]["plant"]["parameters"] = plant
    kind, extra = COLUMNS[column]
    ctrl = sc["components"]["ctrl"]
    if kind == "lqr":
        keys = ("model", "q", "r", "u_min", "u_max")
        ctrl["controller"], ctrl["parameters"] = "lqr", {**{k: PROBLEM[k] for k in keys}, **extra}
        sc["connections"] = [c for c in sc["connections"] if "der_" not in c.split("->")[1]]
        sc["output"]["variables"] = [v for v in sc["output"]["variables"]
                                     if not v.startswith("ctrl.") or v == "ctrl.force"]
    else:
        ctrl["parameters"] = {**PROBLEM, "adaptive": adaptive, **extra}
    return sc


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--columns", nargs="+", default=list(COLUMNS), choices=list(COLUMNS))
    ap.add_argument("--stop", type=float, default=10.0)
    ap.add_argument("--out", default="/tmp/neural_cases")
    a = ap.parse_args()
    for case in a.cases:
        for column in a.columns:
            r = run_scenario(scenario(case, column), Path(a.out) / f"{column}_{case}",
                             overrides={"simulation.stop_time": a.stop}, force=True)
            m = r.metrics or {}
            print(json.dumps({"case": case, "column": column, "cost": m.get("regulation_cost"),
                              "final_state_norm": m.get("final_state_norm"),
                              "error": None if r.error is None else str(r.error)}), flush=True)


if __name__ == "__main__":
    main()
