"""Size limits of the project's code: no function over 60 lines, no module over 450 lines.

    python .ci/check_sizes.py [--root DIR] [FOLDER ...]     (default folders: cosim models controllers fmus)

Walks the Python files of the folders (under ``--root``, default the checkout), counts each
module's lines and each function's (``def`` line to its last line, nested functions and methods
included, as ``ast`` gives them), prints one line per breach, ``path:line: name has N lines
(limit 60)``, and exits 1 if there is any, else prints a one-line summary and exits 0.
Run by ``.ci/run`` and by ``tests/project/test_code_size.py``.
"""
from __future__ import annotations

import argparse
import ast
import sys
from pathlib import Path

FOLDERS = ("cosim", "models", "controllers", "fmus")
MAX_FUNCTION_LINES = 60
MAX_MODULE_LINES = 450


def breaches(path: Path, shown: str) -> list[str]:
    """The size breaches of one Python file, ``shown`` being its name in the messages."""
    text = path.read_text(encoding="utf-8")
    found = []
    n = len(text.splitlines())
    if n > MAX_MODULE_LINES:
        found.append(f"{shown}: module has {n} lines (limit {MAX_MODULE_LINES})")
    for node in ast.walk(ast.parse(text, filename=str(path))):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            length = node.end_lineno - node.lineno + 1
            if length > MAX_FUNCTION_LINES:
                found.append(f"{shown}:{node.lineno}: function {node.name} has {length} lines "
                             f"(limit {MAX_FUNCTION_LINES})")
    return found


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="*", default=list(FOLDERS))
    parser.add_argument("--root", type=Path, default=Path(__file__).resolve().parents[1])
    args = parser.parse_args(argv)
    files = sorted(f for folder in args.folders for f in (args.root / folder).rglob("*.py"))
    found = [b for f in files for b in breaches(f, f.relative_to(args.root).as_posix())]
    for line in found:
        print(line)
    if found:
        print(f"check_sizes: {len(found)} breach(es) in {len(files)} files")
        return 1
    print(f"check_sizes: {len(files)} files, no function over {MAX_FUNCTION_LINES} lines, "
          f"no module over {MAX_MODULE_LINES} lines")
    return 0


if __name__ == "__main__":
    sys.exit(main())
