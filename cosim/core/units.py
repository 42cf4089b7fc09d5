"""Units of FMU variables, SSP connectors and Python components: SI base-unit exponents, the
affine map to SI, the catalogue of well-known unit names and the connection check.

A unit is described as in SSP ``ssc:Unit/ssc:BaseUnit`` and FMI 2.0 ``<Unit><BaseUnit>``: the
exponents of kg, m, s, A, K, mol, cd, rad and ``value_SI = factor * value + offset``.  Two units
are compatible when their exponents agree; ``conversion(a, b)`` gives the ``(factor, offset)``
with ``value_b = factor * value_a + offset``.

``CATALOGUE`` names the units the bundled FMUs and controllers declare (FMI/Modelica spelling:
``N.m``, ``m/s2``; ``1`` for a dimensionless quantity) and their display units (``deg``, ``rpm``,
``kW``); it also resolves a unit name that an FMU uses without defining it.  A unit that is
neither defined nor catalogued is *unknown*: connections to it are not checked.  ``rate(unit)``
names the unit of a time derivative (``rad`` -> ``rad/s``), ``rates(units)`` the derivatives' units
of a model's states.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from cosim.core.errors import ScenarioError, UnitError  # noqa: F401 (UnitError: raised here, re-exported)

EXPONENTS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


@dataclass(frozen=True)
class BaseUnit:
    """SI exponents and the affine map ``value_SI = factor * value + offset``."""

    kg: int = 0
    m: int = 0
    s: int = 0
    A: int = 0
    K: int = 0
    mol: int = 0
    cd: int = 0
    rad: int = 0
    factor: float = 1.0
    offset: float = 0.0

    @classmethod
    def from_attributes(cls, attrib) -> "BaseUnit":
        """From the attributes of an ``ssc:BaseUnit`` element (strings)."""
        exponents = {k: int(attrib[k]) for k in EXPONENTS if k in attrib}
        return cls(**exponents, factor=float(attrib.get("factor", 1.0)),
                   offset=float(attrib.get("offset", 0.0)))

    @classmethod
    def from_fmi(cls, base) -> "BaseUnit":
        """From fmpy's ``BaseUnit`` of an FMU's unit definition."""
        return cls(**{k: int(getattr(base, k, 0) or 0) for k in EXPONENTS},
                   factor=float(getattr(base, "factor", 1.0) or 1.0),
                   offset=float(getattr(base, "offset", 0.0) or 0.0))

    def dimension(self) -> tuple[int, ...]:
        return tuple(getattr(self, k) for k in EXPONENTS)

    def describe(self) -> str:
        parts = [f"{k}^{e}" if e != 1 else k for k, e in zip(EXPONENTS, self.dimension()) if e]
        return "*".join(parts) or "1"

    def attributes(self) -> dict[str, str]:
        """The non-default fields as XML attributes (``ssc:BaseUnit`` / FMI ``<BaseUnit>``)."""
        out = {k: str(e) for k, e in zip(EXPONENTS, self.dimension()) if e}
        if self.factor != 1.0:
            out["factor"] = repr(self.factor)
        if self.offset != 0.0:
            out["offset"] = repr(self.offset)
        return out


_RPM = 2 * math.pi / 60
_DEG = math.pi / 180
#: well-known unit names (FMI/Modelica spelling) -> BaseUnit
CATALOGUE: dict[str, BaseUnit] = {
    "1": BaseUnit(), "1/s": BaseUnit(s=-1), "s": BaseUnit(s=1), "ms": BaseUnit(s=1, factor=1e-3),
    "m": BaseUnit(m=1), "m2": BaseUnit(m=2), "m/s": BaseUnit(m=1, s=-1),
    "m/s2": BaseUnit(m=1, s=-2), "km/h": BaseUnit(m=1, s=-1, factor=1 / 3.6),
    "rad": BaseUnit(rad=1), "deg": BaseUnit(rad=1, factor=_DEG),
    "rad/s": BaseUnit(rad=1, s=-1), "deg/s": BaseUnit(rad=1, s=-1, factor=_DEG),
    "rpm": BaseUnit(rad=1, s=-1, factor=_RPM), "rad/s2": BaseUnit(rad=1, s=-2),
    "kg": BaseUnit(kg=1), "kg.m2": BaseUnit(kg=1, m=2), "kg/m3": BaseUnit(kg=1, m=-3),
    "N": BaseUnit(kg=1, m=1, s=-2), "kN": BaseUnit(kg=1, m=1, s=-2, factor=1e3),
    "N.m": BaseUnit(kg=1, m=2, s=-2), "kN.m": BaseUnit(kg=1, m=2, s=-2, factor=1e3),
    "N.m/s": BaseUnit(kg=1, m=2, s=-3),
    "N/m": BaseUnit(kg=1, s=-2), "N.s/m": BaseUnit(kg=1, s=-1),
    "N.m/rad": BaseUnit(kg=1, m=2, s=-2, rad=-1), "N.m.s/rad": BaseUnit(kg=1, m=2, s=-1, rad=-1),
    "W": BaseUnit(kg=1, m=2, s=-3), "kW": BaseUnit(kg=1, m=2, s=-3, factor=1e3),
    "MW": BaseUnit(kg=1, m=2, s=-3, factor=1e6), "W/s": BaseUnit(kg=1, m=2, s=-4),
}
#: SI unit -> the display units an FMU offers for it (FMI ``<DisplayUnit>``)
DISPLAY_UNITS: dict[str, tuple[str, ...]] = {
    "rad": ("deg",), "rad/s": ("rpm", "deg/s"), "m/s": ("km/h",), "W": ("kW", "MW"),
    "N": ("kN",), "N.m": ("kN.m",), "s": ("ms",),
}


#: unit -> unit of its time derivative (the units of a model's state derivatives, declared once)
RATES: dict[str, str] = {"m": "m/s", "m/s": "m/s2", "rad": "rad/s", "rad/s": "rad/s2",
                         "W": "W/s", "N.m": "N.m/s", "N": "N/s", "1": "1/s"}


def rate(unit: str) -> str:
    """The unit of the time derivative of a quantity in ``unit`` ('' if not listed)."""
    return RATES.get(unit, "")


def rates(units: Mapping[str, str], prefix: str = "der_") -> dict[str, str]:
    """``{prefix + name: rate(unit)}`` for every listed variable with a known rate."""
    return {prefix + name: rate(u) for name, u in units.items() if rate(u)}


def conversion(src_name: str, src: BaseUnit, dst_name: str, dst: BaseUnit,
               where: str = "connection") -> tuple[float, float]:
    """``(factor, offset)`` converting a value in ``src`` to ``dst``; UnitError if the
    dimensions differ (e.g. rad -> m)."""
    if src.dimension() != dst.dimension():
        raise UnitError(
            f"{where}: unit '{src_name}' ({src.describe()}) cannot be converted to "
            f"'{dst_name}' ({dst.describe()})")
    factor = src.factor / dst.factor
    offset = (src.offset - dst.offset) / dst.factor
    return factor, offset


def fmu_units(md) -> dict[str, BaseUnit]:
    """Unit definitions of an FMU (fmpy ModelDescription): name -> BaseUnit (those with a
    BaseUnit element)."""
    out = {}
    for u in getattr(md, "unitDefinitions", []) or []:
        if getattr(u, "baseUnit", None) is not None:
            out[u.name] = BaseUnit.from_fmi(u.baseUnit)
    return out


def variable_unit(v) -> str:
    """The unit name of an fmpy ScalarVariable, its own or its declared type's ('' if none)."""
    unit = getattr(v, "unit", None)
    if not unit and getattr(v, "declaredType", None) is not None:
        unit = v.declaredType.unit
    return unit or ""


