"""Read an SSP (a ``.ssp`` archive or a folder holding ``SystemStructure.ssd``) into plain data.

Promise: ``read_ssp(path)`` validates the SSD (and every referenced .ssv / .ssm) against the SSP
schema of its version and returns a ``SystemDescription``: the components (FMU path, connectors
with kind, type and unit, parameter bindings with their values and mappings), the connections
(with their linear transformation and ``suppressUnitConversion``), the system-level parameter
bindings, the unit definitions and the default experiment (start and stop time; the step from the
OSP ``FixedStepAlgorithm`` annotation that libcosim reads).  An archive is extracted once into
``$COSIM_FMU_CACHE/ssp/<name>-<hash>`` (the FMUs must stay on disk while a run uses them).

What is refused with a clear ``SSPError``: nested systems, signal dictionaries, connections to
the system's own connectors, boolean/integer/enumeration mapping transformations, non-FMU
components.
"""
from __future__ import annotations

import hashlib
import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import unquote, urlparse

from cosim.core import limits
from cosim.core.errors import InputError
from cosim.core.scratch import scratch_dir
from cosim.core.units import BaseUnit
from cosim.ssp.schema import SSPError, validate

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "ssm": "http://ssp-standard.org/SSP1/SystemStructureParameterMapping",
}
SSD_NAME = "SystemStructure.ssd"
FMU_TYPES = {None, "application/x-fmu-sharedlibrary"}
VALUE_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration", "Binary")


@dataclass
class Connector:
    name: str
    kind: str
    type: str = "Real"
    unit: str | None = None


@dataclass
class Parameter:
    """One entry of a parameter set: type name, value (Python type of the SSP type), unit."""

    name: str
    type: str
    value: Any
    unit: str | None = None


@dataclass
class MappingEntry:
    """``source`` (a name in the parameter set) -> ``target`` (a variable), target = factor *
    source + offset after unit conversion (unless suppressed)."""

    source: str
    target: str
    factor: float = 1.0
    offset: float = 0.0
    suppress_unit_conversion: bool = False


@dataclass
class Binding:
    """A ParameterBinding: its values (prefix applied), mapping entries and where it came from."""

    parameters: list[Parameter]
    mapping: list[MappingEntry]
    where: str


@dataclass
class ComponentDescription:
    name: str
    fmu: Path
    connectors: dict[str, Connector]
    bindings: list[Binding]
    #: the OSP ``StepSizeHint`` annotation (s): this component's own step, if given
    step: float | None = None


@dataclass
class ConnectionDescription:
    start_element: str
    start_connector: str
    end_element: str
    end_connector: str
    factor: float = 1.0
    offset: float = 0.0
    suppress_unit_conversion: bool = False

    def __str__(self) -> str:
        return (f"{self.start_element}.{self.start_connector} -> "
                f"{self.end_element}.{self.end_connector}")


@dataclass
class SystemDescription:
    name: str
    version: str
    root: Path
    components: dict[str, ComponentDescription]
    connections: list[ConnectionDescription]
    bindings: list[Binding] = field(default_factory=list)
    units: dict[str, BaseUnit] = field(default_factory=dict)
    start_time: float | None = None
    stop_time: float | None = None
    step: float | None = None
    description: str = ""


def is_ssp(path: str | Path) -> bool:
    """True for a ``.ssp`` file, a ``.ssd`` file or a folder holding ``SystemStructure.ssd``."""
    p = Path(path)
    return p.suffix.lower() in (".ssp", ".ssd") or (p.is_dir() and (p / SSD_NAME).is_file())


