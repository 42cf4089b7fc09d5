"""``.ci/check_cycles.py``: its cycle finder on graphs whose cycles are known by hand, and the
project itself (no import cycle, imports inside functions counted)."""
from __future__ import annotations

import importlib.util

import pytest

from tests.helpers import ROOT


def _checker():
    spec = importlib.util.spec_from_file_location("check_cycles", ROOT / ".ci" / "check_cycles.py")
    mod = importlib.util.module_from_spec(spec)
    pytest.importorskip("grimp")
    spec.loader.exec_module(mod)
    return mod


def test_the_cycle_finder_finds_exactly_the_cycles_drawn():
    cycles = _checker().cycles
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": {"a"}, "c": {"d"}, "d": {"c"}}) == [["a", "b"], ["c", "d"]]
    assert cycles({"a": {"b"}, "b": {"c"}, "c": set()}) == []
    # a long chain closed at its end: one component, no recursion limit
    chain = {f"m{i}": {f"m{i + 1}"} for i in range(5000)} | {"m5000": {"m0"}}
    assert [len(c) for c in cycles(chain)] == [5001]


def test_the_project_has_no_import_cycle(capsys):
    assert _checker().main() == 0, capsys.readouterr().out
