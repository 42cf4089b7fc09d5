"""The bundled wind-turbine plant FMUs (``nrel5mw`` and ``windpact15`` in ``cosim.plants``).

One slave script (``fmus/turbine_slave.py``) serves every turbine: ``build(turbine)`` writes a
copy with its ``TURBINE = ...`` line set to the turbine name into the FMU cache (so each turbine
gets its own cache key and FMU file) and builds it with ``models`` bundled (``build_python``).
``build_compiled(turbine)``: the compiled twin (C around CasADi-generated code of the same
equations, ``fmus/c/turbine_plant.c``); ``build(turbine, kind=...)`` picks one ("default":
compiled where a C compiler is found).
"""
from __future__ import annotations

import re
from pathlib import Path

from cosim.fmi.builder import build_fmu, cache_dir
from cosim.fmi.cbuild import CPlant, build_c_fmu, c_array
from cosim.fmi.cbuild_states import (
    derivative_name,
    first_derivative_vr,
    state_map,
    state_name,
    state_variables,
)
from cosim.fmus import BUNDLED
from cosim.fmus.compiled import C_DIR, build_kind, shell

SLAVE_SCRIPT = Path(__file__).with_name("turbine_slave.py")


def slave_script(turbine: str) -> Path:
    """Path of the per-turbine copy of the slave script (written when its content changes)."""
    from cosim.models.turbine.params import TURBINES  # lazy: pulls casadi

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


def build_python(turbine: str = "nrel5mw", force: bool = False) -> Path:
    """Path of the (cached) pythonfmu plant FMU of ``turbine`` ('nrel5mw' or 'windpact15')."""
    from cosim.fmus.turbine_slave import DISPLAY_UNITS, UNITS  # lazy: pulls casadi

    return build_fmu(slave_script(turbine), packages=BUNDLED,
                     units=UNITS, display_units=DISPLAY_UNITS, force=force)


def casadi_functions(turbine: str) -> list:
    """The CasADi Functions compiled into the C FMU (``fmus/c/turbine_plant.c``): the twin's
    ``plant_f`` (its expanded rhs), ``plant_out`` (outputs) and ``plant_aux`` (the inflow fixed
    point's quasi-steady velocities and the loads of the statics)."""
    import casadi as ca

    from cosim.fmus.turbine_slave import _model  # lazy: pulls casadi

    m = _model(turbine)
    x = m.rhs.sx_in()
    fns = [ca.Function("plant_f", x, m.rhs.call(x))]
    for name, fn in (("plant_out", m.outputs), ("plant_aux", m.aux)):
        args = fn.mx_in()
        fns.append(ca.Function(name, args, fn.call(args)))
    return fns


def _defines(turbine: str, refs) -> str:
    """The ``TB_*`` lines of plant_table.h: sizes, value references and the constants of
    ``PlantModel.initial_state`` (as Python computes them, written to round-trip)."""
    import math

    import numpy as np

    from cosim.models.turbine.bem import OYE_K  # lazy: pulls casadi
    from cosim.models.turbine.params import turbine_params  # lazy: pulls casadi
    from cosim.models.turbine.plant import INPUT_NAMES, NS, OUTPUT_NAMES, PARAM_NAMES  # lazy: pulls casadi
    from cosim.models.turbine.structure import modal_props  # lazy: pulls casadi

    p = turbine_params(turbine)
    mp = modal_props(p)
    n = 3 * p.blade.r.size
    constants = {"GEAR_RATIO": p.gear_ratio, "COS_TILT": np.cos(p.shaft_tilt), "K_T": mp.k_T,
                 "K_F": mp.k_f, "K_CF": mp.k_cf, "SHAFT_STIFFNESS": p.shaft_stiffness,
                 "OYE_K": OYE_K, "TWO_PI": 2 * math.pi}
    lines = [f"#define TB_NS {NS}\n#define TB_N {n}\n#define TB_NX {NS + 4 * n}\n"
             f"#define TB_NY {len(OUTPUT_NAMES)}\n"]
    lines += [f"#define TB_{k} {float(v)!r}\n" for k, v in constants.items()]
    for name in ("rotor_speed_0", "pitch_0", "gen_torque_0", "azimuth_0", "init_steady",
                 "internal_step"):
        lines.append(f"#define TB_VR_{name.upper()} {refs[name]}\n")
    lines.append(f"#define TB_VR_HOLD {refs['hold_rotor_speed']}\n")
    for key, names in (("U", INPUT_NAMES), ("Q", PARAM_NAMES), ("Y", OUTPUT_NAMES)):
        lines.append(c_array(f"TB_VR_{key}", [refs[k] for k in names]))
    states = hidden_states(turbine)
    lines.append(c_array("TB_VR_STATE", [refs[state_name(k)] for k, _ in states]))
    lines.append(c_array("TB_VR_DER", [refs[derivative_name(k)] for k, _ in states]))
    lines.append(f"#define PLANT_ME_LAZY_VR {first_derivative_vr(refs, states)}\n")
    return "".join(lines)


