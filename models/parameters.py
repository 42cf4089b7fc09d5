"""Parameter sets of the physics modules: dataclasses of floats (SI), built from a dict.

``from_dict(cls, values, what)``: an instance of the parameter dataclass ``cls`` from a dict of
numbers, every value a float; ValueError naming ``what`` and the unknown keys otherwise.
"""
from __future__ import annotations

from dataclasses import fields
from typing import Any


def from_dict(cls: type, values: dict[str, Any], what: str) -> Any:
    """``cls(**values)`` with float values; unknown keys are a ValueError naming them."""
    unknown = set(values) - {f.name for f in fields(cls)}
    if unknown:
        raise ValueError(f"unknown {what} parameter(s): {', '.join(sorted(unknown))}")
    return cls(**{k: float(v) for k, v in values.items()})
