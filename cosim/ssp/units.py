"""Units of SSP connectors and FMU variables: SI base-unit exponents and the affine map to SI.

A unit is described as in SSP ``ssc:Unit/ssc:BaseUnit`` and FMI 2.0 ``<Unit><BaseUnit>``: the
exponents of kg, m, s, A, K, mol, cd, rad and ``value_SI = factor * value + offset``.  Two units
are compatible when their exponents agree; ``conversion(a, b)`` gives the ``(factor, offset)``
with ``value_b = factor * value_a + offset``.
"""
from __future__ import annotations

from dataclasses import dataclass

from cosim.ssp.schema import SSPError

EXPONENTS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


class UnitError(SSPError):
    """Two connected units are incompatible, or a unit is used without a definition."""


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
        values = {k: int(attrib[k]) for k in EXPONENTS if k in attrib}
        for k in ("factor", "offset"):
            if k in attrib:
                values[k] = float(attrib[k])
        return cls(**values)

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


def variable_unit(v) -> str | None:
    """The unit name of an fmpy ScalarVariable (its own or its declared type's)."""
    unit = getattr(v, "unit", None)
    if not unit and getattr(v, "declaredType", None) is not None:
        unit = v.declaredType.unit
    return unit or None
