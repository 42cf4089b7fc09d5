"""Complete the ``<ModelStructure>`` of an FMI 2.0 model description that pythonfmu 0.7 writes
without ``<InitialUnknowns>``.

FMI 2.0.4, sec. 2.2.8: ``InitialUnknowns`` lists, in index order, every output whose ``initial``
is "approx" or "calculated" (an output's default is "calculated"), every calculated parameter
and, for Model Exchange, the state derivatives with such an ``initial``.  Without the element the
description is invalid (``fmpy.validation``: "ModelStructure/InitialUnknowns does not contain the
expected set of variables").  No ``dependencies`` attribute is written: each initial unknown is
then declared to depend on every known (the safe statement).
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from cosim.fmi.step_constraint import rewrite_description


def initial_unknown_indices(root: ET.Element) -> list[int]:
    """1-based indices of the variables that must be initial unknowns (outputs and calculated
    parameters whose ``initial`` is not "exact", and the derivatives listed under ``Derivatives``
    and their states with such an ``initial``)."""
    variables = list(root.iter("ScalarVariable"))
    found = set()
    for i, sv in enumerate(variables, start=1):
        causality, initial = sv.get("causality", "local"), sv.get("initial")
        if causality == "output" and initial in (None, "approx", "calculated"):
            found.add(i)
        elif causality == "calculatedParameter" and initial in (None, "approx", "calculated"):
            found.add(i)
    derivatives = root.find("ModelStructure/Derivatives")
    if derivatives is not None and root.find("ModelExchange") is not None:
        for u in derivatives.iter("Unknown"):
            index = int(u.get("index"))
            state = int(variables[index - 1].find("Real").get("derivative", "0"))
            for i in (index, state) if state else (index,):   # a state too (FMI 2.0.4 2.2.8)
                if variables[i - 1].get("initial") in (None, "approx", "calculated"):
                    found.add(i)
    return sorted(found)


def add_initial_unknowns(root: ET.Element) -> None:
    """Write ``<InitialUnknowns>`` (replacing one that is there) into a parsed description."""
    structure = root.find("ModelStructure")
    if structure is None:
        structure = ET.SubElement(root, "ModelStructure")
    old = structure.find("InitialUnknowns")
    if old is not None:
        structure.remove(old)
    indices = initial_unknown_indices(root)
    if not indices:
        return
    node = ET.SubElement(structure, "InitialUnknowns")   # last: after Outputs and Derivatives
    node.text, node.tail = "\n\t\t\t", "\n\t"
    for k, index in enumerate(indices):
        u = ET.SubElement(node, "Unknown", index=str(index))
        u.tail = "\n\t\t" if k == len(indices) - 1 else "\n\t\t\t"


def declare_initial_unknowns(fmu: Path) -> None:
    """Rewrite the FMU archive at ``fmu`` with its ``InitialUnknowns`` (see the module docstring)."""
    rewrite_description(fmu, add_initial_unknowns)
