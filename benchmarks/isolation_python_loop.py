"""A Python controller in the loop with an isolated FMU: the pendulum FMU given by path (isolated
by default) stabilised by the LQR of scenarios/pendulum_lqr.toml, per communication step:

- ``default``: ``cosim run`` as a user runs it (the FMU isolated; the LQR rides along into the
  run's one child, ``cosim.master.isolation_riders``: no round trip per step);
- ``per_step``: the same with riding off (the LQR in the parent, one round trip to the FMU's
  process per step, through shared memory since session 13: the path before riders);
- ``none``: ``isolation = "none"`` (FMU and LQR in process);
- ``fmpy``: a bare fmpy loop with the same LQR law in Python (getReal of the six states,
  u = clip(-K x), setReal, doStep; K from the in-process run), recording nothing.

    python benchmarks/isolation_python_loop.py [--steps 4000] [--repeat 3]

cosim figures per step: metrics.json's ``stepping_time_s`` over N (from the first step to the
last, all rows written to the recorder: no set-up, no child start, which on a loaded machine
varies by seconds), and ``*_wall2`` from two run lengths, ``(T(N) - T(N/4)) / (3N/4)``;
contenders alternate within each repeat; medians.  The last line printed is one JSON object.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STATES = ("x", "theta1", "theta2", "v", "omega1", "omega2")


def scenario(fmu: Path, steps: int, isolation: str | None) -> dict:
    raw = tomllib.loads((ROOT / "scenarios" / "pendulum_lqr.toml").read_text())
    raw["components"]["plant"] = {"fmu": str(fmu), "parameters": {"theta1_0": 0.1}} | (
        {"isolation": isolation} if isolation else {})
    raw["simulation"]["stop_time"] = steps * raw["simulation"]["step"]
    raw["output"]["plots"] = False
    return raw


def cosim(fmu: Path, steps: int, out: Path, isolation: str | None, ride: bool = True):
    """(s per step from two lengths, stepping s per step, metrics) of ``cosim run``."""
    import cosim.master.isolation_group as group
    from cosim.run.scenario_runner import run_scenario

    saved = group.can_ride
    if not ride:
        group.can_ride = lambda c: False
    try:
        wall = {}
        for n in (steps // 4, steps):
            t0 = time.perf_counter()
            r = run_scenario(scenario(fmu, n, isolation), out / f"{isolation}{ride}{n}",
                             base_dir=out, quiet=True)
            wall[n] = time.perf_counter() - t0
            assert r.ok, r.error
    finally:
        group.can_ride = saved
    return ((wall[steps] - wall[steps // 4]) / (steps - steps // 4),
            r.metrics["stepping_time_s"] / steps, r.metrics)


def bare_fmpy(fmu: Path, steps: int, K, h: float) -> float:
    """s per step of the fmpy loop with the LQR law (u = clip(-K x, -50, 50) N)."""
    import sys

    import numpy as np
    from fmpy import read_model_description

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from fmpy.fmi2 import FMU2Slave

    from tests.helpers.unzipped import unzipped  # the FMU unpacked, removed at exit

    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzipped(fmu),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="plant")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.setReal([vr["theta1_0"]], [0.1])
    s.enterInitializationMode()
    s.exitInitializationMode()
    K, xs, f = np.asarray(K, float).reshape(1, -1), [vr[n] for n in STATES], [vr["force"]]
    t0, t = time.perf_counter(), 0.0
    for _ in range(steps):
        x = np.array(s.getReal(xs), float)
        u = np.clip(-K @ x, -50.0, 50.0)
        s.setReal(f, [float(u[0])])
        s.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        t += h
    wall = time.perf_counter() - t0
    s.terminate()
    s.freeInstance()
    return wall / steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    from cosim.run.scenario_runner import load, machine_description
    from cosim.scenario.build_system import build_system

    fmu = build_system(load(ROOT / "scenarios" / "pendulum_lqr.toml")).components["plant"].path
    h = tomllib.loads((ROOT / "scenarios" / "pendulum_lqr.toml").read_text())["simulation"]["step"]
    res: dict[str, list[float]] = {}
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        out, K = Path(tmp), None
        for _ in range(args.repeat):
            for key, iso, ride in (("none", "none", True), ("fmpy", None, None),
                                   ("default", None, True), ("per_step", None, False)):
                if key == "fmpy":
                    res.setdefault(key, []).append(bare_fmpy(fmu, args.steps, K, h))
                    continue
                w2, st, m = cosim(fmu, args.steps, out, iso, ride)
                K = m["ctrl"]["K"]
                res.setdefault(key, []).append(st)
                res.setdefault(f"{key}_wall2", []).append(w2)
    med = {k: statistics.median(v) for k, v in res.items()}
    fig = {f"{k}_us": round(v * 1e6, 1) for k, v in med.items()}
    for k in ("default", "per_step", "none"):
        fig[f"{k}_over_fmpy"] = round(med[k] / med["fmpy"], 3)
    fig["default_over_none"] = round(med["default"] / med["none"], 3)
    fig["per_step_over_default"] = round(med["per_step"] / med["default"], 3)
    load1 = os.getloadavg()[0]
    print(f"machine: {machine_description()}, load average {load0:.1f} -> {load1:.1f}")
    print(f"pendulum FMU by path + LQR, {args.steps} steps of {h} s, median of {args.repeat}")
    for k, v in fig.items():
        print(f"  {k:<24} {v}")
    print(json.dumps({"machine": machine_description(), "load_average": [load0, load1],
                      "steps": args.steps, "repeat": args.repeat, **fig}))


if __name__ == "__main__":
    main()
