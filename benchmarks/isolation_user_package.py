"""A user's own controller package in the loop with an isolated C FMU, per communication step.

The package (``users_damper`` of tests/helpers/user_package.py: a PythonComponent u = -k y,
written into a temporary folder that only this process's ``sys.path`` names) closes the loop
on the Van der Pol FMI 2.0 CS FMU compiled from C (tests/helpers/fmu_sources), 1 ms steps:

- ``ride``: the FMU isolated (the default for an FMU given by path), the component riding along
  into the run's one child (``cosim.master.isolation_riders``: the child takes the parent's
  ``sys.path`` and imports the package), no round trip per step;
- ``shared``: the same class with ``may_ride = False``, kept in the parent: one call per step to
  the FMU's process through shared memory with a one-byte wake-up each way
  (``cosim.master.isolation_channel``);
- ``pickled``: the same, with the proxy forced to the channel it had before
  (``ProcessComponent(..., shared_memory=False)``: one pickled socket round trip per step);
- ``in_process``: no isolation.

    python benchmarks/isolation_user_package.py [--steps 20000] [--repeat 3]

Figures: ``stepping_time_s`` over N (no set-up, no child start); contenders alternate within
each repeat; medians.  The last line printed is one JSON object.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: contender: (the damper class kept in the parent, isolated, through shared memory)
CONTENDERS = {"ride": (False, True, True), "shared": (True, True, True),
              "pickled": (True, True, False), "in_process": (False, False, True)}


def per_step_us(fmu: Path, cls, isolated: bool, shared: bool, steps: int) -> tuple[float, bool, str]:
    """(stepping time per step in us, whether the run went whole to one child, the channel)."""
    from cosim.core.system import Connection
    from cosim.fmi import FMUComponent
    from cosim.master.execution import Execution
    from cosim.master.isolation import ProcessComponent
    from cosim.master.observers import Recorder

    plant = FMUComponent("plant", fmu)
    proxy = ProcessComponent(plant, shared_memory=shared) if isolated else plant
    comps = {"plant": proxy, "gain": cls("gain")}
    conns = [Connection("plant", "x0", "gain", "y"), Connection("gain", "u", "plant", "u1")]
    ex = Execution(comps, conns, step=1e-3, stop_time=steps * 1e-3, algorithm="gauss-seidel",
                   observers=[Recorder(None, [("plant", "x0"), ("gain", "u")])])
    try:
        s = ex.run()
    finally:
        for c in comps.values():
            c.terminate()
    if s.error is not None:
        raise SystemExit(f"run failed: {s.error}")
    return s.stepping_time_s / steps * 1e6, ex._group is not None, getattr(proxy, "channel", "")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    sys.path.insert(0, str(ROOT))
    from cosim.run.scenario_runner import machine_description
    from tests.helpers import c_fmus
    from tests.helpers.user_package import import_package

    with tempfile.TemporaryDirectory(prefix="user-package-") as tmp:
        pkg = import_package(Path(tmp) / "site", "users_damper")
        fmu = c_fmus.vanderpol_cs(Path(tmp))
        load0 = os.getloadavg()[0]
        runs: dict[str, list[float]] = {name: [] for name in CONTENDERS}
        for _ in range(args.repeat):
            for name, (staying, iso, shared) in CONTENDERS.items():
                cls = pkg.StayingDamper if staying else pkg.Damper
                us, whole, channel = per_step_us(fmu, cls, iso, shared, args.steps)
                assert whole == (name == "ride"), (name, whole)
                assert channel == {"shared": "shared memory", "pickled": "pickled messages"}.get(
                    name, channel), (name, channel)
                runs[name].append(us)
        load1 = os.getloadavg()[0]
    med = {k: statistics.median(v) for k, v in runs.items()}
    for k, v in med.items():
        print(f"{k:<11} {v:8.2f} us per step  (runs: {', '.join(f'{x:.2f}' for x in runs[k])})")
    print(f"pickled / shared {med['pickled'] / med['shared']:.2f} x; shared / ride "
          f"{med['shared'] / med['ride']:.2f} x; ride / in_process {med['ride'] / med['in_process']:.2f} x; "
          f"shared / in_process {med['shared'] / med['in_process']:.2f} x")
    print(f"machine: {machine_description()}, load average {load0:.1f} -> {load1:.1f}")
    print(json.dumps({"machine": machine_description(), "load_average": [load0, load1],
                      "steps": args.steps, "per_step_us": med, "runs_us": runs}))


if __name__ == "__main__":
    main()
