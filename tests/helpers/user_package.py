"""A user's own controller package, written into a folder only the caller's ``sys.path`` names
(as a user's script adds its own folder): ``Damper`` (u = -k y, a PythonComponent with float
outputs) and ``StayingDamper`` (the same with ``may_ride = False``).  Used by the riding tests
(tests/master/test_isolation_riders.py) and benchmarks/isolation_user_package.py."""
from __future__ import annotations

import importlib
import sys
from pathlib import Path

SOURCE = '''
from cosim.core.component import PythonComponent


class Damper(PythonComponent):
    INPUTS = {"y": 0.0}
    OUTPUTS = {"u": 0.0}
    PARAMETERS = {"k": 0.5}
    float_outputs = frozenset({"u"})

    def step(self, t, h):
        self.outputs["u"] = -self.p("k") * self.inputs["y"]


class StayingDamper(Damper):
    may_ride = False
'''


def write_package(site: Path, name: str, prelude: str = "") -> Path:
    """``site/name/__init__.py`` holding ``prelude`` then the package's source; the folder."""
    pkg = site / name
    pkg.mkdir(parents=True, exist_ok=True)
    (pkg / "__init__.py").write_text(prelude + SOURCE)
    return pkg


def import_package(site: Path, name: str, prelude: str = ""):
    """Write the package, put ``site`` first on ``sys.path`` (unless it is there: a test's
    ``monkeypatch.syspath_prepend`` takes it off again) and import it: the module."""
    write_package(site, name, prelude)
    if str(site) not in sys.path:
        sys.path.insert(0, str(site))
    return importlib.import_module(name)