def component_units(comp) -> tuple[dict[str, str], dict[str, BaseUnit]]:
    """``(variable -> unit name, unit name -> BaseUnit)`` of a component: an FMU's declared
    units and definitions (``comp.md``), or a Python component's ``units`` (instance) /
    ``UNITS`` (class) mapping, resolved in the catalogue."""
    md = getattr(comp, "md", None)
    if md is not None:
        names = {v.name: variable_unit(v) for v in md.modelVariables}
        return {k: u for k, u in names.items() if u}, {**CATALOGUE, **fmu_units(md)}
    declared = getattr(comp, "units", None) or getattr(type(comp), "UNITS", None) or {}
    return dict(declared), dict(CATALOGUE)


def element_unit(units: Mapping[str, str], var: str) -> str:
    """The unit of ``var``, or of its array (``q[2]`` -> ``q``); '' when none."""
    if var in units:
        return units[var]
    return units.get(var.split("[", 1)[0], "")


def connection_units(src, src_var: str, dst, dst_var: str, where: str) -> tuple[str, str]:
    """The units on both ends of ``src.src_var -> dst.dst_var``; UnitError when both are known
    and differ: in dimension (rad -> m), or in scale (rad -> deg: the message gives the factor
    and offset to declare, ``{from, to, factor, offset}``).  An empty or unknown unit on either
    end is accepted (many FMUs declare none)."""
    su_map, s_defs = component_units(src)
    du_map, d_defs = component_units(dst)
    su, du = element_unit(su_map, src_var), element_unit(du_map, dst_var)
    if not su or not du or su == du or su not in s_defs or du not in d_defs:
        return su, du
    factor, offset = conversion(su, s_defs[su], du, d_defs[du], where)
    if factor == 1.0 and offset == 0.0:
        return su, du
    raise UnitError(
        f"{where}: unit '{su}' -> '{du}' needs a conversion; declare it as a table "
        f"{{from = \"{src.name}.{src_var}\", to = \"{dst.name}.{dst_var}\", factor = {factor!r}"
        f"{f', offset = {offset!r}' if offset else ''}}}")


def column_units(components: Mapping[str, Any], columns) -> dict[str, str]:
    """``{"plant.theta1": "rad", ...}`` for the recorded columns whose unit is declared."""
    out = {}
    for col in columns:
        comp, _, var = col.partition(".")
        if comp in components and var:
            unit = element_unit(component_units(components[comp])[0], var)
            if unit:
                out[col] = unit
    return out


def label(name: str, unit: str = "") -> str:
    """An axis label: the name and its unit in brackets (``theta1 [rad]``; ``1`` is shown as
    ``[-]``), the bare name when the unit is unknown."""
    if not unit:
        return name
    return f"{name} [{'-' if unit == '1' else unit}]"
