"""The bundled rotorcraft plant FMU (registered as ``helicopter`` in ``cosim.plants``).

``build(kind="default")``: the plant as scenarios use it -- the compiled FMU (``build_compiled``:
C around CasADi-generated code of ``cosim.models.rotorcraft.plant``, ``fmus/c/helicopter_plant.c``),
or the pythonfmu FMU (``build_python``, ``fmus/helicopter_slave.py``) where no C compiler is found.
Both have the same variables, units, hover trim (``plant.hover_trim`` of the parameters set, here
as a generated C function) and integration (RK4 sub-steps of ``internal_step``, the failure flag
held over each communication step).
"""
from __future__ import annotations

from pathlib import Path

from cosim.fmus import BUNDLED
from cosim.fmus.compiled import C_DIR, build_kind, shell

SLAVE_SCRIPT = Path(__file__).with_name("helicopter_slave.py")
#: the pythonfmu twin's physical parameters, in the order of the C glue's parameter vector q
PARAM_NAMES = ("mass", "oei_power", "drag_area", "download_fraction", "ground_effect")


def build_python(force: bool = False) -> Path:
    """Path of the (cached) pythonfmu helicopter FMU, from ``fmus/helicopter_slave.py`` + ``models``."""
    from cosim.fmi.builder import build_fmu  # lazy: pulls pythonfmu, fmpy
    from cosim.fmus.helicopter_slave import DISPLAY_UNITS, UNITS  # lazy: pulls casadi, pythonfmu

    return build_fmu(SLAVE_SCRIPT, packages=BUNDLED, units=UNITS,
                     display_units=DISPLAY_UNITS, force=force)


def casadi_functions() -> list:
    """The CasADi Functions compiled into the C FMU, q = ``PARAM_NAMES`` values:
    ``plant_trim(hover_height, q) -> (xp[12], u[2], p_ff)`` (``plant.hover_trim``),
    ``plant_sub(xp, u, failed, p_ff, q, h) -> xp(t + h)`` (one RK4 sub-step of the twin's
    ``rk4_function``), ``plant_out(xp, u, failed, p_ff, q) -> (outputs[5], der_reduced[8],
    xp'[12])`` (the twin's ``OUTPUT_NAMES``, ``DERIVATIVE_NAMES`` and the plant state rate)."""
    import casadi as ca

    from cosim.fmus.helicopter_slave import OUTPUT_NAMES, plant_params  # lazy: pulls casadi, pythonfmu
    from cosim.models.integrators import rk4_function  # lazy: pulls casadi, numpy
    from cosim.models.rotorcraft import plant as rp  # lazy: pulls casadi, numpy

    q = ca.SX.sym("q", len(PARAM_NAMES))
    pp = plant_params({name: q[i] for i, name in enumerate(PARAM_NAMES)})
    height = ca.SX.sym("hover_height")
    xp0, u0, info = rp.hover_trim(height, pp)
    trim = ca.Function("plant_trim", [height, q],
                       [ca.vertcat(*xp0), ca.vertcat(*u0), info["P_governor_ff"]])
    x = ca.SX.sym("x", len(rp.PLANT_STATE_NAMES))
    u = ca.SX.sym("u", 2)
    failed, p_ff = ca.SX.sym("failed"), ca.SX.sym("p_ff")
    xd, outs = rp.dynamics(x, u, failed, p_ff, pp)
    f = ca.Function("plant_f", [x, u, failed, p_ff, q], [xd])
    out = ca.Function("plant_out", [x, u, failed, p_ff, q],
                      [ca.vertcat(*[outs[k] for k in OUTPUT_NAMES]),
                       ca.vertcat(xd[0:7], outs["der_P_e"]), xd])
    return [trim, rk4_function(f, 1, "plant_sub"), out]


def _defines(refs) -> str:
    """The ``HC_*`` lines of plant_table.h (value references of ``fmus/c/helicopter_plant.c``)."""
    from cosim.fmi.cbuild import c_array  # lazy: pulls fmpy, numpy
    from cosim.fmus.helicopter_slave import DERIVATIVE_NAMES, OUTPUT_NAMES  # lazy: pulls casadi, pythonfmu
    from cosim.models.rotorcraft.plant import PLANT_STATE_NAMES  # lazy: pulls casadi, numpy

    lines = [f"#define HC_NX {len(PLANT_STATE_NAMES)}\n#define HC_NQ {len(PARAM_NAMES)}\n"
             f"#define HC_NO {len(OUTPUT_NAMES)}\n#define HC_ND {len(DERIVATIVE_NAMES)}\n"]
    for name in ("collective", "cyclic", "hover_height", "failure_time", "internal_step",
                 "engine_failed", "trim_collective", "trim_cyclic"):
        lines.append(f"#define HC_VR_{name.upper()} {refs[name]}\n")
    for key, names in (("X", PLANT_STATE_NAMES), ("Q", PARAM_NAMES), ("O", OUTPUT_NAMES),
                       ("D", DERIVATIVE_NAMES), ("XD", list(state_derivatives().values()))):
        lines.append(c_array(f"HC_VR_{key}", [refs[n] for n in names]))
    return "".join(lines) + "#define PLANT_ME_EVENTS 1\n"


def state_derivatives() -> dict[str, str]:
    """Each plant state -> its derivative variable: the twin's ``der_<s>`` of the reduced
    model's states, the compiled FMU's local ``der(<s>)`` for the others (flapping, inflow,
    engines, governor integrator; ``cosim.fmi.cbuild_states.append_derivatives``)."""
    from cosim.fmus.helicopter_slave import DERIVATIVE_NAMES  # lazy: pulls casadi, pythonfmu
    from cosim.models.rotorcraft.plant import PLANT_STATE_NAMES  # lazy: pulls casadi, numpy

    shown = set(DERIVATIVE_NAMES)
    return {s: f"der_{s}" if f"der_{s}" in shown else f"der({s})" for s in PLANT_STATE_NAMES}


def build_compiled(force: bool = False, fmi: int = 2) -> Path:
    """Path of the (cached) compiled helicopter FMU (FMI ``fmi`` = 2 or 3 Co-Simulation and Model Exchange,
    C, ``cosim.fmi.cbuild``).  Besides the twin's variables it has the locals ``der(a1)``,
    ``der(lambda_i)``, ``der(P_1)``, ``der(P_2)``, ``der(I_gov)`` (``state_derivatives``)."""
    from cosim.fmi.cbuild import CPlant, build_c_fmu  # lazy: pulls fmpy, numpy
    from cosim.fmi.cbuild_states import append_derivatives  # lazy: pulls fmpy, numpy

    rates = state_derivatives()
    hidden = [s for s, der in rates.items() if der.startswith("der(")]
    plant = CPlant("helicopter", build_python(), (*shell(fmi), C_DIR / "helicopter_plant.c"),
                   casadi_functions, _defines, "helicopter", work=1 + len(PARAM_NAMES),
                   me_states=rates, variables=lambda root: append_derivatives(root, hidden),
                   fmi=fmi)
    return build_c_fmu(plant, force=force)


def build(force: bool = False, kind: str = "default", fmi: int = 2) -> Path:
    """Path of the helicopter FMU of ``kind``: "default" (what scenarios use: compiled, or
    pythonfmu without a C compiler), "c" or "python"; ``fmi=3``: the compiled FMI 3.0 FMU."""
    return build_kind(kind, lambda: build_compiled(force, fmi), lambda: build_python(force),
                      "helicopter", fmi)
