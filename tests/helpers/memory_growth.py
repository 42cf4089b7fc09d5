"""Memory growth over many runs in one process, and the criterion the leak tests judge it by.

``measure`` runs a scenario many times and marks, every few runs after a warm-up, the resident set
(psutil), the C heap in use (glibc ``mallinfo2``), the Python objects the collector tracks, the
open file descriptors and the child processes.  ``failures`` says what grew too much:

- steady growth, the Theil-Sen slope (``scipy.stats.theilslopes``) of the resident set and of the
  heap in use over the marks, after discounting the largest increment between two marks: a leak
  grows in every window, while a one-off step (CPython's interned-string table doubling, the
  allocator taking a new arena) falls in one window, which a straight-line fit through the step
  would spread over the whole run;
- total growth from the first mark to the last, under the issue's floor (5 MiB), the step
  included;
- Python objects the collector tracks: the same steady slope (under 0.5 a run; a leak of one
  object per run fails) and under 5000 more in all (a cache filled once, at some run, is a step);
  descriptors and children (none more).
"""
from __future__ import annotations

import ctypes
import ctypes.util
import gc
from dataclasses import dataclass

import numpy as np
import psutil
from scipy.stats import theilslopes

import cosim

KIB, MIB = 2 ** 10, 2 ** 20
#: the issue's floor: under 5 MiB over 1000 runs after the warm-up
TOTAL_BOUND = 5 * MIB
#: steady resident-set growth allowed per run: the floor spread over 1000 runs (5.1 KiB)
RSS_SLOPE_BOUND = TOTAL_BOUND / 1000
#: steady C-heap growth allowed per run (1.0 KiB): memory handed out and never returned
HEAP_SLOPE_BOUND = MIB / 1000
#: steady growth of the Python objects the collector tracks, per run (the marks themselves add
#: one per mark)
OBJECT_SLOPE_BOUND = 0.5
#: more Python objects at the last mark than at the first, a one-off step included
OBJECT_BOUND = 5000


class _MallInfo2(ctypes.Structure):
    _fields_ = [(n, ctypes.c_size_t) for n in ("arena", "ordblks", "smblks", "hblks", "hblkhd",
                                                "usmblks", "fsmblks", "uordblks", "fordblks",
                                                "keepcost")]


def heap_in_use() -> int | None:
    """Bytes the C allocator has handed out and not had back (glibc ``mallinfo2``: uordblks +
    hblkhd), None elsewhere: unlike the resident set it does not count freed memory the
    allocator keeps."""
    try:
        f = ctypes.CDLL(ctypes.util.find_library("c")).mallinfo2
    except (AttributeError, OSError, TypeError):
        return None
    f.restype = _MallInfo2
    m = f()
    return m.uordblks + m.hblkhd


@dataclass(frozen=True)
class Mark:
    run: int
    rss: int  #: resident set (B)
    heap: int | None  #: C heap in use (B), None off glibc
    objects: int  #: objects tracked by the garbage collector
    fds: int
    children: int


def mark(run: int) -> Mark:
    """The process's figures now, after a full garbage collection."""
    gc.collect()
    proc = psutil.Process()
    return Mark(run, proc.memory_info().rss, heap_in_use(), len(gc.get_objects()), proc.num_fds(),
                len(proc.children()))


def measure(sc, runs, out, warm_up, every, after_run=None) -> list[Mark]:
    """Run ``sc`` ``runs`` times (results in ``out``); a mark at the end of the warm-up, every
    ``every`` runs after it and at the end.  ``after_run(i)`` is called after run ``i``."""
    marks = []
    for i in range(1, runs + 1):
        r = cosim.run(sc, out=out / str(i % 3), plots=False, force=True)
        assert r.ok, r.error
        if after_run is not None:
            after_run(i)
        if i == warm_up or (i > warm_up and ((i - warm_up) % every == 0 or i == runs)):
            marks.append(mark(i))
    return marks


def steady_slope(runs, values, steps: int = 1) -> float:
    """Per-run growth of ``values`` over ``runs`` (B per run): the Theil-Sen slope after the
    ``steps`` largest positive increments between consecutive marks are taken out (the later
    values lowered by them)."""
    y = np.asarray(values, dtype=float)
    d = np.diff(y)
    for k in np.argsort(d)[::-1][:steps]:
        if d[k] > 0:
            y[k + 1:] -= d[k]
    return float(theilslopes(y, np.asarray(runs, dtype=float))[0])


