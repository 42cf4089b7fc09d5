"""Values of FMU variables: which fmpy getter/setter a type uses, checks and conversions.

FMI 2 types: Real, Integer, Enumeration, Boolean, String.  FMI 3 types: Float32, Float64, Int8,
UInt8, Int16, UInt16, Int32, UInt32, Int64, UInt64, Boolean, String, Binary, Enumeration (read
and written as Int64, as FMI 3 requires).  In Python a float type is a ``float``, an integer type
an ``int`` (exact to 64 bits), Boolean a ``bool``, String a ``str`` and Binary ``bytes``.
``VariableIO`` reads or writes a fixed list of variables with one fmpy call per type.
"""
from __future__ import annotations

from typing import Any

from cosim.fmi.description import FMUInputError

FLOAT_TYPES = {"Real", "Float64", "Float32"}
#: integer types -> (min, max) of their range
INT_RANGES = {
    "Integer": (-2**31, 2**31 - 1), "Enumeration": (-2**63, 2**63 - 1),
    "Int8": (-2**7, 2**7 - 1), "UInt8": (0, 2**8 - 1),
    "Int16": (-2**15, 2**15 - 1), "UInt16": (0, 2**16 - 1),
    "Int32": (-2**31, 2**31 - 1), "UInt32": (0, 2**32 - 1),
    "Int64": (-2**63, 2**63 - 1), "UInt64": (0, 2**64 - 1),
}
INT_TYPES = set(INT_RANGES)
OTHER_TYPES = {"Boolean", "String", "Binary"}
SUPPORTED_TYPES = FLOAT_TYPES | INT_TYPES | OTHER_TYPES


def accessor(vtype: str, fmi3: bool) -> str:
    """The suffix of fmpy's get/set method for a variable type ('Float64', 'Real', 'Int64')."""
    if vtype in ("Real", "Float64"):
        return "Float64" if fmi3 else "Real"
    if vtype == "Enumeration":
        return "Int64" if fmi3 else "Integer"
    if vtype == "Integer":
        return "Integer"
    if vtype in SUPPORTED_TYPES:
        return vtype
    raise KeyError(vtype)


def kind(vtype: str) -> str:
    """'float', 'int', 'bool', 'str' or 'bytes': the Python kind of a variable type."""
    if vtype in FLOAT_TYPES:
        return "float"
    if vtype in INT_TYPES:
        return "int"
    return {"Boolean": "bool", "String": "str", "Binary": "bytes"}[vtype]


def check_value(where: str, name: str, vtype: str, value: Any) -> None:
    """FMUInputError unless ``value`` (a TOML value) fits a variable of type ``vtype``."""
    if isinstance(value, (list, tuple)):
        for item in value:
            check_value(where, name, vtype, item)
        return
    k = kind(vtype)
    if k == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise FMUInputError(f"{where}: '{name}' expects a number, got {value!r}")
    elif k == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise FMUInputError(f"{where}: '{name}' expects an integer, got {value!r}")
        lo, hi = INT_RANGES[vtype]
        if not lo <= value <= hi:
            raise FMUInputError(f"{where}: '{name}' ({vtype}) must be in [{lo}, {hi}], got {value}")
    elif k == "bool" and not isinstance(value, bool):
        raise FMUInputError(f"{where}: '{name}' expects true/false, got {value!r}")
    elif k == "str" and not isinstance(value, str):
        raise FMUInputError(f"{where}: '{name}' expects a string, got {value!r}")
    elif k == "bytes" and not isinstance(value, (bytes, str)):
        raise FMUInputError(f"{where}: '{name}' expects hex text or bytes, got {value!r}")


def coerce(vtype: str, value: Any) -> Any:
    """``value`` (a TOML value, or what an fmpy getter returned) as the Python kind of ``vtype``:
    what fmpy's setter for ``vtype`` takes and what a component publishes.  Binary from a string
    is read as hex text; a String from bytes is decoded as UTF-8."""
    k = kind(vtype)
    if k == "float":
        return float(value)
    if k == "int":
        return int(value)
    if k == "bool":
        return bool(value)
    if k == "bytes":
        return bytes.fromhex(value) if isinstance(value, str) else bytes(value)
    return value.decode("utf-8", "replace") if isinstance(value, bytes) else str(value)


class VariableIO:
    """Reads and writes a fixed list of scalar variables: one fmpy call per accessor.

    variables: fmpy ScalarVariable objects; fmi3: whether the FMU is FMI 3."""

    def __init__(self, variables, fmi3: bool):
        self.groups: dict[str, tuple[list[int], list[str], list[str]]] = {}
        for v in variables:
            vrs, names, types = self.groups.setdefault(accessor(v.type, fmi3), ([], [], []))
            vrs.append(v.valueReference)
            names.append(v.name)
            types.append(v.type)

    def read(self, fmu) -> dict[str, Any]:
        """{name: value} read from the FMU."""
        out = {}
        for acc, (vrs, names, types) in self.groups.items():
            raw = getattr(fmu, f"get{acc}")(vrs)
            for n, t, val in zip(names, types, raw):
                out[n] = coerce(t, val)
        return out

    def write(self, fmu, values: dict[str, Any]) -> None:
        """Set every variable of the list from ``values`` (name -> value)."""
        for acc, (vrs, names, types) in self.groups.items():
            getattr(fmu, f"set{acc}")(vrs, [coerce(t, values[n]) for n, t in zip(names, types)])
