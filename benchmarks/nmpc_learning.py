"""Adaptive NMPC against its learning-off twin and the non-learning baselines, on the pendulum
scenarios and on mismatches nobody tuned the learning for (issue 24, items 3 and 5).

    python benchmarks/nmpc_learning.py [--cases mujoco springs mass50] [--stop 5 20]
        [--weights scenario|robust] [--columns lqr nmpc_off adaptive ...] [--json FILE]

Every case is one of the two adaptive NMPC scenarios (``scenarios/pendulum_mujoco_nmpc_adaptive.toml``,
``scenarios/pendulum_nmpc_adaptive.toml``) with its plant parameters possibly changed
(``CASES``); every column replaces its controller's parameters (``COLUMNS``; ``lqr*`` replaces
the controller by ``lqr`` with the same model, q and r, and drops the rate connections it does
not read).  Same start, seed and metrics (the scenario's ``regulation_cost`` over [0, stop]) in
every column.  A run that fails or loses the pendulum (|theta1| > 1 rad) is reported as such,
with its cost.  Per run one line, last one JSON object with every run.
"""
from __future__ import annotations

import argparse
import copy
import json
import math
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MUJOCO = ROOT / "scenarios/pendulum_mujoco_nmpc_adaptive.toml"
BUNDLED = ROOT / "scenarios/pendulum_nmpc_adaptive.toml"

#: case -> (scenario, plant parameters replacing / added to the scenario's, theta1 column)
CASES = {
    "mujoco": (MUJOCO, {}, "plant.hinge1.q"),
    "springs": (BUNDLED, {}, "plant.theta1"),
    # masses +50 % (cart and both links), no springs: a mismatch no setting was tuned for
    "mass50": (BUNDLED, {"k1": 0.0, "k2": 0.0, "m0": 2.25, "m1": 0.75, "m2": 1.125},
               "plant.theta1"),
    # the MuJoCo scenario without its mismatch (the model's own physics): a check of the NMPC
    "mujoco_nominal": (MUJOCO, {k: 0.0 for k in ("hinge1.stiffness", "hinge2.stiffness",
                                                 "hinge1.damping", "hinge2.damping",
                                                 "hinge1.armature", "hinge2.armature",
                                                 "cart.damping")}, "plant.hinge1.q"),
    "mujoco_mass50": (MUJOCO, {"cart.mass": 2.25, "link1.mass": 0.75, "link2.mass": 1.125},
                      "plant.hinge1.q"),
}

#: controller weights: the scenarios' own, or weights for which the learning-off controllers are
#: robustly stable on the mismatches.  With the scenarios' q, r and grid_step = 0.05 s the NMPC's
#: law is the discrete LQR of its grid step (checked: its first-control gain equals
#: control.dlqr of the ZOH model to 3 digits), and on the linearised MuJoCo mismatch (springs,
#: dampers, cart friction) that law has a closed-loop pole at +0.63 1/s (the continuous LQR
#: +0.29): learning off the pendulum is lost.  "robust" (grid 0.02 s, r = 0.01, cart-velocity
#: weight 10): poles at most -0.29 (MuJoCo mismatch), -0.39 (springs), -1.15 (masses +50 %).
WEIGHTS = {
    "scenario": {},
    "robust": {"grid_step": 0.02, "r": [0.01], "q": [10.0, 50.0, 50.0, 10.0, 1.0, 1.0]},
}

#: the scenarios' own learning settings (tuned on these scenarios)
_TUNED = ("defect_hidden", "defect_learning_rate", "defect_output_scale", "defect_iterations",
          "training_windows")

#: column -> (controller, function(scenario's nmpc parameters) -> the column's parameters)
COLUMNS = {
    "lqr": ("lqr", lambda p: {}),
    "lqr_obs": ("lqr", lambda p: {"disturbance_observer": True}),
    "nmpc_off": ("nmpc", lambda p: {"adaptive": False}),
    "nmpc_obs": ("nmpc", lambda p: {"adaptive": False, "disturbance_observer": True}),
    # the scenario as shipped: the paper's update with the scenario's tuned learning settings
    "adaptive_tuned": ("nmpc", lambda p: {"adaptive": True}),
    # the controller's default learning settings (the scenario's tuned ones removed)
    "adaptive": ("nmpc", lambda p: {"adaptive": True, "defect_update": None,
                                    **{k: None for k in _TUNED}}),
    "adaptive_paper": ("nmpc", lambda p: {"adaptive": True, "defect_update": "paper",
                                          **{k: None for k in _TUNED}}),
    "adaptive_rls": ("nmpc", lambda p: {"adaptive": True, "defect_update": "rls",
                                        **{k: None for k in _TUNED}}),
    "adaptive_nlms": ("nmpc", lambda p: {"adaptive": True, "defect_update": "nlms",
                                         **{k: None for k in _TUNED}}),
    "adaptive_obs": ("nmpc", lambda p: {"adaptive": True, "disturbance_observer": True,
                                        **{k: None for k in _TUNED}}),
    "adaptive_rls_obs": ("nmpc", lambda p: {"adaptive": True, "defect_update": "rls",
                                            "disturbance_observer": True,
                                            **{k: None for k in _TUNED}}),
}


