"""Physics of the bundled systems, written once (CasADi expressions) and shared by plants and
cosim.controllers.  ``reduced_model(name, **params)`` finds a system's ``ReducedModel`` by name in
the entry-point group ``cosim.reduced_models`` (so a user's package adds models the same way), or a
user's file without a package, ``"path/to/file.py:function"`` (``cosim.models.user_model``)."""
from __future__ import annotations

from cosim.core.registry import lookup
from cosim.models.user_model import file_model, is_file_model


def reduced_model(name: str, **params):
    """The reduced model registered as ``name``, built with ``params``; for a name
    ``<file>.py:<function>``, ``function(**params)`` from that file.

    Unknown name: ``cosim.core.registry.UnknownNameError`` (an InputError, a ValueError) listing the
    registered names."""
    if is_file_model(name):
        return file_model(name, **params)
    return lookup("reduced_model", name)(**params)
