"""README's per-component key tables agree with the components' Settings dataclasses.

For every registered controller or source whose class has a ``Settings`` dataclass, README holds
a table (between ``<!-- settings:NAME -->`` markers) listing exactly its field names, in order,
and README holds no table for a component without one.  Refresh the tables after a change with
``python -m cosim.settings --readme README.md``.
"""
from __future__ import annotations

import dataclasses
import subprocess
import sys
from dataclasses import dataclass

from conftest import ROOT
from cosim.settings import (documented_names, markdown_table, refresh_readme, setting,
                            settings_classes, table_keys)

README = (ROOT / "README.md").read_text(encoding="utf-8")


def test_every_settings_dataclass_has_its_readme_table():
    classes = settings_classes()
    for name, cls in classes.items():
        fields = [f.name for f in dataclasses.fields(cls) if f.init]
        assert table_keys(README, name) == fields, (
            f"README's key table of '{name}' is out of date: run python -m cosim.settings --readme README.md")
    stale = sorted(set(documented_names(README)) - set(classes))
    assert not stale, f"README documents settings of {stale}, which have no Settings dataclass"


def test_refreshing_readme_changes_nothing():
    assert refresh_readme(README, settings_classes()) == README


@dataclass
class _Example:
    gain: float = setting(1.0, unit="N/m", doc="spring gain", min=0.0)
    mode: str = setting("fast", doc="how | quickly", choices=("fast", "slow"))
    table: str = setting("", doc="a data file", path=True)
    weights: list[float] = setting([1.0, 2.0], doc="diagonal")


def test_generated_table_lists_every_field_and_refresh_replaces_a_stale_one():
    text = markdown_table(_Example, "example")
    assert table_keys(text, "example") == ["gain", "mode", "table", "weights"]
    assert "| `gain` | a number | N/m | `1.0` | spring gain |" in text
    assert "how \\| quickly (one of 'fast', 'slow')" in text and "relative to the scenario file" in text
    readme = refresh_readme("# R\n\n## Other\n\ntext\n", {"example": _Example})
    assert table_keys(readme, "example") == ["gain", "mode", "table", "weights"]
    assert readme.index("## Component settings") < readme.index("settings:example")
    stale = readme.replace("| `weights` |", "| `old_key` |")
    assert table_keys(refresh_readme(stale, {"example": _Example}), "example")[-1] == "weights"


def test_markdown_command_names_an_unknown_component_with_exit_2():
    r = subprocess.run([sys.executable, "-m", "cosim.settings", "--markdown", "no_such_component"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 2 and "no registered controller or source 'no_such_component'" in r.stderr
