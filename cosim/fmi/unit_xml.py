"""Declare units in a built FMU's modelDescription.xml (pythonfmu 0.7 cannot).

``declare_units(fmu, units, display_units)`` sets the ``unit`` (and ``displayUnit``) attribute
of each named Real variable and writes a ``<UnitDefinitions>`` element with the SI base-unit
exponents of every unit used and its display units (``cosim.core.units.CATALOGUE`` and
``DISPLAY_UNITS``), so fmpy, libcosim and SSP tools read them as from any other exporter.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Mapping

from cosim.core.units import CATALOGUE, DISPLAY_UNITS, conversion
from cosim.fmi.step_constraint import rewrite_description


def _definitions(used: set[str], display: set[str]) -> ET.Element:
    """``<UnitDefinitions>``: one ``<Unit>`` per used unit with its BaseUnit and display units
    (every catalogued one, so a tool can offer them; the chosen defaults among them)."""
    root = ET.Element("UnitDefinitions")
    for name in sorted(used):
        unit = ET.SubElement(root, "Unit", name=name)
        ET.SubElement(unit, "BaseUnit", CATALOGUE[name].attributes())
        for d in sorted(set(DISPLAY_UNITS.get(name, ())) | {d for u, d in display if u == name}):
            factor, offset = conversion(name, CATALOGUE[name], d, CATALOGUE[d])
            attrib = {"name": d, "factor": repr(factor)}
            if offset:
                attrib["offset"] = repr(offset)
            ET.SubElement(unit, "DisplayUnit", attrib)
    return root


def annotate(root: ET.Element, units: Mapping[str, str],
             display_units: Mapping[str, str] | None = None) -> None:
    """Write the units into a parsed FMI 2.0 model description (in place).

    units: variable -> unit name (a ``CATALOGUE`` key); display_units: variable -> default
    display unit.  ValueError for a variable that is not Real or absent, a unit or display unit
    the catalogue does not know, or a display unit of another dimension."""
    display_units = dict(display_units or {})
    reals = {sv.get("name"): sv.find("Real") for sv in root.iter("ScalarVariable")}
    for var in [*units, *display_units]:
        if reals.get(var) is None:
            raise ValueError(f"units: '{var}' is not a Real variable of {root.get('modelName')}")
    used, display = set(), set()
    for var, unit in units.items():
        if unit not in CATALOGUE:
            raise ValueError(f"units: '{var}' has unit '{unit}', which cosim.core.units.CATALOGUE "
                             "does not define")
        reals[var].set("unit", unit)
        used.add(unit)
    for var, d in display_units.items():
        unit = units.get(var)
        if unit is None or d not in CATALOGUE:
            raise ValueError(f"display_units: '{var}' needs a unit and a catalogued display unit")
        conversion(unit, CATALOGUE[unit], d, CATALOGUE[d], where=f"display_units '{var}'")
        reals[var].set("displayUnit", d)
        display.add((unit, d))
    old = root.find("UnitDefinitions")
    if old is not None:
        root.remove(old)
    if used:
        after = [i for i, e in enumerate(root) if e.tag in ("ModelExchange", "CoSimulation")]
        root.insert(max(after) + 1 if after else 0, _definitions(used, display))


def declare_units(fmu: Path, units: Mapping[str, str],
                  display_units: Mapping[str, str] | None = None) -> None:
    """Rewrite the FMU archive at ``fmu`` with the units declared (see ``annotate``)."""
    rewrite_description(fmu, lambda root: annotate(root, units, display_units))
