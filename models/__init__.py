"""Physics of the bundled systems, written once (CasADi expressions) and shared by plants and
cosim.controllers.  ``reduced_model(name, **params)`` finds a system's ``ReducedModel`` by name in
the entry-point group ``cosim.reduced_models`` (so a user's package adds models the same way)."""
from __future__ import annotations


def reduced_model(name: str, **params):
    """The reduced model registered as ``name``, built with ``params``.

    Unknown name: ``cosim.registry.UnknownNameError`` (an InputError, a ValueError) listing the
    registered names."""
    from cosim.registry import lookup

    return lookup("reduced_model", name)(**params)
