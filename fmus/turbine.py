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
