"""Master overhead per communication step on the pendulum FMU: cosim vs a bare fmpy loop vs OSP
libcosim, in one run, on the same FMU and the same work per step (set the force, step, read the
FMU's outputs).

    python benchmarks/master_overhead.py [--steps 5000] [--repeat 3]

Prints the time per step of each and the ratios.  The pendulum starts upright at rest with zero
force, so every importer steps the same (equilibrium) trajectory; the FMU's own cost per step is
the same in all three, the difference is the master's.
"""
from __future__ import annotations

import argparse
import platform
import statistics
import tempfile
import time
from pathlib import Path

H = 0.001
OUTPUTS: tuple[str, ...] = ()  # every output variable of the FMU (the master reads them all)


def bare_fmpy(path: Path, steps: int) -> float:
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(path))
    d = extract(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="plant")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    out_vrs = [vr[n] for n in OUTPUTS]
    in_vrs = [vr["force"]]
    t0 = time.perf_counter()
    t = 0.0
    for _ in range(steps):
        fmu.setReal(in_vrs, [0.0])
        fmu.doStep(currentCommunicationPoint=t, communicationStepSize=H)
        fmu.getReal(out_vrs)
        t += H
    wall = time.perf_counter() - t0
    fmu.terminate()
    fmu.freeInstance()
    return wall / steps


def cosim_master(path: Path, steps: int, record: bool) -> float:
    from cosim.fmi import FMUComponent
    from cosim.execution import Execution
    from cosim.system import Connection
    from cosim.observers import Recorder
    from cosim.signals import Constant

    plant = FMUComponent("plant", path)
    force = Constant("force", value=0.0)
    observers = []
    tmp = tempfile.mkdtemp()
    if record:
        observers.append(Recorder(Path(tmp) / "results.csv", [("plant", n) for n in OUTPUTS]))
    m = Execution({"force": force, "plant": plant}, [Connection("force", "value", "plant", "force")],
               step=H, stop_time=steps * H, algorithm="gauss-seidel", observers=observers)
    s = m.run()
    assert s.error is None, s.error
    # exclude setup (instantiate) the same way the other two loops do: time only the stepping
    return (s.wall_time_s - s.setup_time_s) / steps


def libcosim(path: Path, steps: int) -> float | None:
    try:
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimManipulator import CosimManipulator
        from libcosimpy.CosimObserver import CosimObserver
        from libcosimpy.CosimSlave import CosimLocalSlave
    except ImportError:
        return None
    log_output_level(CosimLogLevel.WARNING)
    ex = CosimExecution.from_step_size(round(H * 1e9))
    idx = ex.add_local_slave(CosimLocalSlave(fmu_path=str(path), instance_name="plant"))
    refs = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    ov = CosimManipulator.create_override()
    ex.add_manipulator(ov)
    out_refs = [refs[n] for n in OUTPUTS]
    ex.step()  # initialise outside the timed loop
    t0 = time.perf_counter()
    for _ in range(steps):
        ov.slave_real_values(idx, [refs["force"]], [0.0])
        ex.step()
        obs.last_real_values(idx, out_refs)
    return (time.perf_counter() - t0) / steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    from cosim.fmus.pendulum import build

    path = build()
    global OUTPUTS
    from fmpy import read_model_description

    OUTPUTS = tuple(v.name for v in read_model_description(str(path)).modelVariables if v.causality == "output")
    res: dict[str, list[float]] = {"fmpy": [], "cosim": [], "cosim+csv": [], "libcosim": []}
    for _ in range(args.repeat):
        res["fmpy"].append(bare_fmpy(path, args.steps))
        res["cosim"].append(cosim_master(path, args.steps, record=False))
        res["cosim+csv"].append(cosim_master(path, args.steps, record=True))
        lc = libcosim(path, args.steps)
        if lc is not None:
            res["libcosim"].append(lc)
    med = {k: statistics.median(v) for k, v in res.items() if v}
    from cosim.runner import machine_description

    print(f"machine: {machine_description()}, Python {platform.python_version()}")
    print(f"pendulum FMU, {args.steps} steps of {H} s, median of {args.repeat} runs")
    for k, v in med.items():
        print(f"  {k:<10} {v * 1e6:8.1f} us/step   ratio to bare fmpy {v / med['fmpy']:.2f}")
    if "libcosim" in med:
        print(f"  cosim / libcosim = {med['cosim'] / med['libcosim']:.2f}  "
              f"(cosim+csv / libcosim = {med['cosim+csv'] / med['libcosim']:.2f})")
    print(f"  master overhead over bare fmpy: {(med['cosim'] - med['fmpy']) * 1e6:.1f} us/step")


if __name__ == "__main__":
    main()