def hidden_states(turbine: str) -> list[tuple[str, str]]:
    """(name, unit) of every integrator state of ``turbine``'s plant (``STATE_NAMES``, then the
    Øye inflow blocks y_n, u_n, y_t, u_t per element, m/s): the Model Exchange states."""
    from cosim.fmus.turbine_slave import UNITS  # lazy: pulls casadi
    from cosim.models.turbine.params import turbine_params  # lazy: pulls casadi
    from cosim.models.turbine.plant import STATE_NAMES  # lazy: pulls casadi

    units = {**UNITS, **{f"flap_{k}": "m" for k in (1, 2, 3)},
             **{f"flap_rate_{k}": "m/s" for k in (1, 2, 3)}}
    n = 3 * turbine_params(turbine).blade.r.size
    return ([(name, units[name]) for name in STATE_NAMES]
            + [(f"{block}[{k}]", "m/s") for block in ("y_n", "u_n", "y_t", "u_t")
               for k in range(1, n + 1)])


def build_compiled(turbine: str = "nrel5mw", force: bool = False, fmi: int = 2) -> Path:
    """Path of the (cached) compiled plant FMU of ``turbine`` (FMI ``fmi`` = 2 or 3 CS and Model Exchange, C,
    ``cosim.fmi.cbuild``; hub-point wind only: a ``wind_field_file`` needs ``build_python``).
    Besides the twin's variables it has each hidden state and its derivative as locals
    (``cosim.fmi.cbuild_states``, after the twin's value references)."""
    states = hidden_states(turbine)
    plant = CPlant(f"turbine_{turbine}", build_python(turbine),
                   (*shell(fmi), C_DIR / "turbine_plant.c"), lambda: casadi_functions(turbine),
                   lambda refs: _defines(turbine, refs), turbine, work=len(states) + 3,
                   me_states=state_map(states), variables=state_variables(states),
                   fmi=fmi)
    return build_c_fmu(plant, force=force)


def build(turbine: str = "nrel5mw", force: bool = False, kind: str = "default",
          fmi: int = 2) -> Path:
    """Path of the plant FMU of ``turbine`` of ``kind`` ("default": compiled, or pythonfmu
    without a C compiler; "c"; "python"); ``fmi=3``: the compiled FMI 3.0 FMU."""
    return build_kind(kind, lambda: build_compiled(turbine, force, fmi),
                      lambda: build_python(turbine, force), turbine, fmi)


def build_nrel5mw(force: bool = False, kind: str = "default", fmi: int = 2) -> Path:
    """NREL 5-MW plant FMU."""
    return build("nrel5mw", force=force, kind=kind, fmi=fmi)


def build_windpact15(force: bool = False, kind: str = "default", fmi: int = 2) -> Path:
    """WindPACT 1.5 MW plant FMU (rotor derived from the 5-MW blade, see cosim.models.turbine.params)."""
    return build("windpact15", force=force, kind=kind, fmi=fmi)