def scenario(case: str, column: str, stop: float, extra: dict | None = None) -> dict:
    """The scenario dict of ``case`` flown by ``column`` for ``stop`` seconds; ``extra``:
    controller parameters set in every column (q and r also in the lqr columns)."""
    path, plant, _ = CASES[case]
    sc = tomllib.loads(path.read_text())
    sc["simulation"]["stop_time"] = float(stop)
    sc["components"]["plant"].setdefault("parameters", {}).update(plant)
    kind, params = COLUMNS[column]
    ctrl = sc["components"]["ctrl"]
    base = dict(ctrl["parameters"])
    if kind == "lqr":
        ctrl["controller"] = "lqr"
        ctrl["parameters"] = {"model": base["model"], "q": base["q"], "r": base["r"],
                              **params(base),
                              **{k: v for k, v in (extra or {}).items() if k in ("q", "r")}}
        sc["connections"] = [c for c in sc["connections"] if "-> ctrl.der_" not in c]
        sc["output"]["variables"] = [v for v in sc["output"]["variables"]
                                     if not v.startswith("ctrl.") or v == "ctrl.force"]
    else:
        new = {**base, **params(base), **(extra or {})}
        ctrl["parameters"] = {k: v for k, v in new.items() if v is not None}
    return sc


def run_one(case: str, column: str, stop: float, out: Path, extra: dict | None = None) -> dict:
    """One run: its cost, whether it kept the pendulum, solver failures, CPU s."""
    import numpy as np

    import cosim

    c0 = time.process_time()
    res = cosim.run(scenario(case, column, stop, extra), out=out / f"{case}_{column}_{stop:g}",
                    plots=False, base_dir=ROOT, force=True)
    m = res.metrics
    th = res.series.get(CASES[case][2])
    peak = float(np.max(np.abs(th))) if th is not None and len(th) else math.nan
    ctrl = m.get("ctrl", {}) if isinstance(m.get("ctrl"), dict) else {}
    return {"case": case, "column": column, "stop": stop,
            "cost": m.get("regulation_cost", math.nan), "error": res.error,
            "theta1_peak": peak, "lost": bool(res.error) or not peak < 1.0,
            "theta1_last_s_max": _last_second_max(res.series, CASES[case][2]),
            "solver_failures": ctrl.get("solver_failures"),
            "cpu_s": time.process_time() - c0}


def _last_second_max(series: dict, column: str) -> float:
    import numpy as np

    t, th = series.get("time"), series.get(column)
    if t is None or th is None or not len(t):
        return math.nan
    t, th = np.asarray(t), np.asarray(th)
    return float(np.max(np.abs(th[t >= t[-1] - 1.0])))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=["mujoco", "springs", "mass50"], choices=CASES)
    ap.add_argument("--columns", nargs="+", default=list(COLUMNS), choices=COLUMNS)
    ap.add_argument("--stop", type=float, nargs="+", default=[5.0, 20.0])
    ap.add_argument("--out", type=Path, default=ROOT / "results/nmpc_learning")
    ap.add_argument("--weights", default="scenario", choices=WEIGHTS)
    ap.add_argument("--ctrl", type=json.loads, default={}, metavar="JSON",
                    help="controller parameters set in every column, e.g. '{\"r\": [0.01]}'")
    ap.add_argument("--json", type=Path, default=None, help="also write the runs to this file")
    a = ap.parse_args(argv)
    a.ctrl = {**WEIGHTS[a.weights], **a.ctrl}
    runs = []
    for stop in a.stop:
        for case in a.cases:
            for column in a.columns:
                try:
                    r = run_one(case, column, stop, a.out, a.ctrl)
                except Exception as exc:     # e.g. a setting this branch does not have
                    r = {"case": case, "column": column, "stop": stop, "cost": math.nan,
                         "error": f"{type(exc).__name__}: {exc}".splitlines()[0], "lost": True}
                r["weights"] = a.weights
                print(f"{a.weights:8s} {case:14s} {column:15s} {stop:5g} s: cost {r['cost']:10.4g}"
                      f"{'  LOST' if r['lost'] else ''}  failures {r.get('solver_failures')}"
                      f"  |theta1| last 1 s {r.get('theta1_last_s_max', math.nan):.4f}"
                      f"{'  ' + r['error'] if r.get('error') else ''}", flush=True)
                runs.append(r)
    if a.json:
        a.json.write_text(json.dumps({"runs": runs}, indent=1))
    print(json.dumps({"runs": runs}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