def largest_step(runs, values) -> tuple[int, int, int]:
    """(increment, first run, last run) of the largest increment between consecutive marks."""
    d = np.diff(np.asarray(values, dtype=np.int64))
    k = int(np.argmax(d))
    return int(d[k]), int(runs[k]), int(runs[k + 1])


@dataclass(frozen=True)
class Growth:
    runs: tuple[int, int]
    rss: tuple[int, int]
    rss_slope: float  #: B per run
    heap: tuple[int, int] | None
    heap_slope: float | None  #: B per run
    objects: tuple[int, int]
    fds: tuple[int, int]
    children: tuple[int, int]
    heap_step: tuple[int, int, int] | None = None  #: ``largest_step`` of the heap in use
    objects_slope: float = 0.0  #: objects per run, after the largest step


def growth(marks: list[Mark]) -> Growth:
    """First and last figures, and the steady slopes of the resident set and the heap in use."""
    a, b = marks[0], marks[-1]
    runs = [m.run for m in marks]
    has_heap = a.heap is not None
    return Growth((a.run, b.run), (a.rss, b.rss), steady_slope(runs, [m.rss for m in marks]),
                  (a.heap, b.heap) if has_heap else None,
                  steady_slope(runs, [m.heap for m in marks]) if has_heap else None,
                  (a.objects, b.objects), (a.fds, b.fds), (a.children, b.children),
                  largest_step(runs, [m.heap for m in marks]) if has_heap else None,
                  steady_slope(runs, [m.objects for m in marks]))


def failures(g: Growth, objects: int = OBJECT_BOUND) -> list[str]:
    """What grew beyond its bound (empty: memory, objects and descriptors are flat)."""
    out = []
    if g.rss_slope >= RSS_SLOPE_BOUND:
        out.append(f"resident set grows {g.rss_slope / KIB:.2f} KiB per run "
                   f"(bound {RSS_SLOPE_BOUND / KIB:.2f})")
    if g.rss[1] - g.rss[0] >= TOTAL_BOUND:
        out.append(f"resident set grew by {(g.rss[1] - g.rss[0]) / MIB:.2f} MiB (bound 5)")
    if g.heap is not None:
        if g.heap_slope >= HEAP_SLOPE_BOUND:
            out.append(f"C heap in use grows {g.heap_slope / KIB:.2f} KiB per run "
                       f"(bound {HEAP_SLOPE_BOUND / KIB:.2f})")
        if g.heap[1] - g.heap[0] >= TOTAL_BOUND:
            out.append(f"C heap in use grew by {(g.heap[1] - g.heap[0]) / MIB:.2f} MiB (bound 5)")
    if g.objects_slope >= OBJECT_SLOPE_BOUND:
        out.append(f"Python objects grow {g.objects_slope:.2f} per run "
                   f"(bound {OBJECT_SLOPE_BOUND})")
    if g.objects[1] - g.objects[0] >= objects:
        out.append(f"{g.objects[1] - g.objects[0]} Python objects more (bound {objects})")
    if g.fds[1] != g.fds[0] or g.children[1] != g.children[0]:
        out.append(f"open descriptors {g.fds[0]} -> {g.fds[1]}, "
                   f"children {g.children[0]} -> {g.children[1]}")
    return out


def report(label: str, g: Growth) -> str:
    """One line of figures (printed by the tests under ``-s``)."""
    heap = "" if g.heap is None else (
        f"; C heap in use {(g.heap[1] - g.heap[0]) / KIB:+.0f} KiB, "
        f"slope {g.heap_slope / KIB:+.3f} KiB/run, largest step {g.heap_step[0] / KIB:+.0f} KiB "
        f"in runs {g.heap_step[1]}-{g.heap_step[2]}")
    return (f"{label}: runs {g.runs[0]} -> {g.runs[1]}: resident set {g.rss[0] / MIB:.1f} -> "
            f"{g.rss[1] / MIB:.1f} MiB ({(g.rss[1] - g.rss[0]) / MIB:+.2f} MiB), slope "
            f"{g.rss_slope / KIB:+.3f} KiB/run{heap}; Python objects {g.objects[0]} -> "
            f"{g.objects[1]} (slope {g.objects_slope:+.3f}/run), open fds {g.fds[0]} -> {g.fds[1]}")
