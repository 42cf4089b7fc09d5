"""cosim: FMI co-simulation toolchain for the neural adaptive control of multibody systems.

Installed, the design card's folders are sub-packages of this one (pyproject's ``package-dir``):
``models/`` is ``cosim.models``, ``controllers/`` is ``cosim.controllers``, ``fmus/`` is
``cosim.fmus``.  In a source checkout (tests run from the repository root import this folder, not
the installed copy) the same names resolve to the sibling folders through ``__path__`` below, the
standard mechanism for a package spread over several directories; nothing outside this package's
namespace is touched.
"""
from __future__ import annotations

import os as _os

_here = _os.path.dirname(_os.path.abspath(__file__))
_checkout = _os.path.dirname(_here)
if (
    _os.path.isfile(_os.path.join(_checkout, "pyproject.toml"))
    and _os.path.isfile(_os.path.join(_checkout, "models", "__init__.py"))
    and not _os.path.isdir(_os.path.join(_here, "models"))
):
    __path__.append(_checkout)  # type: ignore[name-defined]  # noqa: F821
