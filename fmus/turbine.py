"""The bundled wind-turbine plant FMUs (``nrel5mw`` and ``windpact15`` in ``cosim.plants``).

One slave script (``fmus/turbine_slave.py``) serves every turbine: ``build(turbine)`` writes a
copy with its ``TURBINE = ...`` line set to the turbine name into the FMU cache (so each turbine
gets its own cache key and FMU file) and builds it with ``models`` bundled.
"""
from __future__ import annotations

import re
from pathlib import Path

from cosim.fmi.builder import build_fmu, cache_dir

SLAVE_SCRIPT = Path(__file__).with_name("turbine_slave.py")


def slave_script(turbine: str) -> Path:
    """Path of the per-turbine copy of the slave script (written when its content changes)."""
    from cosim.models.turbine.params import TURBINES

    if turbine not in TURBINES:
        raise ValueError(f"unknown turbine '{turbine}'; known: {', '.join(TURBINES)}")
    src = SLAVE_SCRIPT.read_text()
    text, n = re.subn(r'^TURBINE = "[^"]*"$', f'TURBINE = "{turbine}"', src, flags=re.M)
    if n != 1:
        raise RuntimeError(f"{SLAVE_SCRIPT} must contain exactly one 'TURBINE = \"...\"' line")
    folder = cache_dir() / "scripts"
    folder.mkdir(parents=True, exist_ok=True)
    target = folder / f"turbine_{turbine}.py"
    if not target.is_file() or target.read_text() != text:
        tmp = target.with_suffix(f".tmp{id(text)}")
        tmp.write_text(text)
        tmp.replace(target)
    return target


def build(turbine: str = "nrel5mw", force: bool = False) -> Path:
    """Path of the (cached) plant FMU of ``turbine`` ('nrel5mw' or 'windpact15')."""
    from cosim.fmus.turbine_slave import DISPLAY_UNITS, UNITS

    return build_fmu(slave_script(turbine), packages=("cosim.models", "cosim.fmus.runtime"),
                     units=UNITS, display_units=DISPLAY_UNITS, force=force)


def build_nrel5mw(force: bool = False) -> Path:
    """NREL 5-MW plant FMU."""
    return build("nrel5mw", force=force)


def build_windpact15(force: bool = False) -> Path:
    """WindPACT 1.5 MW plant FMU (rotor derived from the 5-MW blade, see cosim.models.turbine.params)."""
    return build("windpact15", force=force)


def benchmark(turbine: str = "nrel5mw", t_end: float = 300.0, step: float = 0.02,
              wind_mean: float = 18.0) -> dict:
    """Run the plant FMU through fmpy for ``t_end`` s with a gain-scheduled pitch PI and
    constant-power torque (Jonkman 2009 baseline gains, REFERENCES sec. 3) in a sinusoidally
    varying wind; return wall time per doStep and the real-time factor (wall / simulated)."""
    import math
    import shutil
    import time

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    from cosim.models.turbine.params import turbine_params

    p = turbine_params(turbine)
    path = build(turbine)
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = extract(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="bench")
    try:
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        pitch0 = 0.25
        fmu.setReal([vr["pitch_0"], vr["wind_speed"], vr["pitch_command"]], [pitch0, wind_mean, pitch0])
        fmu.exitInitializationMode()
        outs = [vr[n] for n in ("rotor_speed", "gen_speed", "pitch", "elec_power")]
        ins = [vr["wind_speed"], vr["pitch_command"], vr["gen_torque_command"]]
        kp0, ki0, thk = 0.01882681, 0.008068634, 6.302336 * math.pi / 180   # Jonkman Table 7-2
        omg_ref = p.rated_rotor_speed * p.gear_ratio
        p_mech = p.rated_gen_torque * omg_ref
        integ = pitch0 * (1 + pitch0 / thk) / ki0
        n = int(round(t_end / step))
        y = fmu.getReal(outs)
        wall0 = time.perf_counter()
        for k in range(n):
            t = k * step
            err = y[1] - omg_ref
            gk = 1 / (1 + y[2] / thk)
            integ = min(max(integ + err * step, 0.0), 1.5 / (ki0 * gk))
            pitch_cmd = min(max(gk * (kp0 * err + ki0 * integ), 0.0), p.pitch_max)
            torque = min(p_mech / max(y[1], 1.0), p.gen_torque_max)
            wind = wind_mean + 2.0 * math.sin(2 * math.pi * t / 20.0)
            fmu.setReal(ins, [wind, pitch_cmd, torque])
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=step)
            y = fmu.getReal(outs)
        wall = time.perf_counter() - wall0
        fmu.terminate()
    finally:
        fmu.freeInstance()
        shutil.rmtree(unzip, ignore_errors=True)
    return {"turbine": turbine, "steps": n, "step": step, "wall_s": wall,
            "ms_per_step": 1e3 * wall / n, "rtf": wall / t_end, "final_rotor_speed": y[0],
            "final_pitch": y[2], "final_power": y[3]}


if __name__ == "__main__":
    import sys

    for name in sys.argv[1:] or ["nrel5mw"]:
        print(benchmark(name))
