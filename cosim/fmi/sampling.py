"""Sampled FMUs: an FMU whose outputs after ``doStep(t, h)`` belong to t, declared in its model
description.

A Co-Simulation FMU's outputs after ``doStep(t, h)`` are its values at t + h (FMI 2.0 sec. 4.2.2).
A sampled controller packaged as an FMU (``cosim export-fmu``, ``cosim.export.controller_slave``)
computes in ``doStep(t, h)`` the command of its inputs at t and holds it over [t, t + h): its
outputs after the step belong to t, as a Python controller's do.  Such an FMU says so with this
project's vendor annotation (FMI 2.0 sec. 2.2.6, tool ``cosim.fmi.step_constraint.TOOL``):

    <VendorAnnotations><Tool name="cosim-adaptive"><SampledOutputs/></Tool></VendorAnnotations>

(FMI 3.0: ``<Annotations><Annotation type="cosim-adaptive"><SampledOutputs/>...``, written by
``cosim.export.controller_fmu3``)

and declares each output to depend on every input (``<Outputs><Unknown dependencies=...>``: its
command follows its inputs at t, direct feedthrough).  ``FMUComponent`` then records it as it
records a Python controller (``Component.samples_at_step_start``).  Other tools ignore the
annotation; they see an ordinary FMU.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from cosim.fmi.step_constraint import DESCRIPTION, TOOL, rewrite_description, tool_element

TAG = "SampledOutputs"


def annotate(root: ET.Element) -> None:
    """Write the annotation and the outputs' dependencies on every input into a parsed FMI 2.0
    model description (in place)."""
    tool = tool_element(root)
    for old in tool.findall(TAG):
        tool.remove(old)
    ET.SubElement(tool, TAG)
    variables = list(root.iter("ScalarVariable"))
    inputs = " ".join(str(i) for i, sv in enumerate(variables, start=1)
                      if sv.get("causality") == "input")
    outputs = root.find("ModelStructure/Outputs")
    for unknown in [] if outputs is None else outputs.iter("Unknown"):
        unknown.set("dependencies", inputs)
        unknown.set("dependenciesKind", " ".join("dependent" for _ in inputs.split()))


def declare_sampled(fmu: Path) -> None:
    """Rewrite the FMU archive at ``fmu`` with the annotation (see ``annotate``)."""
    rewrite_description(fmu, annotate)


def is_sampled(fmu: Path) -> bool:
    """Whether the FMU at ``fmu`` declares sampled outputs."""
    try:
        with zipfile.ZipFile(fmu) as z:
            text = z.read(DESCRIPTION)
    except (OSError, KeyError, zipfile.BadZipFile):
        return False
    if f"<{TAG}".encode() not in text:
        return False
    try:
        root = ET.fromstring(text)
    except ET.ParseError:
        return False
    return (root.find(f"VendorAnnotations/Tool[@name='{TOOL}']/{TAG}") is not None
            or root.find(f"Annotations/Annotation[@type='{TOOL}']/{TAG}") is not None)  # FMI 3.0
