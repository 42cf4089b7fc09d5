"""The bundled rotorcraft plant FMU (registered as ``helicopter`` in ``cosim.plants``)."""
from __future__ import annotations

from pathlib import Path

from cosim.fmi.builder import build_fmu

SLAVE_SCRIPT = Path(__file__).with_name("helicopter_slave.py")


def build(force: bool = False) -> Path:
    """Path of the (cached) helicopter FMU, built from ``fmus/helicopter_slave.py`` + ``models``."""
    from cosim.fmus.helicopter_slave import DISPLAY_UNITS, UNITS

    return build_fmu(SLAVE_SCRIPT, packages=("cosim.models", "cosim.fmus.runtime"), units=UNITS,
                     display_units=DISPLAY_UNITS, force=force)
