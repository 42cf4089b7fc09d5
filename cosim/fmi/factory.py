"""The component class for a scenario's FMU: plain, clocked Co-Simulation or Scheduled Execution.

``fmu_component(name, path, spec, parameters, rtol)`` reads the model description once and
returns a ``ScheduledFMU`` (``interface = "se"``, or an FMU whose only interface is Scheduled
Execution), a ``ClockedCoSimulation`` (an FMI 3 FMU with Clock variables, run in Co-Simulation
with event mode) or an ``FMUComponent``.  ``clock_ticks`` (triggered input clock -> tick times,
s) applies only to FMUs with clocks; Model Exchange FMUs with clocks are refused (one line).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from cosim.core.component import Component
from cosim.fmi.clocked import ClockedCoSimulation
from cosim.fmi.description import FMUInputError, read_description
from cosim.fmi.fmu_component import FMUComponent
from cosim.fmi.scheduled_component import ScheduledFMU


def has_clocks(md) -> bool:
    """An FMI 3 model description with Clock variables."""
    return md.fmiVersion.startswith("3") and any(v.type == "Clock" for v in md.modelVariables)


def fmu_component(name: str, path: Path, spec: dict, parameters: dict[str, Any],
                  rtol: float) -> Component:
    """The component for the FMU at ``path`` (see the module docstring)."""
    md = read_description(Path(path))
    interface, ticks = spec.get("interface"), spec.get("clock_ticks")
    only_se = md.scheduledExecution is not None and md.coSimulation is None and md.modelExchange is None
    if (interface or "").lower() == "se" or (interface is None and only_se):
        return ScheduledFMU(name, path, parameters, ticks)
    if has_clocks(md):
        if (interface or "cs").lower() != "cs":
            raise FMUInputError(f"components.{name}.interface: an FMU with clocks runs in "
                                "Co-Simulation ('cs') or Scheduled Execution ('se'), not "
                                f"'{interface}'")
        return ClockedCoSimulation(name, path, parameters, ticks, rtol=rtol,
                                   feedthrough=spec.get("feedthrough"))
    if ticks is not None:
        raise FMUInputError(f"components.{name}.clock_ticks: FMU {Path(path).name} has no clocks")
    return FMUComponent(name, path, parameters=parameters, interface=interface, rtol=rtol,
                        feedthrough=spec.get("feedthrough"))
