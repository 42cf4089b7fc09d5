"""Cost per communication step of a compiled (C) plant FMU against its pythonfmu twin, in one run.

    python benchmarks/compiled_fmu_step.py [--plant pendulum|helicopter] [--steps 500] [--repeat 5]
                                           [--json]

Both FMUs are driven the same way (set the input, doStep, read every output), interleaved
repeat by repeat so the machine's load hits both alike; each run is timed in blocks of BLOCK
steps and the fastest block of all repeats is kept (per step).  Three masters:
``c_master``: ``benchmarks/fmu_step_driver.c``, compiled here, in its own process (the FMU's
own cost: the figure of issue 30; ``c_master_mean`` is its mean over all steps, preemption
included); ``lean``: ctypes calls with preallocated arrays on the fmpy instance (about a
microsecond of ctypes per call on top); ``fmpy``: fmpy's FMU2Slave methods (what an fmpy user
pays: fmpy's own Python costs several microseconds per call).  The input and step per plant
(``PLANTS``), with the plant's default internal step: pendulum ``force = sin(0.01 k)`` N, steps
of 0.01 s (the quick start's: 10 RK4 sub-steps of 1 ms); helicopter ``collective = 0.1977 +
0.005 sin(0.01 k)`` rad (its default hover trim, engine 1 failed from t = 0), steps of 0.05 s
(the helicopter_cto scenario's: 5 RK4 sub-steps of 0.01 s).  Also reported: the time to load
and instantiate each FMU up to the end of initialisation (once, the first repeat).
Last line with ``--json``: one JSON object.
"""
from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import platform
import subprocess
import tempfile
import time
from datetime import date
from pathlib import Path

#: plant -> (input set each step, its bias, its amplitude, communication step s): input =
#: bias + amplitude sin(0.01 k) at step k
PLANTS = {"pendulum": ("force", 0.0, 1.0, 0.01),
          "helicopter": ("collective", 0.1977, 0.005, 0.05)}
H = 0.01  # s, the communication step (set per plant by main)
BIAS, AMPLITUDE = 0.0, 1.0  # of the input (set per plant by main)
#: steps per timed block: the cost per step is the fastest block's (a loaded machine preempts
#: some blocks of each run; the fastest is the cost of the calls themselves)
BLOCK = 25


def _input(k: int) -> float:
    """The input value at step k (``PLANTS``: bias + amplitude sin(0.01 k))."""
    return BIAS + AMPLITUDE * math.sin(0.01 * k)



def run(path: str, steps: int, inputs: list[str]) -> tuple[float, float, float]:
    """(seconds to load + initialise, seconds per step in fmpy's FMU2Slave loop, seconds per step
    in a lean ctypes loop on the same instance) of ``steps`` steps each."""
    import sys

    from fmpy import read_model_description

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from fmpy.fmi2 import FMU2Slave

    from tests.helpers.unzipped import unzipped  # the FMU unpacked, removed at exit

    t0 = time.perf_counter()
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    ins = [vr[n] for n in inputs]
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped(path),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    t1 = time.perf_counter()
    best = math.inf
    for k in range(steps):
        if k % BLOCK == 0:
            start = time.perf_counter()
        fmu.setReal(ins, [_input(k)] * len(ins))
        fmu.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
        fmu.getReal(outs)
        if k % BLOCK == BLOCK - 1:
            best = min(best, (time.perf_counter() - start) / BLOCK)
    lean = lean_loop(fmu, ins, outs, steps)
    fmu.terminate()
    fmu.freeInstance()
    return t1 - t0, best, lean


def lean_loop(fmu, ins: list[int], outs: list[int], steps: int) -> float:
    """Seconds per step of set inputs / doStep / get outputs called through ctypes with
    preallocated arrays (what a compiled master pays: the FMU's own cost plus ~1 us of ctypes)."""
    import ctypes as ct

    dll, comp = fmu.dll, fmu.component
    uint_n = ct.c_uint * len(ins)
    set_real, do_step, get_real = dll.fmi2SetReal, dll.fmi2DoStep, dll.fmi2GetReal
    set_real.argtypes = [ct.c_void_p, ct.POINTER(ct.c_uint), ct.c_size_t, ct.POINTER(ct.c_double)]
    get_real.argtypes = set_real.argtypes
    do_step.argtypes = [ct.c_void_p, ct.c_double, ct.c_double, ct.c_int]
    in_vr, out_vr = uint_n(*ins), (ct.c_uint * len(outs))(*outs)
    values, out_values = (ct.c_double * len(ins))(), (ct.c_double * len(outs))()
    n_in, n_out, t_start = len(ins), len(outs), steps * H
    best = math.inf
    for k in range(steps):
        if k % BLOCK == 0:
            start = time.perf_counter()
        for i in range(n_in):
            values[i] = _input(k)
        set_real(comp, in_vr, n_in, values)
        if do_step(comp, t_start + k * H, H, 1) != 0:
            raise RuntimeError("doStep failed")
        get_real(comp, out_vr, n_out, out_values)
        if k % BLOCK == BLOCK - 1:
            best = min(best, (time.perf_counter() - start) / BLOCK)
    return best


