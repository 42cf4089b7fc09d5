"""Is a local Dask cluster being started from a script's unguarded top-level code?

Dask's local workers are processes started by ``multiprocessing``'s spawn method: each imports
the main script again (as ``__mp_main__``), so a script that calls ``cosim.sweep`` outside
``if __name__ == "__main__":`` starts the sweep again in every worker, and Dask ends with a long
traceback ("Nanny failed to start").  ``unguarded_call()`` finds that case before any process is
started, from the script's own syntax tree, so the user gets one line saying what to add.
"""
from __future__ import annotations

import ast
import sys
from pathlib import Path
from types import FrameType


def _is_main_test(node: ast.expr) -> bool:
    """``__name__ == "__main__"`` (either order)."""
    if not (isinstance(node, ast.Compare) and len(node.ops) == 1 and isinstance(node.ops[0], ast.Eq)):
        return False
    sides = [node.left, node.comparators[0]]
    names = [s for s in sides if isinstance(s, ast.Name) and s.id == "__name__"]
    consts = [s for s in sides if isinstance(s, ast.Constant) and s.value == "__main__"]
    return len(names) == 1 and len(consts) == 1


def guarded_lines(source: str) -> list[tuple[int, int]]:
    """(first, last) line of the body of each top-level ``if __name__ == "__main__":``."""
    tree = ast.parse(source)
    return [(n.body[0].lineno, n.body[-1].end_lineno or n.body[-1].lineno)
            for n in tree.body if isinstance(n, ast.If) and _is_main_test(n.test) and n.body]


def unguarded_call() -> str | None:
    """"<script> line N" when the running ``__main__`` script's top-level statement now executing
    (line N) lies outside every ``if __name__ == "__main__":`` block; None otherwise (an
    interactive session, ``python -c``, a notebook, a guarded call, or no readable script)."""
    main = sys.modules.get("__main__")
    path = getattr(main, "__file__", None)
    if not path or getattr(main, "__name__", "") != "__main__":
        return None
    frame: FrameType | None = sys._getframe(1)
    line: int | None = None
    while frame is not None:           # the outermost frame of the script's module code
        if frame.f_globals.get("__name__") == "__main__" and frame.f_code.co_name == "<module>":
            line = frame.f_lineno
        frame = frame.f_back
    if line is None:
        return None
    try:
        source = Path(path).read_text(encoding="utf-8")
        blocks = guarded_lines(source)
    except (OSError, UnicodeDecodeError, SyntaxError, ValueError):
        return None
    if any(first <= line <= last for first, last in blocks):
        return None
    return f"{Path(path).name} line {line}"
