"""``.ci/check_local_imports.py``: what it counts as a project import inside a function and as a
reason, on small sources written by hand, and the project itself (every one has a reason)."""
from __future__ import annotations

import importlib.util
import textwrap

from tests.helpers import ROOT


def _checker():
    spec = importlib.util.spec_from_file_location("check_local_imports",
                                                  ROOT / ".ci" / "check_local_imports.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _found(source: str) -> list[tuple[int, bool]]:
    return [(line, reasoned) for line, _, reasoned in _checker().local_imports(textwrap.dedent(source))]


def test_only_project_imports_inside_functions_count():
    assert _found("""\
        import json
        from cosim.core.errors import InputError

        def f():
            import numpy as np
            from pathlib import Path
            from cosim.core import registry
            import cosim.fmi.builder
            from .params import nrel5mw
            from models.units import rate
        """) == [(7, False), (8, False), (9, False), (10, False)]


def test_methods_nested_functions_and_branches_count():
    assert _found("""\
        class A:
            def step(self):
                if self.ready:
                    from cosim.core.units import rate
                def inner():
                    from controllers.lqr import load_model
        try:
            from cosim.fmi import cbuild3
        except ImportError:
            pass
        """) == [(4, False), (6, False)]


def test_a_reason_on_any_line_of_the_statement_and_only_a_reason():
    assert _found("""\
        def f():
            from cosim.fmi.cbuild import CPlant  # lazy: pulls fmpy
            from cosim.fmus.pendulum_slave import (  # lazy: pulls casadi
                PARAM_NAMES,
            )
            from cosim.sweep.shipping import (
                pack,
            )  # lazy: pulls pyarrow
            from cosim.core import registry  # lazy:
            from cosim.core import limits  # lazily, no reason
        """) == [(2, True), (3, True), (6, True), (9, False), (10, False)]


def test_the_project_gives_a_reason_for_each(capsys):
    assert _checker().main() == 0, capsys.readouterr().out
