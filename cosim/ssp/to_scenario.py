"""An SSP system as a scenario dict (the form ``cosim.scenario.scenario_file.scenario_from_dict`` takes).

Promise: ``ssp_scenario(path)`` returns ``(data, base_dir)``: one ``fmu`` component per SSP
component (its name made an identifier), its parameters from every parameter binding (component
bindings in document order, later ones winning, then the system's bindings, whose names are
``component.variable``), mapped through the bindings' parameter mappings and converted to the
unit of the target variable; one connection per SSP connection, written ``"a.y -> b.u"`` or, when
a unit conversion or a linear transformation applies, as a table ``{from, to, factor, offset}``
with ``value_to = factor * value_from + offset``; ``[simulation]`` from the default experiment
(algorithm ``jacobi``, which is what libcosim's fixed-step algorithm does), unless the archive
carries the scenario it was exported from (``cosim.ssp.sidecar``): then its algorithm and other
``[simulation]`` settings, ``[output]``, ``[metrics]`` and seed.

``include_system(data, base_dir)`` merges the SSP named by a scenario's ``system`` key into it: the
scenario adds components (controllers, sources) and connections, may set parameters of an SSP
component in a table without a kind (``[components.plant.parameters]``), and its
``[simulation]`` keys win over the SSP's default experiment.
"""
from __future__ import annotations

import logging
import re
from pathlib import Path

from cosim.core.units import BaseUnit, UnitError, conversion, fmu_units, variable_unit
from cosim.ssp.reader import Binding, ComponentDescription, SystemDescription, read_ssp
from cosim.ssp.schema import SSPError
from cosim.ssp.sidecar import merge

log = logging.getLogger(__name__)


def identifier(name: str) -> str:
    """An SSP element name as a component name (letters, digits, _)."""
    ident = re.sub(r"\W", "_", name)
    return ident if ident and not ident[0].isdigit() else f"c_{ident}"


class _Element:
    """One component with what the conversion needs: its FMU variables, units, connectors."""

    def __init__(self, comp: ComponentDescription, ssd_units: dict[str, BaseUnit]):
        from cosim.fmi import read_description  # lazy: pulls fmpy, numpy

        self.comp = comp
        self.name = identifier(comp.name)
        md = read_description(comp.fmu)
        self.variables = {v.name: v for v in md.modelVariables}
        self.units = {**fmu_units(md), **ssd_units}

    def unit_of(self, var: str) -> str | None:
        c = self.comp.connectors.get(var)
        if c is not None and c.unit:
            return c.unit
        v = self.variables.get(var)
        return variable_unit(v) if v is not None else None

    def base(self, unit: str, where: str) -> BaseUnit:
        if unit not in self.units:
            raise UnitError(f"{where}: unit '{unit}' has no definition (add it to ssd:Units)")
        return self.units[unit]


def _convert(value: float, src_unit, dst_unit, elem: _Element, where: str) -> float:
    if not src_unit or not dst_unit or src_unit == dst_unit:
        return value
    a, b = conversion(src_unit, elem.base(src_unit, where), dst_unit, elem.base(dst_unit, where), where)
    return a * value + b


def _apply_binding(binding: Binding, elem: _Element, params: dict, prefix: str = "") -> None:
    """Put the values of one binding into ``params`` (variable -> value) of ``elem``: targets are
    the mapped names, else the parameter names; only those starting with ``prefix`` (the element
    name and a dot, for a system-level binding) apply, with the prefix removed."""
    mapped = {m.source: m for m in binding.mapping}
    for p in binding.parameters:
        m = mapped.get(p.name)
        target = m.target if m is not None else p.name
        if not target.startswith(prefix):
            continue
        target = target[len(prefix):]
        where = f"{binding.where}: parameter '{p.name}'"
        if target not in elem.variables:
            log.warning("%s: %s has no variable '%s'; ignored (SSP rule)", where, elem.name, target)
            continue
        value = p.value
        if p.type == "Real":
            if m is None or not m.suppress_unit_conversion:
                value = _convert(value, p.unit, elem.unit_of(target), elem, where)
            if m is not None:
                value = m.factor * value + m.offset
        params[target] = value


def _parameters(desc: SystemDescription, elems: dict[str, _Element]) -> dict[str, dict]:
    """Component bindings first (document order, later ones win), then the system's."""
    out = {name: {} for name in elems}
    for name, e in elems.items():
        for b in e.comp.bindings:
            _apply_binding(b, e, out[name])
    for b in desc.bindings:
        for name, e in elems.items():
            _apply_binding(b, e, out[name], prefix=name + ".")
    return out


