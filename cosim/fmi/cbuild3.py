"""The FMI 3.0 model description of a compiled plant FMU, from its FMI 2.0 one.

``fmi3_description(md2)`` turns the parsed FMI 2.0 description that ``cosim.fmi.cbuild`` writes
for a compiled plant (the pythonfmu twin's, with GUID, Model Exchange and InitialUnknowns) into
the FMI 3.0 description of the same FMU built around ``fmus/c/fmi3_shell.c``:

- every ``Real`` variable becomes a ``Float64`` of the same name, value reference, causality,
  variability, initial, start, unit, display unit and declared type; a ``String`` parameter a
  ``String`` with ``<Start value=""/>``; ``derivative`` (an FMI 2.0 index) becomes the state's
  value reference (FMI 3.0 sec. 2.4.7.4);
- FMI 3.0 needs exactly one independent variable: ``time`` (s) is added with the value
  reference after the last (FMI 2.0's time is implicit);
- ``<SimpleType><Real .../></SimpleType>`` becomes ``<Float64Type .../>``, units and the default
  experiment are copied, ``guid`` becomes ``instantiationToken``;
- ``<Outputs>``/``<Derivatives>``/``<InitialUnknowns>`` of ``<Unknown index=...>`` become
  ``<Output>``/``<ContinuousStateDerivative>``/``<InitialUnknown valueReference=...>`` (with
  ``dependencies`` translated from indices to value references where the twin gives them).

The FMU's source files are listed in ``sources/buildDescription.xml`` only (FMI 3.0 has no
``<SourceFiles>`` in the model description).
"""
from __future__ import annotations

import xml.etree.ElementTree as ET

#: attributes of an FMI 2.0 <ScalarVariable> kept on the FMI 3.0 variable
_VARIABLE_KEYS = ("name", "valueReference", "description", "causality", "variability", "initial")
#: attributes of an FMI 2.0 <Real> kept on the FMI 3.0 <Float64> (``derivative`` is translated)
_REAL_KEYS = ("declaredType", "quantity", "unit", "displayUnit", "relativeQuantity", "min",
              "max", "nominal", "unbounded", "start", "reinit")
#: FMI 2.0 <ModelStructure> list -> FMI 3.0 element of each of its unknowns
_STRUCTURE = (("Outputs", "Output"), ("Derivatives", "ContinuousStateDerivative"),
              ("InitialUnknowns", "InitialUnknown"))
_TOP = ("modelName", "description", "author", "version", "copyright", "license",
        "generationTool", "generationDateAndTime", "variableNamingConvention")


def fmi3_description(md2: ET.Element) -> ET.Element:
    """The FMI 3.0 ``<fmiModelDescription>`` of the compiled FMU whose FMI 2.0 one is ``md2``
    (see the module docstring); ValueError for a variable that is neither Real nor String."""
    root = ET.Element("fmiModelDescription", {"fmiVersion": "3.0"})
    for key in _TOP:
        if md2.get(key) is not None:
            root.set(key, md2.get(key))
    root.set("instantiationToken", md2.get("guid"))
    _interfaces(md2, root)
    for tag in ("UnitDefinitions",):
        if md2.find(tag) is not None:
            root.append(md2.find(tag))
    _types(md2, root)
    categories = md2.find("LogCategories")
    if categories is not None:
        for c in categories:
            c.set("description", c.get("description", "").replace("fmi2", "fmi3"))
        root.append(categories)
    if md2.find("DefaultExperiment") is not None:
        root.append(md2.find("DefaultExperiment"))
    variables = list(md2.iter("ScalarVariable"))
    _variables(variables, ET.SubElement(root, "ModelVariables"))
    _structure(md2.find("ModelStructure"), ET.SubElement(root, "ModelStructure"))
    ET.indent(root, space="\t")
    return root


def _interfaces(md2: ET.Element, root: ET.Element) -> None:
    """``<ModelExchange>`` (where the FMI 2.0 FMU has one) and ``<CoSimulation>``."""
    common = {"needsExecutionTool": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
              "canGetAndSetFMUState": "true", "canSerializeFMUState": "true"}
    me = md2.find("ModelExchange")
    if me is not None:
        ET.SubElement(root, "ModelExchange", {"modelIdentifier": me.get("modelIdentifier"),
                                              **common, "needsCompletedIntegratorStep": "false"})
    cs = md2.find("CoSimulation")
    ET.SubElement(root, "CoSimulation", {"modelIdentifier": cs.get("modelIdentifier"), **common,
                                         "canHandleVariableCommunicationStepSize": "true"})


def _types(md2: ET.Element, root: ET.Element) -> None:
    """``<TypeDefinitions>`` of ``<Float64Type>`` from FMI 2.0's Real simple types."""
    types = md2.find("TypeDefinitions")
    if types is None:
        return
    out = ET.SubElement(root, "TypeDefinitions")
    for st in types.iter("SimpleType"):
        real = st.find("Real")
        if real is None:
            raise ValueError(f"type {st.get('name')}: only Real types are supported")
        attrs = {k: v for k, v in st.attrib.items() if k in ("name", "description")}
        ET.SubElement(out, "Float64Type", {**attrs, **real.attrib})


def _variables(variables: list[ET.Element], out: ET.Element) -> None:
    """The ``<Float64>``/``<String>`` variables and the independent ``time`` after them."""
    for sv in variables:
        attrs = {k: sv.get(k) for k in _VARIABLE_KEYS if sv.get(k) is not None}
        real, text = sv.find("Real"), sv.find("String")
        if real is not None:
            attrs.update({k: real.get(k) for k in _REAL_KEYS if real.get(k) is not None})
            if real.get("derivative") is not None:   # FMI 2.0 index -> the state's value reference
                attrs["derivative"] = variables[int(real.get("derivative")) - 1].get("valueReference")
            ET.SubElement(out, "Float64", attrs)
        elif text is not None:
            ET.SubElement(ET.SubElement(out, "String", attrs), "Start",
                          value=text.get("start", ""))
        else:
            raise ValueError(f"variable {sv.get('name')}: only Real and String variables are supported")
    time = {"name": "time", "valueReference": str(len(variables)), "causality": "independent",
            "variability": "continuous", "description": "simulation time"}
    ET.SubElement(out, "Float64", {**time, "unit": "s"} if _has_unit(variables, "s") else time)


def _has_unit(variables: list[ET.Element], unit: str) -> bool:
    """Whether some variable uses ``unit`` (so ``<UnitDefinitions>`` defines it)."""
    return any(sv.find("Real") is not None and sv.find("Real").get("unit") == unit
               for sv in variables)


def _structure(structure: ET.Element | None, out: ET.Element) -> None:
    """FMI 3.0 ``<ModelStructure>`` (value references are FMI 2.0 indices - 1, as cbuild
    requires of the twin)."""
    if structure is None:
        return
    for group, tag in _STRUCTURE:
        element = structure.find(group)
        for u in [] if element is None else element.iter("Unknown"):
            attrs = {"valueReference": str(int(u.get("index")) - 1)}
            if u.get("dependencies") is not None:
                attrs["dependencies"] = " ".join(str(int(i) - 1) for i in u.get("dependencies").split())
                if u.get("dependenciesKind") is not None:
                    attrs["dependenciesKind"] = u.get("dependenciesKind")
            ET.SubElement(out, tag, attrs)
