"""Write the FMU part of a scenario as an SSP 1.0 archive that other SSP tools open.

Promise: ``write_ssp(scenario, out)`` writes ``out`` (a ``.ssp`` zip) holding
``SystemStructure.ssd``, one ``resources/<component>.fmu`` per FMU component (bundled plants are
built first) and one ``parameters/<component>.ssv`` per component with parameters; every
connection between two FMU components becomes an ``ssd:Connection`` (with an
``ssc:LinearTransformation`` when it has a factor or offset), connectors declare the FMU
variable's type and unit, and ``ssd:DefaultExperiment`` carries the start and stop time with the
step as the OSP ``FixedStepAlgorithm`` annotation libcosim reads; the scenario's algorithm,
``[output]`` and ``[metrics]`` go into ``resources/cosim-scenario.toml`` (``cosim.ssp.sidecar``).  The SSD and SSVs are checked
against the SSP 1.0 schema before the archive is written.  It returns an ``ExportSummary`` naming
what an SSP cannot hold and was left out: Python components (controllers, sources), the
connections that touch them, and events.
"""
from __future__ import annotations

import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from cosim.core.scratch import scratch_tree
from cosim.core.units import variable_unit
from cosim.export.controller_fmu import export_component
from cosim.scenario.scenario_file import ScenarioError, load_scenario, parse_connection
from cosim.ssp.reader import NS, SSD_NAME
from cosim.ssp.schema import validate
from cosim.ssp.sidecar import NAME as SIDECAR
from cosim.ssp.sidecar import sidecar_text

OSP_NS = "http://opensimulationplatform.com/SSP/OSPAnnotations"


@dataclass
class ExportSummary:
    path: Path
    components: list[str]
    connections: int
    left_out: list[str] = field(default_factory=list)


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _fmu_path(spec: dict) -> Path:
    if "fmu" in spec:
        return Path(spec["fmu"])
    from cosim.scenario.build_system import plant_fmu  # lazy: pulls fmpy

    return plant_fmu(spec)


def _typed(parent, prefix: str, var, value=None):
    """The ssc:/ssv: typed child (Real, Integer, Boolean, String) of a connector or parameter."""
    from lxml import etree

    kind = {"Float64": "Real", "Float32": "Real", "Enumeration": "Integer"}.get(var.type, var.type)
    if kind not in ("Real", "Integer", "Boolean", "String"):
        kind = "Real"
    attrib = {}
    if value is not None:
        attrib["value"] = str(value).lower() if isinstance(value, bool) else repr(value) \
            if isinstance(value, float) else str(value)
    unit = variable_unit(var) if kind == "Real" else None
    if unit:
        attrib["unit"] = unit
    return etree.SubElement(parent, _q(prefix, kind), attrib)


def _parameter_set(name: str, values: dict, variables: dict):
    from lxml import etree

    root = etree.Element(_q("ssv", "ParameterSet"), {"version": "1.0", "name": name},
                         nsmap={"ssv": NS["ssv"], "ssc": NS["ssc"]})
    params = etree.SubElement(root, _q("ssv", "Parameters"))
    for key, value in values.items():
        p = etree.SubElement(params, _q("ssv", "Parameter"), {"name": key})
        _typed(p, "ssv", variables[key], value)
    return root


