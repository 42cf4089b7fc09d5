"""Generate the reference pages that come from the code: settings tables and the CLI.

Writes ``docs/reference/settings.md`` (every controller's and source's settings, from
``cosim.core.settings``), ``docs/reference/cli.md`` (the argparse help of ``cosim`` and each
command) and ``docs/reference/package_functions.md`` (``cosim.run``, ``cosim.sweep``,
``cosim.regress``, ``cosim.report``,
included into the Python API page).  Run it as a script (``python docs/gen_reference.py``) or let ``mkdocs build`` run it:
``mkdocs.yml`` lists this file under ``hooks:``, and ``on_pre_build`` below calls ``main``.
A file is rewritten only when its text changes, so ``mkdocs serve`` does not rebuild in a loop.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

OUT = Path(__file__).resolve().parent / "reference"


def _write(path: Path, text: str) -> None:
    if not path.exists() or path.read_text(encoding="utf-8") != text:
        path.write_text(text, encoding="utf-8")


def settings_page() -> str:
    """Markdown of every registered controller's and source's settings table."""
    from cosim.core.settings import markdown_table, settings_classes

    classes = settings_classes()
    parts = ["# Component settings", "",
             ("Every key of a controller's or source's `parameters` table, generated from its "
              "settings dataclass (`cosim.core.settings.setting` fields) when the site is built. "
              "`cosim describe NAME` prints the same table for one entry."), ""]
    for name in sorted(classes):
        parts += [f"## `{name}`", "", markdown_table(classes[name], name).strip(), ""]
    return "\n".join(parts)


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:  # argparse keeps the sub-commands only here
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def _help(parser: argparse.ArgumentParser) -> str:
    os.environ["COLUMNS"] = "100"  # argparse wraps to the terminal width: fix it for the page
    return parser.format_help().rstrip()


def cli_page() -> str:
    """Markdown of ``cosim --help`` and of every command's ``--help``."""
    from cosim.commands.cli import build_parser

    parser = build_parser()
    parts = ["# Command line", "",
             ("The help of `cosim` and of each command, generated from the argument parser "
              "(`cosim.commands.cli.build_parser`) when the site is built."), "",
             "```text", _help(parser), "```", ""]
    for name, sub in sorted(_subparsers(parser).items()):
        parts += [f"## `cosim {name}`", "", "```text", _help(sub), "```", ""]
        for inner, subsub in sorted(_subparsers(sub).items()):  # e.g. cosim wrap mujoco
            parts += [f"### `cosim {name} {inner}`", "", "```text", _help(subsub), "```", ""]
    return "\n".join(parts)


def package_functions(names: tuple[str, ...] = ("run", "sweep", "regress", "report")) -> str:
    """Markdown of the ``cosim`` package functions whose names its sub-modules share.

    mkdocstrings (griffe) resolves ``cosim.sweep`` to the sub-package ``cosim/sweep/``, so these are
    read from ``cosim/__init__.py``'s syntax tree: signature and docstring, nothing imported.
    """
    import ast

    tree = ast.parse((OUT.parent.parent / "cosim" / "__init__.py").read_text(encoding="utf-8"))
    parts = []
    for node in tree.body:
        if isinstance(node, ast.FunctionDef) and node.name in names:
            doc = (ast.get_docstring(node) or "").replace("``", "`")
            parts += [f"### `cosim.{node.name}`", "", "```python",
                      f"cosim.{node.name}({ast.unparse(node.args)})", "```", "", doc, ""]
    return "\n".join(parts)


def main() -> int:
    OUT.mkdir(exist_ok=True)
    _write(OUT / "settings.md", settings_page())
    _write(OUT / "cli.md", cli_page())
    _write(OUT / "package_functions.md", package_functions())
    return 0


def on_pre_build(config, **kwargs) -> None:  # mkdocs hook: runs before the files are collected
    main()


if __name__ == "__main__":
    sys.exit(main())
