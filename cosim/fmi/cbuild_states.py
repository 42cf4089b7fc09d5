"""Continuous states of a compiled plant FMU that its pythonfmu twin keeps hidden.

A Model Exchange interface needs every continuous state and its derivative as a variable (FMI
2.0.4 sec. 3.1); the turbine twin integrates its states inside doStep and shows only outputs.
``state_variables(states)`` gives a ``CPlant.variables`` hook appending, after the twin's
variables (their value references unchanged), one local Real ``state.<name>`` and one local Real
``der(state.<name>)`` per state (structured names, FMI 2.0.4 sec. 2.2.9), with their units
declared in ``<UnitDefinitions>``; ``state_map(states)`` is the ``CPlant.me_states`` of them.
``append_derivatives(root, names)``: only a local ``der(<name>)`` for states the twin shows as
variables (the helicopter's flapping, inflow, engine and governor states).
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import Callable, Mapping, Sequence

from cosim.core.units import rate
from cosim.fmi.unit_xml import annotate


def state_name(name: str) -> str:
    """Variable name of a hidden state (``state.azimuth``)."""
    return f"state.{name}"


def derivative_name(name: str) -> str:
    """Variable name of a hidden state's derivative (``der(state.azimuth)``)."""
    return f"der({state_name(name)})"


def state_map(states: Sequence[tuple[str, str]]) -> dict[str, str]:
    """``CPlant.me_states``: state variable -> its derivative variable."""
    return {state_name(n): derivative_name(n) for n, _ in states}


def _local(name: str, vr: int, description: str, unit: str) -> ET.Element:
    sv = ET.Element("ScalarVariable", {"name": name, "valueReference": str(vr),
                                       "description": description, "causality": "local",
                                       "variability": "continuous", "initial": "calculated"})
    ET.SubElement(sv, "Real", {"unit": unit} if unit else {})
    sv.text, sv.tail = "\n\t\t\t", "\n\t\t"
    sv[0].tail = "\n\t\t"
    return sv


def append_states(root: ET.Element, states: Sequence[tuple[str, str]]) -> None:
    """Append the state and derivative locals of ``states`` ((name, unit), unit '' for none) to
    a parsed model description (in place); value references continue after the last one."""
    _append(root, [entry for name, unit in states for entry in (
        (state_name(name), f"hidden state {name}", unit),
        (derivative_name(name), f"time derivative of {name}", rate(unit) if unit else ""))])


def append_derivatives(root: ET.Element, states: Sequence[str]) -> None:
    """Append a local ``der(<state>)`` for each of the description's variables ``states`` (in
    place, units from the states'): the derivatives of states the twin shows without one."""
    units = {sv.get("name"): sv.find("Real").get("unit", "") for sv in root.iter("ScalarVariable")
             if sv.find("Real") is not None}
    _append(root, [(f"der({name})", f"time derivative of {name}", rate(units[name]))
                   for name in states])


def _append(root: ET.Element, entries: Sequence[tuple[str, str, str]]) -> None:
    """Append locals (name, description, unit) and declare every unit used."""
    variables = root.find("ModelVariables")
    vr = len(list(variables.iter("ScalarVariable")))
    for k, (name, description, unit) in enumerate(entries):
        variables.append(_local(name, vr + k, description, unit))
    units: dict[str, str] = {}
    display: dict[str, str] = {}
    for sv in root.iter("ScalarVariable"):
        real = sv.find("Real")
        if real is not None and real.get("unit"):
            units[sv.get("name")] = real.get("unit")
            if real.get("displayUnit"):
                display[sv.get("name")] = real.get("displayUnit")
    annotate(root, units, display)


def state_variables(states: Sequence[tuple[str, str]]) -> Callable[[ET.Element], None]:
    """``CPlant.variables`` hook appending the locals of ``states`` (see ``append_states``)."""
    return lambda root: append_states(root, states)


def first_derivative_vr(refs: Mapping[str, int], states: Sequence[tuple[str, str]]) -> int:
    """Value reference of the first derivative local (the shell computes variables from there on
    only when read, ``PLANT_ME_LAZY_VR``)."""
    return refs[derivative_name(states[0][0])]