def _ssd(sc: dict, fmus: dict, mds: dict, conns: list) -> "etree._Element":  # noqa: F821 (lxml, imported inside)
    from lxml import etree

    root = etree.Element(_q("ssd", "SystemStructureDescription"),
                         {"version": "1.0", "name": sc["name"], "generationTool": "cosim export-ssp"},
                         nsmap={"ssd": NS["ssd"], "ssc": NS["ssc"], "ssv": NS["ssv"], "osp": OSP_NS})
    system = etree.SubElement(root, _q("ssd", "System"), {"name": sc["name"]})
    if sc.get("description"):
        system.set("description", sc["description"])
    elements = etree.SubElement(system, _q("ssd", "Elements"))
    used = {name: set() for name in fmus}
    for c in conns:
        used[c.src].add(c.src_var)
        used[c.dst].add(c.dst_var)
    for name in fmus:
        comp = etree.SubElement(elements, _q("ssd", "Component"),
                                {"name": name, "type": "application/x-fmu-sharedlibrary",
                                 "source": f"resources/{name}.fmu"})
        variables = {v.name: v for v in mds[name].modelVariables}
        params = sc["components"][name]["parameters"]
        names = sorted(used[name] | set(params), key=list(variables).index)
        if names:
            connectors = etree.SubElement(comp, _q("ssd", "Connectors"))
            for var in names:
                v = variables[var]
                kind = v.causality if v.causality in ("input", "output", "parameter") else "parameter"
                conn = etree.SubElement(connectors, _q("ssd", "Connector"), {"name": var, "kind": kind})
                _typed(conn, "ssc", v)
        if params:
            bindings = etree.SubElement(comp, _q("ssd", "ParameterBindings"))
            etree.SubElement(bindings, _q("ssd", "ParameterBinding"),
                             {"source": f"parameters/{name}.ssv"})
        step = sc["components"][name]["step"]
        if step != sc["simulation"]["step"]:  # multi-rate: libcosim's step size hint
            ann = etree.SubElement(etree.SubElement(comp, _q("ssd", "Annotations")),
                                   _q("ssc", "Annotation"), {"type": "com.opensimulationplatform"})
            etree.SubElement(ann, f"{{{OSP_NS}}}StepSizeHint", {"value": repr(step)})
    if conns:
        connections = etree.SubElement(system, _q("ssd", "Connections"))
        for c in conns:
            e = etree.SubElement(connections, _q("ssd", "Connection"),
                                 {"startElement": c.src, "startConnector": c.src_var,
                                  "endElement": c.dst, "endConnector": c.dst_var})
            if c.factor != 1.0 or c.offset != 0.0:
                etree.SubElement(e, _q("ssc", "LinearTransformation"),
                                 {"factor": repr(c.factor), "offset": repr(c.offset)})
    sim = sc["simulation"]
    de = etree.SubElement(root, _q("ssd", "DefaultExperiment"),
                          {"startTime": repr(sim["start_time"]), "stopTime": repr(sim["stop_time"])})
    ann = etree.SubElement(etree.SubElement(de, _q("ssd", "Annotations")), _q("ssc", "Annotation"),
                           {"type": "com.opensimulationplatform"})
    alg = etree.SubElement(ann, f"{{{OSP_NS}}}Algorithm")
    etree.SubElement(alg, f"{{{OSP_NS}}}FixedStepAlgorithm", {"baseStepSize": repr(sim["step"])})
    return root


def write_ssp(scenario: str | Path, out: str | Path, overrides: list[str] = (),
              controllers: bool = False) -> ExportSummary:
    """Export the FMU components of a scenario file (or SSP) and their connections to ``out``;
    with ``controllers`` its controllers and sources too, each packaged by ``cosim export-fmu``
    (so that the whole closed loop runs in another SSP tool)."""
    with scratch_tree("export-ssp") as tmp:
        return _write(scenario, Path(out), list(overrides), tmp if controllers else None)


def _write(scenario, out: Path, overrides: list[str], export_dir: Path | None) -> ExportSummary:
    from lxml import etree

    from cosim.fmi import read_description  # lazy: pulls fmpy

    if out.suffix.lower() != ".ssp":
        raise ScenarioError(f"--out must name a .ssp file, got '{out}'")
    sc = load_scenario(scenario, list(overrides))
    if "procedure" in sc:
        raise ScenarioError("a scenario with a [procedure] drives the master itself; it has no "
                            "single system to export")
    fmus = {n: _fmu_path(s) for n, s in sc["components"].items() if "fmu" in s or "plant" in s}
    if export_dir is not None:
        for name, spec in sc["components"].items():
            if name not in fmus:
                fmus[name] = export_component(scenario, name, export_dir / f"{name}.fmu", overrides,
                                              unique=True)
                spec["parameters"] = {}  # baked into the FMU
    if not fmus:
        raise ScenarioError("the scenario has no FMU components to export")
    left_out = [f"component {n} ({k})" for n, s in sc["components"].items() if n not in fmus
                for k in ("controller", "source") if k in s]
    conns = []
    for text in sc["connections"]:
        c = parse_connection(text)
        if c.src in fmus and c.dst in fmus:
            conns.append(c)
        else:
            left_out.append(f"connection {c}")
    if sc["events"]:
        left_out.append(f"{len(sc['events'])} event(s)")
    mds = {n: read_description(p) for n, p in fmus.items()}
    ssd = _ssd(sc, fmus, mds, conns)
    validate(ssd, "ssd", "1.0", SSD_NAME)
    ssvs = {}
    for name in fmus:
        params = sc["components"][name]["parameters"]
        if params:
            variables = {v.name: v for v in mds[name].modelVariables}
            ssvs[name] = _parameter_set(name, params, variables)
            validate(ssvs[name], "ssv", "1.0", f"parameters/{name}.ssv")
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile(dir=out.parent, suffix=".ssp.part", delete=False) as tmp:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr(SSD_NAME, etree.tostring(ssd, pretty_print=True, xml_declaration=True,
                                                encoding="UTF-8"))
            for name, root in ssvs.items():
                z.writestr(f"parameters/{name}.ssv", etree.tostring(
                    root, pretty_print=True, xml_declaration=True, encoding="UTF-8"))
            for name, path in fmus.items():
                z.write(path, f"resources/{name}.fmu")
            z.writestr(SIDECAR, sidecar_text(sc, list(fmus)))  # the run settings (cosim.ssp.sidecar)
    Path(tmp.name).replace(out)
    return ExportSummary(out, list(fmus), len(conns), left_out)
