"""Registry: names -> factories for plants, controllers, sources and procedures.

Bundled and third-party entries are found the same way, through entry-point groups that any
installed package can add to:
- ``cosim.plants``: name -> function returning the path of an FMU (built and cached on demand),
- ``cosim.controllers`` and ``cosim.sources``: name -> ``PythonComponent`` class,
- ``cosim.procedures``: name -> ``run(scenario, scenario_dir, out_dir, seed) -> metrics`` for
  experiments that drive the master several times (e.g. plan/track iterations).
"""
from __future__ import annotations

from functools import lru_cache
from importlib.metadata import entry_points

GROUPS = {
    "plant": "cosim.plants",
    "controller": "cosim.controllers",
    "source": "cosim.sources",
    "procedure": "cosim.procedures",
}


class UnknownNameError(ValueError):
    """No registered entry of that kind has this name."""


@lru_cache(maxsize=None)
def _entries(group: str) -> dict:
    return {ep.name: ep for ep in entry_points(group=group)}


def names(kind: str) -> list[str]:
    """Registered names of a kind ('plant', 'controller', 'source', 'procedure')."""
    return sorted(_entries(GROUPS[kind]))


def lookup(kind: str, name: str):
    """The loaded object registered under ``name``; UnknownNameError lists the known names."""
    eps = _entries(GROUPS[kind])
    if name not in eps:
        known = ", ".join(sorted(eps)) or "none"
        raise UnknownNameError(f"unknown {kind} '{name}'; known: {known}")
    try:
        return eps[name].load()
    except (ImportError, AttributeError) as exc:
        raise UnknownNameError(f"{kind} '{name}' is registered but cannot be loaded: {exc}") from None
