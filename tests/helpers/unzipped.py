"""An FMU unpacked for a hand-written fmpy loop (tests and benchmarks), removed when the process
ends: fmpy's ``extract(path)`` without a folder leaves a ``/tmp/tmpXXXX`` per call behind."""
from __future__ import annotations

import atexit
import shutil
import tempfile
from pathlib import Path


def unzipped(path) -> str:
    """``path``'s FMU unpacked into a new temporary folder (removed at exit); the folder."""
    from fmpy import extract

    folder = tempfile.mkdtemp(prefix="cosim-test-fmu-")
    atexit.register(shutil.rmtree, folder, True)
    extract(str(Path(path)), folder)
    return folder