def _connection(conn, elems: dict[str, _Element]) -> str | dict:
    where = f"connection '{conn}'"
    for el in (conn.start_element, conn.end_element):
        if el not in elems:
            raise SSPError(f"{where}: no component '{el}'")
    src, dst = elems[conn.start_element], elems[conn.end_element]
    for e, var in ((src, conn.start_connector), (dst, conn.end_connector)):
        if var not in e.comp.connectors and var not in e.variables:
            raise SSPError(f"{where}: component '{e.comp.name}' has no connector '{var}'")
    a, b = 1.0, 0.0
    su, du = src.unit_of(conn.start_connector), dst.unit_of(conn.end_connector)
    if not conn.suppress_unit_conversion and su and du and su != du:
        a, b = conversion(su, src.base(su, where), du, dst.base(du, where), where)
    factor, offset = conn.factor * a, conn.factor * b + conn.offset
    text_from = f"{src.name}.{conn.start_connector}"
    text_to = f"{dst.name}.{conn.end_connector}"
    if factor == 1.0 and offset == 0.0 and not (su and du and su != du):
        return f"{text_from} -> {text_to}"
    # a table: the conversion is declared (also a suppressed one, factor 1), so the build's
    # unit check (cosim.core.units.connection_units) takes it as given
    return {"from": text_from, "to": text_to, "factor": factor, "offset": offset}


def scenario_data(desc: SystemDescription) -> dict:
    """The scenario dict of a parsed SSP (not yet validated by the scenario loader)."""
    elems = {name: _Element(c, desc.units) for name, c in desc.components.items()}
    idents = [e.name for e in elems.values()]
    if len(set(idents)) != len(idents):
        raise SSPError(f"component names {sorted(desc.components)} collide once made identifiers")
    params = _parameters(desc, elems)
    sim = {"algorithm": "jacobi"}
    for key, value in (("start_time", desc.start_time), ("stop_time", desc.stop_time),
                       ("step", desc.step)):
        if value is not None:
            sim[key] = value
    data = {
        "name": identifier(desc.name or "ssp"),
        "simulation": sim,
        "components": {e.name: {"fmu": str(e.comp.fmu), "parameters": params[n],
                                **({"step": e.comp.step} if e.comp.step else {})}
                       for n, e in elems.items()},
        "connections": [_connection(c, elems) for c in desc.connections],
    }
    if desc.description:
        data["description"] = desc.description
    return data


def ssp_scenario(path: str | Path) -> tuple[dict, Path]:
    """``(data, base_dir)`` for ``cosim run system.ssp``."""
    path = Path(path)
    data = merge(scenario_data(read_ssp(path)), path)  # and the run settings it carries
    if "step" not in data["simulation"]:
        log.debug("%s declares no step (osp:FixedStepAlgorithm); set simulation.step", path.name)
    return data, path.resolve().parent


def include_system(data: dict, base_dir: Path) -> dict:
    """Merge the SSP named by ``data["system"]`` (relative to ``base_dir``) into ``data``."""
    data = dict(data)
    ref = data.pop("system")
    if not isinstance(ref, str):
        raise SSPError(f"'system' must be a path to an SSP, got {ref!r}")
    path = Path(ref) if Path(ref).is_absolute() else base_dir / ref
    ssp = scenario_data(read_ssp(path))
    comps = dict(ssp["components"])
    for name, spec in (data.get("components") or {}).items():
        if name in comps:
            if not isinstance(spec, dict) or set(spec) - {"parameters", "step", "interface", "rtol"}:
                raise SSPError(f"components.{name} is defined in {ref}; a scenario may only set its "
                               "parameters, step, interface or rtol")
            merged = {**comps[name], **{k: v for k, v in spec.items() if k != "parameters"}}
            merged["parameters"] = {**comps[name]["parameters"], **spec.get("parameters", {})}
            comps[name] = merged
        else:
            comps[name] = spec
    data["components"] = comps
    data["connections"] = ssp["connections"] + list(data.get("connections", []))
    sim = data.get("simulation")
    data["simulation"] = {**ssp["simulation"], **(sim if isinstance(sim, dict) else {})}
    data.setdefault("name", ssp["name"])
    return data
