"""Compiled (C) plant FMUs of the bundled plants, with the pythonfmu twin as the fallback.

``build_kind(kind, build_compiled, build_twin, name)``: the FMU of a plant builder's ``kind``
argument -- "default": the compiled FMU when a C compiler is there (built lazily on first use and
cached, ``cosim.fmi.cbuild``), else the pythonfmu twin with one warning line; "c": the compiled
FMU; "python": the twin; ``fmi=3``: the compiled FMI 3.0 FMU (there is no FMI 3.0 twin).
``rk4_defines(...)``: the value-reference tables of ``fmus/c/rk4_plant.c``.
"""
from __future__ import annotations

import logging
from pathlib import Path
from typing import Callable, Mapping, Sequence

from cosim.core.errors import InputError

#: the C sources shipped with the bundled plants
C_DIR = Path(__file__).with_name("c")
#: the generic FMI 2.0 Co-Simulation shell (every compiled plant)
SHELL = (C_DIR / "fmi2_shell.c", C_DIR / "plant.h", C_DIR / "plant_state.c", C_DIR / "plant_state.h")
#: the generic FMI 3.0 shell (the same plant glue)
SHELL3 = (C_DIR / "fmi3_shell.c", C_DIR / "fmi3_shell.h", C_DIR / "fmi3_unsupported.c",
          C_DIR / "plant.h", C_DIR / "plant_state.c", C_DIR / "plant_state.h")


def shell(fmi: int) -> tuple[Path, ...]:
    """The shell's sources for FMI version ``fmi`` (2 or 3)."""
    return SHELL3 if fmi == 3 else SHELL

log = logging.getLogger("cosim")
_warned: set[str] = set()


#: values of a plant builder's ``kind`` argument
KINDS = ("default", "c", "python")
#: values of a plant builder's ``fmi`` argument (FMI version)
VERSIONS = (2, 3)


def build_kind(kind: str, build_compiled: Callable[[], Path], build_twin: Callable[[], Path],
               name: str, fmi: int = 2) -> Path:
    """The FMU of plant ``name`` of ``kind`` and FMI version ``fmi`` (see the module docstring);
    InputError for another kind or version or for an FMI 3.0 "python" FMU, RuntimeError for "c"
    (or FMI 3.0) without a C compiler."""
    from cosim.fmi.cbuild import compiler  # lazy: pulls fmpy, numpy

    if kind not in KINDS:
        raise InputError(f"FMU kind must be one of {', '.join(KINDS)}, got {kind!r}")
    if fmi not in VERSIONS:
        raise InputError(f"FMI version must be 2 or 3, got {fmi!r}")
    if fmi == 3:
        if kind == "python":
            raise InputError(f"plant {name}: the pythonfmu FMUs are FMI 2.0 only; the FMI 3.0 "
                             "FMU is the compiled one (kind c)")
        return build_compiled()
    if kind != "default":
        return build_compiled() if kind == "c" else build_twin()
    if compiler() is None:
        if name not in _warned:
            _warned.add(name)
            log.warning("no C compiler (gcc): plant %s runs as its pythonfmu FMU", name)
        return build_twin()
    return build_compiled()


def rk4_defines(refs: Mapping[str, int], *, states: Sequence[str], initial: Sequence[str],
                derivatives: Sequence[str], inputs: Sequence[str], parameters: Sequence[str],
                internal_step: str = "internal_step") -> str:
    """The ``RK4_*`` lines of plant_table.h for ``fmus/c/rk4_plant.c`` (value references of the
    named variables; KeyError names a variable the twin does not have)."""
    from cosim.fmi.cbuild import c_array  # lazy: pulls fmpy, numpy

    lines = [f"#define RK4_NX {len(states)}\n#define RK4_NU {len(inputs)}\n"
             f"#define RK4_NP {len(parameters)}\n"
             f"#define RK4_VR_INTERNAL_STEP {refs[internal_step]}\n"
             f'#define RK4_INPUT_LABEL "{inputs[0] if inputs else "-"}"\n']
    for key, names in (("X", states), ("INIT", initial), ("DX", derivatives), ("U", inputs),
                       ("P", parameters)):
        lines.append(c_array(f"RK4_VR_{key}", [refs[n] for n in names]))
    return "".join(lines)
