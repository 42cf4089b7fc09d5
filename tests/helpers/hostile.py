"""Helpers for the hostile-input tests: the ``cosim`` command in a child process under a memory
limit (``RLIMIT_AS``: a regression fails the test instead of taking the machine down), with its
own temporary and cache folders, so that what a run leaves behind can be listed."""
from __future__ import annotations

import os
import resource
import subprocess
import sys
from pathlib import Path

from cosim.core.scratch import root_name

ROOT = Path(__file__).resolve().parents[2]
#: address-space limit of the child (bytes): a normal run needs well under 2 GiB
MEMORY_LIMIT = 3 << 30
SINE = '[components.src]\nsource = "sine"\nparameters = { amplitude = 1.0, frequency_hz = 1.0 }\n'


def _limit_memory():
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))


def private_env(tmp: Path, **extra: str) -> dict:
    """The environment of a child: TMPDIR and COSIM_FMU_CACHE under ``tmp`` (created)."""
    env = dict(os.environ, TMPDIR=str(tmp / "tmp"), COSIM_FMU_CACHE=str(tmp / "cache"),
               MPLBACKEND="Agg", PYTHONPATH=str(ROOT))
    env.update(extra)
    (tmp / "tmp").mkdir(exist_ok=True)
    (tmp / "cache").mkdir(exist_ok=True)
    return env


def cosim(tmp: Path, *args: str, env: dict | None = None, timeout: float = 300,
          **popen) -> subprocess.CompletedProcess:
    """``python -m cosim.commands.cli ARGS`` under the memory limit with ``private_env(tmp)``."""
    return subprocess.run([sys.executable, "-m", "cosim.commands.cli", *args], capture_output=True,
                          text=True, timeout=timeout, env=env or private_env(tmp),
                          preexec_fn=_limit_memory, **popen)


def leftovers(tmp: Path) -> list[str]:
    """What the child left in its temporary folder (inside cosim's scratch root there, not the
    root itself) and in the SSP part of its cache."""
    found = sorted(os.listdir(tmp / "tmp")) if (tmp / "tmp").is_dir() else []
    mine = root_name()  # cosim.core.scratch's root: kept, its folders are not
    if mine in found:
        found.remove(mine)
        found += sorted(f"{mine}/{n}" for n in os.listdir(tmp / "tmp" / mine))
    ssp = tmp / "cache" / "ssp"
    return found + (sorted(f"cache/ssp/{n}" for n in os.listdir(ssp)) if ssp.is_dir() else [])


def one_line(r: subprocess.CompletedProcess, code: int, *words: str) -> str:
    """Assert exit ``code``, a single stderr line holding ``words`` and no traceback."""
    lines = r.stderr.strip().splitlines()
    lines = [ln for ln in lines if "is registered but cannot be loaded" not in ln]
    assert r.returncode == code, (r.returncode, r.stderr)
    assert len(lines) == 1, r.stderr
    assert "Traceback" not in r.stderr
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]
