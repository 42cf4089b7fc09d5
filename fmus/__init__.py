"""FMUs built from the models with pythonfmu (see ``cosim.fmi.builder``)."""
from __future__ import annotations

from pathlib import Path


def build_all() -> dict[str, Path]:
    """Build every plant registered in the ``cosim.plants`` entry-point group; {name: path}."""
    from importlib.metadata import entry_points

    return {ep.name: Path(ep.load()()) for ep in entry_points(group="cosim.plants")}
