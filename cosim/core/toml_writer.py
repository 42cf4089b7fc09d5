"""Write the subset of TOML that scenarios use (tables, arrays, strings, numbers, booleans).

The standard library reads TOML (tomllib) but does not write it; scenarios are small, so a
writer of plain tables and inline values is all a results directory needs."""
from __future__ import annotations

import json
import math
from typing import Any


def dumps(data: dict) -> str:
    lines: list[str] = []
    _table(data, [], lines)
    return "\n".join(lines).lstrip("\n") + "\n"


def _key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() else json.dumps(k)


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _table(d: dict, path: list[str], lines: list[str]) -> None:
    scalars = {k: v for k, v in d.items() if not isinstance(v, dict) and not _is_table_array(v)}
    tables = {k: v for k, v in d.items() if isinstance(v, dict)}
    arrays = {k: v for k, v in d.items() if _is_table_array(v)}
    if path and (scalars or not tables):
        lines.append("")
        lines.append("[" + ".".join(_key(p) for p in path) + "]")
    for k, v in scalars.items():
        lines.append(f"{_key(k)} = {_value(v)}")
    for k, v in tables.items():
        # small leaf tables (parameters, settings) stay inline for readability
        if all(not isinstance(x, dict) for x in v.values()) and path and len(v) <= 12 and k in ("parameters", "set", "settings"):
            lines.append(f"{_key(k)} = {_value(v)}")
        else:
            _table(v, path + [k], lines)
    for k, v in arrays.items():
        for item in v:
            lines.append("")
            lines.append("[[" + ".".join(_key(p) for p in path + [k]) + "]]")
            for kk, vv in item.items():
                lines.append(f"{_key(kk)} = {_value(vv)}")


def _is_table_array(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)
