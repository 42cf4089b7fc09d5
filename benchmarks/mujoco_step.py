"""Cost per communication step of a MuJoCo model wrapped as an FMU (``cosim wrap mujoco``)
against a bare ``mujoco.mj_step`` loop doing the same physics.

    python benchmarks/mujoco_step.py [--steps 2000] [--repeat 3]

Model: the bundled MuJoCo pendulum (RK4, 1 ms physics step).  Per communication step the FMU
(driven by fmpy's FMU2Slave) sets the force, steps ``substeps`` physics steps, runs one
``mj_forward`` for the outputs and returns every output variable; the bare loop sets
``data.ctrl``, calls ``mj_step`` ``substeps`` times and reads ``qpos``/``qvel``.  Two cases:
substeps = 1 (the FMI overhead alone) and substeps = 20 (the scenarios' 0.02 s step).  The
best of ``--repeat`` runs is kept.  Last line: one JSON object.
"""
from __future__ import annotations

import argparse
import json
import math
import platform
import time

import mujoco
import numpy as np


def bare(model_xml: str, steps: int, substeps: int) -> float:
    """Seconds per communication step of the plain mj_step loop."""
    m = mujoco.MjModel.from_xml_path(model_xml)
    d = mujoco.MjData(m)
    d.qpos[1] = 0.01
    t0 = time.perf_counter()
    for k in range(steps):
        d.ctrl[0] = math.sin(0.01 * k)
        for _ in range(substeps):
            mujoco.mj_step(m, d)
        np.concatenate((d.qpos, d.qvel))
    return (time.perf_counter() - t0) / steps


def wrapped(fmu_path: str, steps: int, substeps: int) -> float:
    """Seconds per communication step of the FMU in fmpy (set input, doStep, get outputs)."""
    import sys
    from pathlib import Path

    from fmpy import read_model_description

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from fmpy.fmi2 import FMU2Slave

    from tests.helpers.unzipped import unzipped  # the FMU unpacked, removed at exit

    md = read_model_description(fmu_path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped(fmu_path),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([vr["hinge1.q_0"]], [0.01])
    fmu.exitInitializationMode()
    h = substeps * 1e-3
    t0 = time.perf_counter()
    for k in range(steps):
        fmu.setReal([vr["force"]], [math.sin(0.01 * k)])
        fmu.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
        fmu.getReal(outs)
    elapsed = (time.perf_counter() - t0) / steps
    fmu.terminate()
    fmu.freeInstance()
    return elapsed


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    import cosim.fmi.builder  # noqa: F401  (before any pythonfmu FMU is loaded; see builder)
    from cosim.fmus.mujoco_pendulum import build, model_path

    fmu, xml = str(build()), str(model_path())
    result = {"benchmark": "mujoco_step", "model": "pendulum_mujoco", "steps": args.steps,
              "mujoco": mujoco.__version__, "python": platform.python_version()}
    for n in (1, 20):
        b = min(bare(xml, args.steps, n) for _ in range(args.repeat))
        w = min(wrapped(fmu, args.steps, n) for _ in range(args.repeat))
        print(f"substeps {n:2d}: bare mj_step loop {b * 1e6:8.1f} us/step, wrapped FMU "
              f"{w * 1e6:8.1f} us/step, ratio {w / b:.2f}")
        result[f"bare_us_per_step_{n}"] = b * 1e6
        result[f"fmu_us_per_step_{n}"] = w * 1e6
        result[f"ratio_{n}"] = w / b
    print(json.dumps(result))


if __name__ == "__main__":
    main()
