"""Helpers for the tests that run a real ``dask scheduler`` and ``dask worker`` as processes."""
from __future__ import annotations

import json
import subprocess
import time
from pathlib import Path


def scheduler_address(scheduler_file: Path, timeout: float = 60.0) -> str:
    """The address a starting scheduler writes into its ``--scheduler-file``."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if scheduler_file.is_file() and scheduler_file.stat().st_size:
            return json.loads(scheduler_file.read_text())["address"]
        time.sleep(0.1)
    raise TimeoutError(f"no scheduler address in {scheduler_file} after {timeout:g} s")


def stop(procs: list[subprocess.Popen]) -> None:
    """SIGTERM to every process (workers first), SIGKILL to those still running 30 s later."""
    for p in reversed(procs):
        p.terminate()
    for p in procs:
        try:
            p.wait(timeout=30)
        except subprocess.TimeoutExpired:
            p.kill()
