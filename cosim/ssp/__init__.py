"""SSP (System Structure and Parameterization, Modelica Association) in and out.

- ``read_ssp(path)``: a .ssp archive, a .ssd file or a folder with SystemStructure.ssd, validated
  against the SSP 1.0 / 2.0 schemas, as a ``SystemDescription`` (``cosim.ssp.reader``);
- ``ssp_scenario(path)``: the same as a scenario dict for ``cosim run system.ssp``, and
  ``include_system(data, base_dir)`` for a scenario TOML with ``system = "plant.ssp"``
  (``cosim.ssp.to_scenario``);
- ``write_ssp(scenario, out)``: the FMU part of a scenario as an SSP 1.0 archive
  (``cosim.ssp.writer``; CLI verb ``cosim export-ssp``).
"""
from cosim.core.units import UnitError  # noqa: F401
from cosim.ssp.reader import SystemDescription, is_ssp, read_ssp  # noqa: F401
from cosim.ssp.schema import SSPError  # noqa: F401
from cosim.ssp.to_scenario import include_system, ssp_scenario  # noqa: F401
