"""Imports of the project's modules sit at module level; one inside a function (a method, a nested
function) must say why on one of its lines, ``# lazy: <reason>`` -- the module it imports pulls a
heavy third-party package (casadi, scipy, fmpy, pythonfmu, pyarrow, mujoco, ...) that its caller
stays without, or ``import cosim`` stays light.  A project module is one of ``cosim``,
``controllers``, ``models``, ``fmus`` (the last three are ``cosim.controllers`` ...), or a relative
import.  Prints every import inside a function that gives no reason and exits 1, or one line and
exits 0.  Run by ``.ci/run``."""
from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("cosim", "controllers", "models", "fmus")
REASON = re.compile(r"#\s*lazy:\s*\S")


def _project(node: ast.Import | ast.ImportFrom) -> bool:
    if isinstance(node, ast.ImportFrom):
        return node.level > 0 or (node.module or "").split(".")[0] in PACKAGES
    return any(alias.name.split(".")[0] in PACKAGES for alias in node.names)


def local_imports(source: str) -> list[tuple[int, str, bool]]:
    """(line, statement, has a ``# lazy:`` reason) of every project import inside a function."""
    lines = source.splitlines()
    found = []

    def visit(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.Import, ast.ImportFrom)) and in_function and _project(child):
                text = lines[child.lineno - 1:child.end_lineno]
                found.append((child.lineno, ast.unparse(child), any(REASON.search(t) for t in text)))
            visit(child, in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)))

    visit(ast.parse(source), False)
    return found


def files(root: Path = ROOT) -> list[Path]:
    """The project's sources (``cosim/``'s symlinks to the three others not followed twice)."""
    out = []
    for package in PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            rel = path.relative_to(root)
            if rel.parts[0] == "cosim" and len(rel.parts) > 2 and rel.parts[1] in PACKAGES:
                continue
            out.append(path)
    return out


def main(root: Path = ROOT) -> int:
    total = missing = 0
    for path in files(root):
        for line, statement, reasoned in local_imports(path.read_text()):
            total += 1
            if not reasoned:
                missing += 1
                print(f"{path.relative_to(root)}:{line}: {statement}  (inside a function: move it to "
                      "module level, or say why with '# lazy: <reason>')")
    if not missing:
        print(f"check_local_imports: {total} project imports inside functions, each with a lazy: reason")
    return 1 if missing else 0


if __name__ == "__main__":
    sys.exit(main())
