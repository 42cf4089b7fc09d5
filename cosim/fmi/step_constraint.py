"""An FMU's fixed internal step, declared in its model description and checked before a run.

FMI 2.0 gives a Co-Simulation FMU its communication step only in ``fmi2DoStep``, so an FMU with
a fixed internal (physics) step can refuse a step it cannot take only once the run has started.
FMI 3.0 declares such a step as ``<CoSimulation fixedInternalStepSize=...>``; for an FMU whose
internal step is a parameter the user may change, this project writes a vendor annotation (FMI
2.0 sec. 2.2.6 ``<VendorAnnotations>``; tool name ``TOOL``):

    <VendorAnnotations><Tool name="cosim-adaptive">
      <StepConstraint internalStep="timestep" substeps="substeps"/>
    </Tool></VendorAnnotations>

``internalStep`` names a Real parameter (s) that holds the internal step, ``substeps`` an
optional Integer parameter: when it is above 0 the communication step must equal substeps x the
internal step, otherwise it must be an integer multiple of the internal step.
``check_step(component, h, where)`` applies that (or FMI 3's ``fixedInternalStepSize``) to the
parameter values a scenario gives, so a step the FMU would refuse is bad input (exit 2) at build
time rather than a failed ``doStep`` at t = 0 (exit 1).  The MuJoCo wrapper declares it.
"""
from __future__ import annotations

import os
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from cosim.core.errors import InputError

TOOL = "cosim-adaptive"
DESCRIPTION = "modelDescription.xml"
#: relative tolerance of "an integer multiple" (the MuJoCo slave's own test uses the same)
RTOL = 1e-9
#: elements a model description may hold before <VendorAnnotations> (FMI 2.0 schema order)
_BEFORE = ("ModelExchange", "CoSimulation", "UnitDefinitions", "TypeDefinitions",
           "LogCategories", "DefaultExperiment")


@dataclass(frozen=True)
class StepConstraint:
    """internal_step: the internal step in s, or the name of the parameter holding it;
    substeps: name of the Integer parameter of sub-steps per communication step (or None)."""

    internal_step: float | str
    substeps: str | None = None


def rewrite_description(fmu: Path, edit: Callable[[ET.Element], None]) -> None:
    """Rewrite the FMU archive at ``fmu`` with ``edit`` applied to its parsed model description
    (atomically: a new archive replaces the old one)."""
    fmu = Path(fmu)
    with zipfile.ZipFile(fmu) as z:
        root = ET.fromstring(z.read(DESCRIPTION))
        edit(root)
        text = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
        tmp = fmu.with_name(fmu.name + ".edit")
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as out:
            for info in z.infolist():
                out.writestr(info, text if info.filename == DESCRIPTION else z.read(info))
    os.replace(tmp, fmu)


def annotate(root: ET.Element, internal_step: str, substeps: str | None = None) -> None:
    """Write the StepConstraint vendor annotation into a parsed model description (in place).
    ValueError if a named parameter is not a parameter of the FMU."""
    params = {sv.get("name"): sv for sv in root.iter("ScalarVariable")
              if sv.get("causality") == "parameter"}
    for name, kind in ((internal_step, "Real"), (substeps, "Integer")):
        if name is not None and (name not in params or params[name].find(kind) is None):
            raise ValueError(f"step constraint: '{name}' is not a {kind} parameter of "
                             f"{root.get('modelName')}")
    tool = tool_element(root)
    for old in tool.findall("StepConstraint"):
        tool.remove(old)
    attrib = {"internalStep": internal_step, **({"substeps": substeps} if substeps else {})}
    ET.SubElement(tool, "StepConstraint", attrib)


def tool_element(root: ET.Element) -> ET.Element:
    """This project's ``<VendorAnnotations><Tool name=TOOL>`` of a parsed model description,
    made (in schema order) when it is not there."""
    vendor = root.find("VendorAnnotations")
    if vendor is None:
        vendor = ET.Element("VendorAnnotations")
        after = [i for i, e in enumerate(root) if e.tag in _BEFORE]
        root.insert(max(after) + 1 if after else 0, vendor)
    tool = vendor.find(f"Tool[@name='{TOOL}']")
    return tool if tool is not None else ET.SubElement(vendor, "Tool", name=TOOL)


def declare_step_constraint(fmu: Path, internal_step: str, substeps: str | None = None) -> None:
    """Rewrite the FMU at ``fmu`` with the StepConstraint annotation (see ``annotate``)."""
    rewrite_description(fmu, lambda root: annotate(root, internal_step, substeps))


def read_step_constraint(fmu: Path, md) -> StepConstraint | None:
    """The FMU's declared constraint: this project's annotation, else FMI 3.0's
    ``fixedInternalStepSize``, else None.  md: fmpy's ModelDescription of the same file."""
    fixed = getattr(md.coSimulation, "fixedInternalStepSize", None) if md.coSimulation else None
    try:
        with zipfile.ZipFile(fmu) as z:
            text = z.read(DESCRIPTION)
        # parsed again only when it holds the annotation (most FMUs do not)
        root = ET.fromstring(text) if b"<StepConstraint" in text else None
    except (OSError, KeyError, ET.ParseError, zipfile.BadZipFile):
        root = None
    node = None if root is None else root.find(f"VendorAnnotations/Tool[@name='{TOOL}']/StepConstraint")
    if node is not None and node.get("internalStep"):
        return StepConstraint(node.get("internalStep"), node.get("substeps") or None)
    if fixed:
        return StepConstraint(float(fixed))
    return None


def step_problem(constraint: StepConstraint, value_of: Callable[[str], float], h: float) -> str | None:
    """Why the communication step ``h`` (s) breaks the constraint, or None if it keeps it.
    value_of: a parameter's value by name (the scenario's, else its start value)."""
    named = isinstance(constraint.internal_step, str)
    dt = float(value_of(constraint.internal_step)) if named else float(constraint.internal_step)
    what = f"{constraint.internal_step} = {dt:g} s" if named else f"the FMU's fixed internal step {dt:g} s"
    if not dt > 0:
        return f"its internal step {what} must be positive"
    n = int(value_of(constraint.substeps)) if constraint.substeps else 0
    if n > 0:
        if abs(n * dt - h) > RTOL * h:
            return (f"the step {h:g} s must equal {constraint.substeps} x {constraint.internal_step}"
                    f" = {n} x {dt:g} s = {n * dt:g} s")
        return None
    k = round(h / dt)
    if k < 1 or abs(k * dt - h) > RTOL * h:
        return f"the step {h:g} s is not an integer multiple of {what}"
    return None


def check_step(component, h: float, where: str) -> None:
    """InputError (exit 2) when an FMU component's declared step constraint refuses ``h``.
    Components that declare none (and non-FMU components) pass."""
    constraint = getattr(component, "step_constraint", None)
    if constraint is None:
        return
    problem = step_problem(constraint, component.parameter_value, h)
    if problem:
        raise InputError(f"{where}: FMU '{component.name}' ({component.path.name}) has a fixed "
                         f"internal step: {problem}; change the step or the parameter")
