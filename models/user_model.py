"""A user's own reduced model without a package: ``model = "path/to/file.py:function"``.

``is_file_model(name)`` tells such a name from a registered one; ``file_model(name, **params)``
imports the file (a scenario gives its path relative to the scenario file; ``cosim.scenario``
resolves it) and returns ``function(**params)``, which must be a ``ReducedModel``.  A missing
file, a file that fails to import, a missing function, parameters it does not take or another
return type are an InputError, one line.
"""
from __future__ import annotations

import hashlib
import importlib.util
import re
import sys
from pathlib import Path

from cosim.core.errors import InputError

_PATTERN = re.compile(r"^(?P<file>.+\.py):(?P<function>[A-Za-z_][A-Za-z0-9_]*)$")


def is_file_model(name) -> bool:
    """Whether ``name`` has the form ``<file>.py:<function>``."""
    return isinstance(name, str) and _PATTERN.match(name) is not None


def split_file_model(name: str) -> tuple[str, str]:
    """(file, function) of a ``<file>.py:<function>`` name."""
    m = _PATTERN.match(name)
    return m["file"], m["function"]


def _module(path: Path):
    """The module of the file at ``path``, imported once per path and content."""
    key = hashlib.sha256(str(path).encode() + path.read_bytes()).hexdigest()[:16]
    name = f"cosim_user_model_{path.stem}_{key}"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except Exception as exc:  # the user's file: any error it raises
        raise InputError(f"model '{path.name}': importing the file failed: "
                         f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
                         ) from None
    sys.modules[name] = module
    return module


def file_model(name: str, **params):
    """``function(**params)`` of the file named in ``name`` (see the module docstring)."""
    from cosim.models.reduced import ReducedModel  # lazy: pulls casadi, numpy

    file, function = split_file_model(name)
    path = Path(file)
    if not path.is_file():
        raise InputError(f"model '{name}': file not found")
    fn = getattr(_module(path.resolve()), function, None)
    if not callable(fn):
        raise InputError(f"model '{name}': {path.name} defines no function '{function}'")
    try:
        model = fn(**params)
    except TypeError as exc:
        raise InputError(f"model '{name}': {function}(**model_parameters) failed: "
                         f"{str(exc).splitlines()[0] if str(exc) else 'TypeError'}") from None
    if not isinstance(model, ReducedModel):
        raise InputError(f"model '{name}': {function}() returned {type(model).__name__}, "
                         "not a cosim.models.reduced.ReducedModel")
    return model
