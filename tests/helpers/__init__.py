"""Helpers the tests import (``from tests.helpers import ROOT, run_cli``): the
repository root, the smallest sweep, the ``cosim`` command in a subprocess; the
modules beside this one build the test FMUs and drive external tools."""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

#: the repository root
ROOT = Path(__file__).resolve().parents[2]

#: the smallest sweep: two runs of a sine source, 0.2 s each (scenario TOML)
TINY_SWEEP = """name = "tiny"
[simulation]
stop_time = 0.2
step = 0.1
[components.src]
source = "sine"
[sweep]
"components.src.parameters.amplitude" = [1.0, 2.0]
"""


def run_cli(*args: str, cwd: Path | None = None):
    """Run the installed ``cosim`` command in a subprocess; returns CompletedProcess."""
    import subprocess

    return subprocess.run([sys.executable, "-m", "cosim.commands.cli", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=600)


def load_benchmark(name: str):
    """The script ``benchmarks/<name>.py`` imported as the module ``name`` (benchmarks/ is no
    package: its scripts run as ``python benchmarks/<name>.py``)."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module
