"""The exudyn NREL 5-MW plant FMU (``nrel5mw_exudyn`` in ``cosim.plants``) and its real-time
benchmark helper.  Built and cached like ``cosim.fmus.turbine`` (``cosim.fmus.builder.build_fmu``
with ``cosim.models`` bundled); exudyn itself is imported from the running environment."""
from __future__ import annotations

from pathlib import Path

from cosim.fmus.builder import build_fmu

SLAVE_SCRIPT = Path(__file__).with_name("exudyn_slave.py")


def build(force: bool = False) -> Path:
    """Path of the (cached) exudyn NREL 5-MW plant FMU."""
    return build_fmu(SLAVE_SCRIPT, packages=("cosim.models",), force=force)
