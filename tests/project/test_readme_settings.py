"""The documentation's per-component key tables agree with the components' Settings dataclasses.

For every registered controller or source whose class has a ``Settings`` dataclass, the site's
settings page (``docs/gen_reference.py``, run by ``mkdocs build``) holds a table (between
``<!-- settings:NAME -->`` markers) listing exactly its field names, in order, and no table for a
component without one.  ``cosim.core.settings.refresh_readme`` keeps the same tables in any markdown
file (``python -m cosim.core.settings --readme FILE``).
"""
from __future__ import annotations

import dataclasses
import importlib.util
import subprocess
import sys
from dataclasses import dataclass

from cosim.core.settings import (
    documented_names,
    markdown_table,
    refresh_readme,
    setting,
    settings_classes,
    table_keys,
)
from tests.helpers import ROOT


def _settings_page() -> str:
    spec = importlib.util.spec_from_file_location("gen_reference", ROOT / "docs" / "gen_reference.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.settings_page()


def test_every_settings_dataclass_has_its_table_on_the_site():
    page = _settings_page()
    classes = settings_classes()
    assert len(classes) >= 10                     # the bundled controllers and sources
    for name, cls in classes.items():
        fields = [f.name for f in dataclasses.fields(cls) if f.init]
        assert table_keys(page, name) == fields, f"the settings page's table of '{name}' is wrong"
    stale = sorted(set(documented_names(page)) - set(classes))
    assert not stale, f"the settings page documents {stale}, which have no Settings dataclass"


def test_refreshing_the_generated_tables_changes_nothing():
    page = _settings_page().replace("# Component settings", "## Component settings", 1)
    assert refresh_readme(page, settings_classes()) == page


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
    r = subprocess.run([sys.executable, "-m", "cosim.core.settings", "--markdown", "no_such_component"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 2 and "no registered controller or source 'no_such_component'" in r.stderr
