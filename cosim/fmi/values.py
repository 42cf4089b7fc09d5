"""Values of FMU variables: which fmpy getter/setter a type uses, checks and conversions.

FMI 2 types: Real, Integer, Enumeration, Boolean, String.  FMI 3 types: Float32, Float64, Int8,
UInt8, Int16, UInt16, Int32, UInt32, Int64, UInt64, Boolean, String, Binary, Enumeration (read
and written as Int64, as FMI 3 requires).  In Python a float type is a ``float``, an integer type
an ``int`` (exact to 64 bits), Boolean a ``bool``, String a ``str`` and Binary ``bytes``.
``VariableIO`` reads or writes a fixed list of variables with one fmpy call per type.
"""
from __future__ import annotations

import sys
from ctypes import CFUNCTYPE, c_double, c_int, c_size_t, c_uint32, c_void_p, cast
from typing import Any

from fmpy.fmi1 import FMICallException

from cosim.core.system import tuple_getter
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


#: the largest integers a float type holds exactly (its mantissa)
_EXACT_INT = {"Float32": 2**24, "Float64": 2**53, "Real": 2**53}


def coerce(vtype: str, value: Any) -> Any:
    """``value`` (a TOML value, a connected output, or what an fmpy getter returned) as the Python
    kind of ``vtype``: what fmpy's setter takes and what a component publishes.  Numbers convert
    between int, float and bool only where no information is lost (ValueError otherwise).
    Binary from a string is read as hex text; a String from bytes is decoded as UTF-8."""
    k = kind(vtype)
    if k == "float":
        if isinstance(value, int) and not isinstance(value, bool) and abs(value) > _EXACT_INT[vtype]:
            raise ValueError(f"{value} is not exactly representable as {vtype}")
        return float(value)
    if k == "int":
        if isinstance(value, float):
            if not value.is_integer():
                raise ValueError(f"{value!r} is not an integer")
        v = int(value)
        lo, hi = INT_RANGES[vtype]
        if not lo <= v <= hi:
            raise ValueError(f"{v} is outside the range [{lo}, {hi}] of {vtype}")
        return v
    if k == "bool":
        if isinstance(value, (int, float)) and not isinstance(value, bool) and value not in (0, 1):
            raise ValueError(f"{value!r} is not a Boolean (0 or 1)")
        return bool(value)
    if k == "bytes":
        return bytes.fromhex(value) if isinstance(value, str) else bytes(value)
    return value.decode("utf-8", "replace") if isinstance(value, bytes) else str(value)


def start_value(v) -> Any:
    """A variable's start value from its model description as its Python kind (the kind's zero
    when it has none); a list of them for an array with a list of start values."""
    if v.type not in SUPPORTED_TYPES:
        return 0.0
    k, start = kind(v.type), v.start
    if start is None:
        return {"float": 0.0, "int": 0, "bool": False, "str": "", "bytes": b""}[k]
    if k == "bool":
        return str(start).strip().lower() in ("true", "1")
    if k in ("float", "int") and isinstance(start, str) and len(start.split()) > 1:
        return [coerce(v.type, float(x) if k == "float" else int(x)) for x in start.split()]
    if k == "int":
        return int(start)
    return coerce(v.type, float(start) if k == "float" else start)


def connection_problem(src, src_var: str, dst, dst_var: str) -> str | None:
    """Why ``src.src_var -> dst.dst_var`` cannot carry values (None if it can).  Numbers
    (float, integer, Boolean) connect to each other: each value is converted where that is
    lossless (checked at run time); String and Binary connect only to their own kind."""
    ks = getattr(src, "variable_kind", lambda _: "float")(src_var)
    kd = getattr(dst, "variable_kind", lambda _: "float")(dst_var)
    numeric = {"float", "int", "bool"}
    if ks == kd or (ks in numeric and kd in numeric):
        return None
    names = {"float": "a number", "int": "an integer", "bool": "a Boolean", "str": "a String",
             "bytes": "a Binary"}
    return f"cannot connect {names[ks]} output to {names[kd]} input"


