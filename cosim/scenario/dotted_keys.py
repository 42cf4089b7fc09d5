"""Dotted key paths into a scenario's tables (``components.plant.parameters.k1``), read as TOML
dotted keys: split, set and get."""
from __future__ import annotations

import tomllib
from typing import Any

from cosim.core.errors import ScenarioError


def split_key(key: str) -> list[str]:
    """The parts of a dotted key path, read as a TOML dotted key: ``a.b.c`` -> [a, b, c], and a
    quoted part keeps its dots: ``components.plant.parameters."hinge1.stiffness"`` ->
    [components, plant, parameters, hinge1.stiffness].  ScenarioError for an empty or
    malformed path."""
    try:
        d: Any = tomllib.loads(f"{key} = 0")
    except tomllib.TOMLDecodeError:
        raise ScenarioError(f"'{key}' is not a key path (a.b.c; quote a part that holds a dot: "
                            'a."b.c")') from None
    parts = []
    while isinstance(d, dict) and len(d) == 1:
        (part, d), = d.items()
        parts.append(part)
    return parts


def set_dotted(data: dict, key: str, value: Any) -> None:
    """Set ``data["a"]["b"]["c"] = value`` for key "a.b.c", creating tables on the way
    (``split_key``: a quoted part may hold dots)."""
    parts = split_key(key)
    d = data
    for p in parts[:-1]:
        nxt = d.setdefault(p, {})
        if not isinstance(nxt, dict):
            raise ScenarioError(f"cannot set '{key}': '{p}' is not a table")
        d = nxt
    d[parts[-1]] = value


def get_dotted(data: dict, key: str, default: Any = None) -> Any:
    d: Any = data
    for p in split_key(key):
        if not isinstance(d, dict) or p not in d:
            return default
        d = d[p]
    return d