def unpack(path: Path) -> Path:
    """The folder of an SSP: the folder itself, a .ssd's parent, or an archive's extracted copy."""
    if path.is_dir():
        if not (path / SSD_NAME).is_file():
            raise SSPError(f"{path}: folder without {SSD_NAME}")
        return path
    from cosim.fmi import fmu_cache  # lazy: pulls fmpy, numpy

    try:
        limits.regular_file(path, "SSP", "COSIM_MAX_ARCHIVE_BYTES")
    except InputError as exc:
        raise SSPError(str(exc)) from None
    if path.suffix.lower() == ".ssd":
        return path.parent
    from cosim.fmi.fmu_cache import cache_dir  # lazy: pulls fmpy, numpy

    target = cache_dir() / "ssp" / f"{path.stem}-{_digest(path)}"
    if (target / SSD_NAME).is_file() and fmu_cache.use(target):
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(scratch_dir(path.stem, target.parent))  # owner-tagged: swept if we are killed
    try:
        try:  # limits, sizes and member names checked before and while unpacking
            limits.extract(path, tmp, "SSP")
        except InputError as exc:
            raise SSPError(str(exc).replace("illegal member path", "unsafe member name")) from None
        if not (tmp / SSD_NAME).is_file():
            raise SSPError(f"{path}: the archive has no {SSD_NAME} at its root")
        try:
            os.replace(tmp, target)
        except OSError:  # another process extracted it first
            shutil.rmtree(tmp, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    fmu_cache.use(target)
    fmu_cache.evict()
    return target


def _digest(path: Path) -> str:
    """The first 16 hex digits of the file's SHA-256 (read in blocks, not whole)."""
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()[:16]


def _parse(path: Path, kind: str, version: str | None = None):
    """The root element of an SSP XML file, validated against the schema of its own version
    attribute (``version``: the SSD's, for files without one)."""
    from lxml import etree

    try:  # parsed in memory: within COSIM_MAX_XML_BYTES
        limits.regular_file(path, "SSP file", "COSIM_MAX_XML_BYTES")
    except InputError as exc:
        raise SSPError(str(exc)) from None
    try:
        root = etree.parse(str(path)).getroot()
    except etree.XMLSyntaxError as exc:
        raise SSPError(f"{path.name}: invalid XML: {exc}") from None
    validate(root, kind, root.get("version") or version or "1.0", path.name)
    return root


def _resolve(uri: str, base: Path, where: str) -> Path:
    """A relative URI against folder ``base``, or a file: URI."""
    parsed = urlparse(uri)
    if parsed.scheme == "file":
        return Path(unquote(parsed.path))
    if parsed.scheme and len(parsed.scheme) > 1:
        raise SSPError(f"{where}: only relative or file: URIs are supported, got '{uri}'")
    return (base / unquote(uri)).resolve()


def _value(elem, where: str) -> tuple[str, Any, str | None]:
    """(type, value, unit) of the typed child of an ssv:Parameter."""
    for t in VALUE_TYPES:
        child = elem.find(f"ssv:{t}", NS)
        if child is None:
            continue
        raw = child.get("value")
        if t == "Real":
            return t, float(raw), child.get("unit")
        if t == "Integer":
            return t, int(raw), None
        if t == "Boolean":
            return t, raw.strip().lower() in ("true", "1"), None
        if t == "String":
            return t, raw, None
        raise SSPError(f"{where}: {t} parameters are not supported")
    raise SSPError(f"{where}: parameter without a value")


def _parameter_set(elem, prefix: str, where: str) -> list[Parameter]:
    out = []
    for p in elem.findall("ssv:Parameters/ssv:Parameter", NS):
        name = p.get("name")
        t, v, unit = _value(p, f"{where}: parameter '{name}'")
        out.append(Parameter(prefix + name, t, v, unit))
    return out


def _transformation(elem, where: str) -> tuple[float, float]:
    """factor, offset of an optional ssc:LinearTransformation child; other kinds refused."""
    lin = elem.find("ssc:LinearTransformation", NS)
    if lin is not None:
        return float(lin.get("factor", 1.0)), float(lin.get("offset", 0.0))
    for kind in ("BooleanMappingTransformation", "IntegerMappingTransformation",
                 "EnumerationMappingTransformation"):
        if elem.find(f"ssc:{kind}", NS) is not None:
            raise SSPError(f"{where}: ssc:{kind} is not supported (only LinearTransformation)")
    return 1.0, 0.0


def _mapping(elem, base: Path, version: str, where: str) -> list[MappingEntry]:
    source = elem.get("source")
    if source is not None:
        root = _parse(_resolve(source, base, where), "ssm", version)
    else:
        root = elem.find("ssm:ParameterMapping", NS)
        if root is None:
            return []
    entries = []
    for e in root.findall("ssm:MappingEntry", NS):
        factor, offset = _transformation(e, f"{where}: mapping '{e.get('source')}'")
        entries.append(MappingEntry(e.get("source"), e.get("target"), factor, offset,
                                    e.get("suppressUnitConversion", "false") == "true"))
    return entries


def _bindings(element, base: Path, version: str, where: str) -> list[Binding]:
    out = []
    for i, b in enumerate(element.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS)):
        w = f"{where}: ParameterBinding[{i}]"
        btype = b.get("type", "application/x-ssp-parameter-set")
        if btype != "application/x-ssp-parameter-set":
            raise SSPError(f"{w}: parameter source type '{btype}' is not supported")
        if b.get("sourceBase", "SSD") != "SSD":
            raise SSPError(f"{w}: sourceBase='component' is not supported")
        prefix = b.get("prefix", "")
        source = b.get("source")
        if source is not None:
            ssv = _parse(_resolve(source, base, w), "ssv", version)
            params = _parameter_set(ssv, prefix, f"{w} ({source})")
        else:
            inline = b.find("ssd:ParameterValues/ssv:ParameterSet", NS)
            params = [] if inline is None else _parameter_set(inline, prefix, w)
        mapping = []
        for m in b.findall("ssd:ParameterMapping", NS):
            mapping += _mapping(m, base, version, w)
        out.append(Binding(params, mapping, w))
    return out


