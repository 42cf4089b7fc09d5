"""FMUs built from the models with pythonfmu (see ``cosim.fmi.builder``)."""
from __future__ import annotations

from pathlib import Path

#: the project packages a pythonfmu plant FMU bundles beside its slave script: the models, the
#: slaves' runtime helpers, and ``cosim.core`` (the units the models take their rates from)
BUNDLED = ("cosim.core", "cosim.models", "cosim.fmus.runtime")


def build_all() -> dict[str, Path]:
    """Build every plant registered in the ``cosim.plants`` entry-point group; {name: path}."""
    from importlib.metadata import entry_points

    return {ep.name: Path(ep.load()()) for ep in entry_points(group="cosim.plants")}
