"""The project's cache folders, one helper: ``cache_dir(kind)``.

kind "fmus": FMUs built from this project's sources and unpacked SSP members
(``$COSIM_FMU_CACHE``); "jit": compiled NLP and CasADi function libraries (``$COSIM_JIT_CACHE``);
"worker": the files a sweep ships to its workers (``$COSIM_WORKER_CACHE``).  Without its own
variable a kind lives under ``$COSIM_CACHE`` (default ``~/.cache/cosim``), except "worker",
whose default is the temporary directory's ``cosim-worker-cache`` (workers need no home).
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

#: kind -> the environment variable that names its folder
KIND_VARIABLES = {"fmus": "COSIM_FMU_CACHE", "jit": "COSIM_JIT_CACHE",
                  "worker": "COSIM_WORKER_CACHE"}


def cache_root() -> Path:
    """``$COSIM_CACHE`` or ``~/.cache/cosim``."""
    env = os.environ.get("COSIM_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "cosim"


def cache_dir(kind: str) -> Path:
    """The folder of the cache ``kind`` (not created).  ValueError for an unknown kind."""
    if kind not in KIND_VARIABLES:
        raise ValueError(f"unknown cache kind {kind!r}; choose {', '.join(KIND_VARIABLES)}")
    env = os.environ.get(KIND_VARIABLES[kind])
    if env:
        return Path(env)
    if kind == "worker" and not os.environ.get("COSIM_CACHE"):
        return Path(tempfile.gettempdir()) / "cosim-worker-cache"
    return cache_root() / kind