def _connectors(element) -> dict[str, Connector]:
    out = {}
    for c in element.findall("ssd:Connectors/ssd:Connector", NS):
        t, unit = "Real", None
        for name in VALUE_TYPES:
            child = c.find(f"ssc:{name}", NS)
            if child is not None:
                t, unit = name, child.get("unit")
                break
        out[c.get("name")] = Connector(c.get("name"), c.get("kind"), t, unit)
    return out


def _component(c, base: Path, version: str) -> ComponentDescription:
    name = c.get("name")
    where = f"component '{name}'"
    if c.get("type") not in FMU_TYPES:
        raise SSPError(f"{where}: type '{c.get('type')}' is not supported (only FMUs)")
    if c.get("implementation", "any") not in ("any", "CoSimulation", "ModelExchange"):
        raise SSPError(f"{where}: implementation '{c.get('implementation')}' is not supported")
    fmu = _resolve(c.get("source"), base, where)
    if not fmu.is_file():
        raise SSPError(f"{where}: FMU not found: {c.get('source')}")
    step = None
    for e in c.iterfind("ssd:Annotations/ssc:Annotation/*", NS):
        if isinstance(e.tag, str) and e.tag.endswith("StepSizeHint") and e.get("value"):
            step = float(e.get("value"))
    return ComponentDescription(name, fmu, _connectors(c), _bindings(c, base, version, where), step)


def _default_experiment(root) -> tuple[float | None, float | None, float | None]:
    de = root.find("ssd:DefaultExperiment", NS)
    if de is None:
        return None, None, None
    start = float(de.get("startTime")) if de.get("startTime") is not None else None
    stop = float(de.get("stopTime")) if de.get("stopTime") is not None else None
    step = None
    for e in de.iter():  # osp:FixedStepAlgorithm baseStepSize, as libcosim reads it
        if isinstance(e.tag, str) and e.tag.endswith("FixedStepAlgorithm") and e.get("baseStepSize"):
            step = float(e.get("baseStepSize"))
    return start, stop, step


def read_ssp(path: str | Path) -> SystemDescription:
    """Parse and validate an SSP archive, an SSD file or a folder with SystemStructure.ssd; an
    archive that fails is not kept in the cache."""
    path = Path(path)
    folder = unpack(path)
    if folder == path or folder == path.parent:
        return _read_system(path, folder)
    try:
        return _read_system(path, folder)
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise


def _read_system(path: Path, folder: Path) -> SystemDescription:
    ssd_path = path if path.suffix.lower() == ".ssd" else folder / SSD_NAME
    root = _parse(ssd_path, "ssd")
    version = root.get("version", "1.0")
    system = root.find("ssd:System", NS)
    where = f"system '{system.get('name')}'"
    if system.find("ssd:Elements/ssd:System", NS) is not None:
        raise SSPError(f"{where}: nested systems are not supported; flatten the system")
    if system.find("ssd:Elements/ssd:SignalDictionaryReference", NS) is not None:
        raise SSPError(f"{where}: signal dictionaries are not supported")
    comps = {}
    for c in system.findall("ssd:Elements/ssd:Component", NS):
        comp = _component(c, folder, version)
        comps[comp.name] = comp
    conns = []
    for c in system.findall("ssd:Connections/ssd:Connection", NS):
        conn = ConnectionDescription(c.get("startElement"), c.get("startConnector"),
                                     c.get("endElement"), c.get("endConnector"),
                                     suppress_unit_conversion=c.get("suppressUnitConversion") == "true")
        if conn.start_element is None or conn.end_element is None:
            raise SSPError(f"connection to the system connector '{conn.start_connector if conn.start_element is None else conn.end_connector}': "
                           "connections to the system's own connectors are not supported")
        conn.factor, conn.offset = _transformation(c, f"connection '{conn}'")
        conns.append(conn)
    units = {u.get("name"): BaseUnit.from_attributes(u.find("ssc:BaseUnit", NS).attrib)
             for u in root.findall("ssd:Units/ssc:Unit", NS)}
    start, stop, step = _default_experiment(root)
    return SystemDescription(
        name=root.get("name"), version=version, root=folder, components=comps, connections=conns,
        bindings=_bindings(system, folder, version, where), units=units,
        start_time=start, stop_time=stop, step=step, description=system.get("description") or "")
