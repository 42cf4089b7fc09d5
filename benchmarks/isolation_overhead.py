"""Per-step cost of running an FMU in a child process (``isolation = "process"``) against in
process, on the bundled pendulum FMU driven by a constant force through the master.

    python benchmarks/isolation_overhead.py [--steps 5000] [--repeat 3]

The setup (instantiation, and for the isolated run starting the child) is excluded: only the
stepping is timed.  Prints the time per step of each, their ratio and the difference (the cost of
one round trip over the pipe); the last line is one JSON object.
"""
from __future__ import annotations

import argparse
import json
import platform
import statistics

H = 0.001


def per_step(path, steps: int, isolated: bool) -> float:
    from cosim.core.signals import Constant
    from cosim.core.system import Connection
    from cosim.fmi import FMUComponent
    from cosim.master.execution import Execution
    from cosim.master.isolation import ProcessComponent

    plant = FMUComponent("plant", path)
    if isolated:
        plant = ProcessComponent(plant)
    force = Constant("force", value=0.0)
    s = Execution({"force": force, "plant": plant}, [Connection("force", "value", "plant", "force")],
                  step=H, stop_time=steps * H, algorithm="gauss-seidel").run()
    assert s.error is None, s.error
    return (s.wall_time_s - s.setup_time_s) / steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for option, default in (("--steps", 5000), ("--repeat", 3)):
        ap.add_argument(option, type=int, default=default)
    args = ap.parse_args()
    from cosim.fmus.pendulum import build
    from cosim.run.scenario_runner import machine_description

    path = build()
    res: dict[str, list[float]] = {"in_process": [], "isolated": []}
    for _ in range(args.repeat):
        res["in_process"].append(per_step(path, args.steps, isolated=False))
        res["isolated"].append(per_step(path, args.steps, isolated=True))
    med = {k: statistics.median(v) for k, v in res.items()}
    ratio = med["isolated"] / med["in_process"]
    print(f"machine: {machine_description()}, Python {platform.python_version()}")
    print(f"pendulum FMU, {args.steps} steps of {H} s, median of {args.repeat} runs")
    for k, v in med.items():
        print(f"  {k:<11} {v * 1e6:8.1f} us/step")
    print(f"  isolated / in-process = {ratio:.2f}; round trip {(med['isolated'] - med['in_process']) * 1e6:.1f} us/step")
    print(json.dumps({"in_process_us_per_step": med["in_process"] * 1e6,
                      "isolated_us_per_step": med["isolated"] * 1e6, "ratio": ratio,
                      "round_trip_us": (med["isolated"] - med["in_process"]) * 1e6}))


if __name__ == "__main__":
    main()