def compile_driver(folder: Path) -> Path:
    """``benchmarks/fmu_step_driver.c`` compiled into ``folder`` (the system C compiler)."""
    exe = folder / "fmu_step_driver"
    subprocess.run([os.environ.get("CC", "gcc"), "-O2", "-std=c99", "-o", str(exe),
                    str(Path(__file__).with_name("fmu_step_driver.c")), "-ldl", "-lm"], check=True)
    return exe


def driver_run(exe: Path, path: str, steps: int, inputs: list[str]) -> tuple[float, float]:
    """(fastest block, mean) seconds per step of the FMU driven by the compiled master (the
    pythonfmu FMU gets this interpreter's libpython and sys.path)."""
    import sys
    import sysconfig

    from fmpy import read_model_description

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from tests.helpers.unzipped import unzipped  # the FMU unpacked, removed at exit

    md = read_model_description(path)
    folder = unzipped(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outs = [str(v.valueReference) for v in md.modelVariables if v.causality == "output"]
    lib = Path(folder) / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    libpython = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("LDLIBRARY")
    env = dict(os.environ, FMU_DRIVER_PRELOAD=str(libpython),
               PYTHONPATH=os.pathsep.join(p for p in sys.path if p),
               FMU_DRIVER_INPUT_BIAS=repr(BIAS), FMU_DRIVER_INPUT_AMPLITUDE=repr(AMPLITUDE))
    done = subprocess.run([str(exe), str(lib), md.guid, (Path(folder) / "resources").as_uri(),
                           str(steps), str(H), str(BLOCK), str(vr[inputs[0]]), *outs],
                          capture_output=True, text=True, env=env, check=True)
    fastest, mean = (float(v) * 1e-9 for v in done.stdout.split())
    return fastest, mean


def machine() -> str:
    """The CPU model name (``lscpu``)."""
    out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
    return next((line.split(":", 1)[1].strip() for line in out.splitlines()
                 if line.startswith("Model name")), platform.processor())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plant", default="pendulum", choices=sorted(PLANTS))
    ap.add_argument("--steps", type=int, default=500)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    import cosim.fmi.builder  # noqa: F401  (before any pythonfmu FMU is loaded; see builder)

    global H, BIAS, AMPLITUDE
    m = importlib.import_module(f"cosim.fmus.{args.plant}")
    name, BIAS, AMPLITUDE, H = PLANTS[args.plant]
    inputs = [name]
    paths = {"compiled": str(m.build_compiled()), "pythonfmu": str(m.build_python())}
    loops = ("c_master", "c_master_mean", "lean", "fmpy")
    best = {(k, loop): math.inf for k in paths for loop in loops}
    setup: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        exe = compile_driver(Path(tmp))
        for _ in range(args.repeat):
            for kind, path in paths.items():
                load, fmpy_step, lean_step = run(path, args.steps, inputs)
                fastest, mean = driver_run(exe, path, args.steps, inputs)
                setup.setdefault(kind, load)
                for loop, value in zip(loops, (fastest, mean, lean_step, fmpy_step)):
                    best[kind, loop] = min(best[kind, loop], value)
    result = {"benchmark": "compiled_fmu_step", "plant": args.plant, "steps": args.steps,
              "step_s": H, "repeat": args.repeat, "block": BLOCK}
    for kind in paths:
        print(f"{kind:9s}: us/step " + ", ".join(f"{loop} {best[kind, loop] * 1e6:.2f}"
                                                 for loop in loops)
              + f"; fmpy load + initialisation {setup[kind] * 1e3:.1f} ms")
        result.update({f"{kind}_{loop}_us_per_step": best[kind, loop] * 1e6 for loop in loops})
        result[f"{kind}_setup_ms"] = setup[kind] * 1e3
    for loop in loops:
        result[f"ratio_{loop}"] = best["pythonfmu", loop] / best["compiled", loop]
        print(f"pythonfmu / compiled per step, {loop} loop: {result[f'ratio_{loop}']:.1f}")
    if args.json:
        print(json.dumps({**result, "machine": machine(), "date": date.today().isoformat()}))


if __name__ == "__main__":
    main()
