"""Helpers for the tests that run a real ``dask scheduler`` and ``dask worker`` as processes."""
from __future__ import annotations

import json
import os
import signal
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


def stop(procs: list[subprocess.Popen], grace: float = 3.0) -> None:
    """SIGTERM to every process (workers first), then SIGKILL to the process group of each one
    still running ``grace`` s later (a worker's nanny and the process it forked die with it: start
    them with ``start_new_session=True``).  The tests' assertions are made by then, so a
    graceful close of the cluster, which takes dask 5-10 s, is not waited for."""
    for p in reversed(procs):
        p.terminate()
    deadline = time.monotonic() + grace
    for p in procs:
        try:
            p.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            pass
    for p in procs:
        try:
            os.killpg(p.pid, signal.SIGKILL)  # its group: what it forked, even after it ended
        except (ProcessLookupError, PermissionError):
            pass
        p.wait()
