"""The bundled pendulum plant FMU (registered as ``pendulum`` in ``cosim.plants``).

``build(kind="default")``: the plant as scenarios use it -- the compiled FMU (``build_compiled``), or the
pythonfmu FMU (``build_python``) where no C compiler is found.  Both have the same variables,
units and integration (RK4 sub-steps of ``internal_step``, ``fmus/pendulum_slave.py``).
"""
from __future__ import annotations

from pathlib import Path

from cosim.fmus import BUNDLED
from cosim.fmus.compiled import C_DIR, build_kind, rk4_defines, shell

SLAVE_SCRIPT = Path(__file__).with_name("pendulum_slave.py")


def build_python(force: bool = False) -> Path:
    """Path of the (cached) pythonfmu pendulum FMU, from ``fmus/pendulum_slave.py`` + ``models``."""
    from cosim.fmi.builder import build_fmu  # lazy: pulls pythonfmu, fmpy
    from cosim.fmus.pendulum_slave import DISPLAY_UNITS, UNITS  # lazy: pulls casadi, pythonfmu

    return build_fmu(SLAVE_SCRIPT, packages=BUNDLED, units=UNITS,
                     display_units=DISPLAY_UNITS, force=force)


def casadi_functions() -> list:
    """The CasADi Functions compiled into the C FMU: ``plant_sub(x, u, p, h)`` (one RK4 sub-step,
    the twin's ``rk4_function`` sub-step) and ``plant_f(x, u, p)`` (the dynamics)."""
    import casadi as ca

    from cosim.fmus.pendulum_slave import PARAM_NAMES  # lazy: pulls casadi, pythonfmu
    from cosim.models.integrators import rk4_function  # lazy: pulls casadi, numpy
    from cosim.models.pendulum import STATE_NAMES, PendulumParams, dynamics  # lazy: pulls casadi, numpy

    x = ca.SX.sym("x", len(STATE_NAMES))
    u = ca.SX.sym("u", 1)
    p = ca.SX.sym("p", len(PARAM_NAMES))
    params = PendulumParams(**{name: p[i] for i, name in enumerate(PARAM_NAMES)})
    f = ca.Function("plant_f", [x, u, p], [dynamics(x, u, params)])
    return [rk4_function(f, 1, "plant_sub"), f]


def build_compiled(force: bool = False, fmi: int = 2) -> Path:
    """Path of the (cached) compiled pendulum FMU (FMI ``fmi`` = 2 or 3 Co-Simulation and Model
    Exchange, C, ``cosim.fmi.cbuild``)."""
    from cosim.fmi.cbuild import CPlant, build_c_fmu  # lazy: pulls fmpy, numpy
    from cosim.fmus.pendulum_slave import (  # lazy: pulls casadi, pythonfmu
        DERIVATIVE_NAMES,
        INITIAL_NAMES,
        PARAM_NAMES,
    )
    from cosim.models.pendulum import CONTROL_NAMES, STATE_NAMES  # lazy: pulls casadi, numpy

    def defines(refs):
        return rk4_defines(refs, states=STATE_NAMES, initial=INITIAL_NAMES,
                           derivatives=DERIVATIVE_NAMES, inputs=CONTROL_NAMES,
                           parameters=PARAM_NAMES)

    plant = CPlant("pendulum", build_python(), (*shell(fmi), C_DIR / "rk4_plant.c"),
                   casadi_functions, defines, "pendulum",
                   me_states=dict(zip(STATE_NAMES, DERIVATIVE_NAMES)), fmi=fmi)
    return build_c_fmu(plant, force=force)


def build(force: bool = False, kind: str = "default", fmi: int = 2) -> Path:
    """Path of the pendulum FMU of ``kind``: "default" (what scenarios use: compiled, or pythonfmu
    without a C compiler), "c" or "python"; ``fmi=3``: the compiled FMI 3.0 FMU."""
    return build_kind(kind, lambda: build_compiled(force, fmi), lambda: build_python(force),
                      "pendulum", fmi)
