"""The ``cosim wrap ENGINE ...`` command: turn an external engine's model into a plant FMU.

Each engine is a module registered in the ``cosim.wrappers`` entry-point group (engine name ->
module with ``add_cli(engines)``, which adds its sub-parser and sets ``engine_func``), so a
package adds ``cosim wrap exudyn`` beside the bundled ``cosim wrap mujoco`` the same way.
Registered itself as the ``wrap`` verb in ``cosim.commands``.
"""
from __future__ import annotations

import logging

from cosim.core import registry

_log = logging.getLogger(__name__)


def add_cli(subparsers) -> None:
    """Add ``wrap`` and one sub-command per registered engine."""
    p = subparsers.add_parser(
        "wrap", help="wrap an external engine's model (e.g. MuJoCo MJCF) into an FMU",
        description="Build an FMU around a model of an external multibody engine.")
    engines = p.add_subparsers(dest="engine", required=True, metavar="ENGINE")
    for name in registry.names("wrapper"):
        try:
            registry.lookup("wrapper", name).add_cli(engines)
        except registry.UnknownNameError as exc:  # an engine whose package is missing is left out
            _log.warning("wrap engine '%s' unavailable: %s", name, exc)
    p.set_defaults(func=run_cli)


def run_cli(args) -> int:
    """Run the chosen engine's wrapper; its exit code."""
    return int(args.engine_func(args) or 0)
