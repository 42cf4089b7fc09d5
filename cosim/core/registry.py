"""Registry: names -> factories for plants, controllers, sources and procedures.

Bundled and third-party entries are found the same way, through entry-point groups that any
installed package can add to:
- ``cosim.plants``: name -> function returning the path of an FMU (built and cached on demand),
- ``cosim.controllers`` and ``cosim.sources``: name -> ``PythonComponent`` class,
- ``cosim.procedures``: name -> ``run(scenario, scenario_dir, out_dir, seed) -> metrics`` for
  experiments that drive the master several times (e.g. plan/track iterations),
- ``cosim.reduced_models``: name -> function ``(**params) -> ReducedModel`` (controllers' models),
- ``cosim.commands``: CLI verb -> module with ``add_cli(subparsers)`` and ``run_cli(args) -> int``,
- ``cosim.plots``: sweep plot kind -> function ``(rows, spec, path) -> None``,
- ``cosim.wrappers``: engine of ``cosim wrap ENGINE`` -> module with ``add_cli(engines)``.
"""
from __future__ import annotations

from functools import lru_cache
from importlib.metadata import entry_points

GROUPS = {
    "plant": "cosim.plants",
    "controller": "cosim.controllers",
    "source": "cosim.sources",
    "procedure": "cosim.procedures",
    "reduced_model": "cosim.reduced_models",
    "command": "cosim.commands",
    "plot": "cosim.plots",
    "wrapper": "cosim.wrappers",
}

from cosim.core.errors import InputError  # noqa: E402


class UnknownNameError(InputError):
    """No registered entry of that kind has this name."""


@lru_cache(maxsize=None)
def _entries(group: str) -> dict:
    return {ep.name: ep for ep in entry_points(group=group)}


def names(kind: str) -> list[str]:
    """Registered names of a kind (a key of ``GROUPS``)."""
    return sorted(_entries(GROUPS[kind]))


def lookup(kind: str, name: str):
    """The loaded object registered under ``name``; UnknownNameError lists the known names.

    Loaded once per process (``_load``): loading an entry point again at every run re-parses its
    value and looks its attribute up by a fresh string, which CPython's type attribute cache then
    keeps; a failed load is not remembered."""
    eps = _entries(GROUPS[kind])
    if name not in eps:
        known = ", ".join(sorted(eps)) or "none"
        raise UnknownNameError(f"unknown {kind} '{name}'; known: {known}")
    return _load(kind, name)


@lru_cache(maxsize=None)
def _load(kind: str, name: str):
    try:
        return _entries(GROUPS[kind])[name].load()
    except (ImportError, AttributeError) as exc:
        raise UnknownNameError(f"{kind} '{name}' is registered but cannot be loaded: {exc}") from None
