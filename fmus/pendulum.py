"""The bundled pendulum plant FMU (registered as ``pendulum`` in ``cosim.plants``)."""
from __future__ import annotations

from pathlib import Path

from cosim.fmi.builder import build_fmu

SLAVE_SCRIPT = Path(__file__).with_name("pendulum_slave.py")


def build(force: bool = False) -> Path:
    """Path of the (cached) pendulum FMU, built from ``fmus/pendulum_slave.py`` + ``models``."""
    from cosim.fmus.pendulum_slave import DISPLAY_UNITS, UNITS

    return build_fmu(SLAVE_SCRIPT, packages=("cosim.models", "cosim.fmus.runtime"), units=UNITS,
                     display_units=DISPLAY_UNITS, force=force)
