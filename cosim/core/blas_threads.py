"""The thread count of every OpenBLAS loaded in this process (numpy's, scipy's, CasADi's IPOPT),
set at run time, for results that do not depend on OMP_NUM_THREADS.

A multi-threaded BLAS splits its sums between threads, so the rounding (and, after an iterative
solver amplifies it, the iterates and the iteration count) depends on the thread count.
``OMP_NUM_THREADS`` / ``OPENBLAS_NUM_THREADS`` are read only when a library loads; this calls
each loaded OpenBLAS's ``openblas_set_num_threads`` (any of its symbol spellings) instead.
Linux only (the loaded libraries are read from /proc/self/maps); elsewhere a no-op.

    with blas_threads(1) as info: ...     # info: {library file name: (threads before, core)}
"""
from __future__ import annotations

import contextlib
import ctypes
from pathlib import Path

_PREFIXES = ("openblas", "scipy_openblas")
_SUFFIXES = ("", "64_")


def _loaded_openblas() -> list[str]:
    maps = Path("/proc/self/maps")
    if not maps.exists():
        return []
    return sorted({ln.split()[-1] for ln in maps.read_text().splitlines()
                   if "openblas" in ln.rsplit("/", 1)[-1].lower() and ".so" in ln})


def _symbol(lib, verb: str):
    for pre in _PREFIXES:
        for suf in _SUFFIXES:
            fn = getattr(lib, f"{pre}_{verb}{suf}", None)
            if fn is not None:
                return fn
    return None


def set_blas_threads(n: int) -> dict:
    """Set every loaded OpenBLAS to n threads; returns {library: (threads before, core name)}."""
    before = {}
    for path in _loaded_openblas():
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        get, put, core = (_symbol(lib, v) for v in ("get_num_threads", "set_num_threads",
                                                     "get_corename"))
        if put is None:
            continue
        name = ""
        if core is not None:
            core.restype = ctypes.c_char_p
            name = (core() or b"").decode()
        before[Path(path).name] = (int(get()) if get is not None else -1, name)
        put(int(n))
    return before


@contextlib.contextmanager
def blas_threads(n: int = 1):
    """Context: every loaded OpenBLAS at n threads (also those loaded inside: call
    ``set_blas_threads`` again after loading a solver plugin), restored on exit."""
    before = set_blas_threads(n)
    try:
        yield before
    finally:
        for path in _loaded_openblas():
            name = Path(path).name
            if name in before and before[name][0] > 0:
                put = _symbol(ctypes.CDLL(path), "set_num_threads")
                if put is not None:
                    put(before[name][0])