class VariableIO:
    """Reads and writes a fixed list of variables (scalars or FMI 3 arrays) with one FMI call
    per accessor.

    entries: (fmpy variable, its element names) pairs -- ``[name]`` for a scalar, ``name[1]``
    ... for an array (``cosim.fmi.arrays``); fmi3: whether the FMU is FMI 3.

    ``bind(fmu)`` (after instantiation) prepares the direct path for the float variables: their
    value references and a value buffer as ctypes arrays made once, and the FMU's own
    ``fmi2GetReal``/``fmi3GetFloat64`` (and setters) called with them (``raw_function``), the
    status checked as fmpy checks it (``FMICallException`` above warning).  Other types, and an
    fmpy instance with an FMI call logger, go through fmpy's ``get<Type>``/``set<Type>``."""

    def __init__(self, entries, fmi3: bool):
        self.fmi3 = fmi3
        self.groups: dict[str, tuple[list[int], list[tuple[str, list[str]]]]] = {}
        for v, names in entries:
            vrs, items = self.groups.setdefault(accessor(v.type, fmi3), ([], []))
            vrs.append(v.valueReference)
            items.append((v.type, list(names)))
        #: the direct float path once bound: (names, getter of their values, function, handle,
        #: value references, their number, value buffer, function name)
        self._direct: tuple | None = None
        #: the float values last written through the direct path (None: write them all again)
        self._last: tuple | None = None

    def bind(self, fmu, setter: bool = False) -> None:
        """Prepare the direct path of the float group for the instantiated fmpy ``fmu``
        (``setter``: for writing, else for reading); nothing when it does not apply."""
        self._direct, self._last = None, None
        acc = "Float64" if self.fmi3 else "Real"
        if acc not in self.groups or getattr(fmu, "fmiCallLogger", None) is not None:
            return
        vrs, items = self.groups[acc]
        if any(len(names) != 1 for _, names in items):  # FMI 3 arrays: fmpy's path
            return
        prefix = "fmi3" if self.fmi3 else "fmi2"
        # interned: the same object as fmpy's attribute name, so that CPython 3.11's type
        # attribute cache does not keep a fresh string per run
        fname = sys.intern(f"{prefix}{'Set' if setter else 'Get'}{acc}")
        function = raw_function(fmu, fname)
        if function is None:
            return
        names = tuple(names[0] for _, names in items)
        n = len(vrs)
        self._direct = (names, tuple_getter(names), function, c_void_p(fmu.component),
                        (c_uint32 * n)(*vrs), c_size_t(n), (c_double * n)(), fname)

    def forget(self) -> None:
        """The FMU's inputs may differ from what was last written (a state restored, a value
        set by another path): the next ``write_changed`` writes everything."""
        self._last = None

    def read(self, fmu) -> dict[str, Any]:
        """{element name: value} read from the FMU."""
        out: dict[str, Any] = {}
        self.read_into(fmu, out)
        return out

    def read_into(self, fmu, out: dict) -> None:
        """Read every variable of the list into ``out`` (element name -> value)."""
        direct = self._direct
        if direct is not None:
            names, _, function, handle, vrs, n, buf, fname = direct
            status = function(handle, vrs, n, buf, n) if self.fmi3 else function(handle, vrs, n, buf)
            if status > _WARNING:
                raise FMICallException(function=fname, status=status)
            out.update(zip(names, buf))
            if len(self.groups) == 1:
                return
        for acc, (vrs, items) in self.groups.items():
            if direct is not None and acc in ("Real", "Float64"):
                continue
            n = sum(len(names) for _, names in items)
            getter = getattr(fmu, sys.intern(f"get{acc}"))
            values = iter(getter(vrs) if n == len(vrs) else getter(vrs, nValues=n))
            for t, names in items:
                for name in names:
                    out[name] = coerce(t, next(values))

    def write_changed(self, fmu, values: dict[str, Any]) -> None:
        """``write``, except that float values equal to those last written are not written
        again (an FMU keeps its inputs between steps)."""
        direct = self._direct
        if direct is None:
            return self.write(fmu, values)
        names, getter, function, handle, vrs, n, buf, fname = direct
        if len(self.groups) > 1:
            self.write(fmu, values, skip=("Real", "Float64"))
        new = getter(values)
        if new != self._last:
            for x in new:
                if type(x) is not float:  # ints, Booleans, numpy scalars: checked conversion
                    return self.write(fmu, values)
            buf[:] = new
            status = function(handle, vrs, n, buf, n) if self.fmi3 else function(handle, vrs, n, buf)
            if status > _WARNING:
                raise FMICallException(function=fname, status=status)
            self._last = new

    def write(self, fmu, values: dict[str, Any], skip: tuple[str, ...] = ()) -> None:
        """Set every variable of the list from ``values`` (element name -> value); ValueError
        naming the variable when a value does not convert losslessly to its type.  ``skip``:
        accessors left out."""
        if not skip:
            self._last = None
        for acc, (vrs, items) in self.groups.items():
            if acc in skip:
                continue
            converted = []
            for t, names in items:
                for n in names:
                    try:
                        converted.append(coerce(t, values[n]))
                    except (ValueError, TypeError) as exc:
                        raise ValueError(f"'{n}' ({t}) cannot take {values[n]!r}: {exc}") from None
            getattr(fmu, sys.intern(f"set{acc}"))(vrs, converted)  # interned: see ``bind``


_WARNING = 1  # fmi2Warning / fmi3Warning: statuses above it are failures (as fmpy raises)


def raw_function(fmu, name: str):
    """The FMU's C function ``name`` as a ctypes function returning the status (an int) that
    converts no arguments (the caller passes ctypes objects: ``c_void_p`` instance, ``c_double``
    times, ``c_size_t`` counts, arrays): about half the cost of a call through argtypes.  None
    when fmpy logs FMI calls (``fmiCallLogger``: its wrappers must see every call) or the
    instance has no loaded library."""
    if getattr(fmu, "fmiCallLogger", None) is not None:
        return None
    function = getattr(getattr(fmu, "dll", None), name, None)
    if function is None:
        return None
    return cast(function, CFUNCTYPE(c_int))
