"""Many short runs in one process leave resident memory, Python objects and open file descriptors
flat after a warm-up, and no child process behind (psutil).

Plants: the hand-written C FMU (in process and in a child process) and the bundled pythonfmu
pendulum under LQR, in process (``pendulum_lqr`` shortened to 0.2 s).  pythonfmu 0.7 keeps a slave
class and its module alive per ``fmi2Instantiate`` (about 50 KiB per run for the pendulum); the
pendulum is instantiated once and reset between runs (``cosim.fmi.pool``), and the bundled
slaves hold no reference cycle (``cosim.fmus.runtime``), so an old slave and its CasADi functions
are freed at the reset instead of waiting for a full garbage collection.
``python -m pytest -s tests/test_leaks.py`` (and ``-m slow`` for the 1000-run versions) prints
the figures.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import gc
import shutil
import statistics
import tomllib

import pytest

import cosim
from conftest import ROOT
from faulty_fmus import faulty

psutil = pytest.importorskip("psutil")

KIB, MIB = 2 ** 10, 2 ** 20
#: the issue's floor: under 5 MiB over 1000 runs after the warm-up, i.e. 5.1 KiB per run
PER_RUN_BOUND = 5 * MIB / 1000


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


def c_scenario(fmu, isolation):
    return {
        "connections": ["src.value -> pid.measurement", "pid.command -> plant.u"],
        "simulation": {"stop_time": 0.5, "step": 0.01, "algorithm": "gauss-seidel"},
        "components": {
            "src": {"source": "sine"},
            "pid": {"controller": "pid", "parameters": {"kp": 1.0, "ki": 0.5}},
            "plant": {"fmu": str(fmu), "isolation": isolation},
        },
        "metrics": {"peak": {"kind": "max_abs", "signal": "plant.x"}},
    }


def pendulum_scenario():
    """scenarios/pendulum_lqr.toml (bundled pythonfmu plant + LQR), 0.2 s, in process."""
    sc = tomllib.loads((ROOT / "scenarios" / "pendulum_lqr.toml").read_text())
    sc["simulation"]["stop_time"] = 0.2
    sc["components"]["plant"]["isolation"] = "none"
    return sc


def measure(sc, runs, out, warm_up, every=None):
    """Run ``runs`` times; marks (run, rss, fds, children, gc objects, heap in use) at the end of
    the warm-up, every ``every`` runs after it, and at the end."""
    proc = psutil.Process()
    every = every or runs
    marks = []
    for i in range(1, runs + 1):
        r = cosim.run(sc, out=out / str(i % 3), plots=False)
        assert r.ok, r.error
        if i == warm_up or (i > warm_up and ((i - warm_up) % every == 0 or i == runs)):
            gc.collect()
            marks.append((i, proc.memory_info().rss, proc.num_fds(), len(proc.children()),
                          len(gc.get_objects()), heap_in_use()))
    return marks


def report(label, marks):
    (i0, rss0, fds0, _, obj0, heap0), (i1, rss1, fds1, _, obj1, heap1) = marks[0], marks[-1]
    heap = "" if heap0 is None else f", C heap in use {(heap1 - heap0) / KIB:+.0f} KiB"
    print(f"\n{label}: runs {i0} -> {i1}: resident set {rss0 / MIB:.1f} -> {rss1 / MIB:.1f} MiB "
          f"({(rss1 - rss0) / (i1 - i0) / KIB:.2f} KiB per run){heap}, Python objects {obj0} -> "
          f"{obj1}, open fds {fds0} -> {fds1}")


def check_heap(marks, bound=MIB):
    """The memory handed out and not returned grows less than ``bound`` (glibc only)."""
    heap0, heap1 = marks[0][-1], marks[-1][-1]
    if heap0 is not None:
        assert heap1 - heap0 < bound, f"C heap in use grew by {(heap1 - heap0) / MIB:.2f} MiB"


def window_growth(marks):
    """Median resident-set growth per run over the windows between marks (B): a leak grows in
    every window, a one-off heap extension (the allocator taking a new arena) in one."""
    return statistics.median((b[1] - a[1]) / (b[0] - a[0]) for a, b in zip(marks, marks[1:]))


def test_pendulum_runs_in_process_keep_memory_flat(tmp_path):
    marks = measure(pendulum_scenario(), 150, tmp_path, warm_up=30, every=20)
    report("pendulum_lqr in process", marks)
    print(f"median growth per 20-run window: {window_growth(marks) / KIB:.2f} KiB per run")
    (_, _, fds0, kids0, obj0, _), (_, _, fds1, kids1, obj1, _) = marks[0], marks[-1]
    assert fds1 == fds0 and kids1 == kids0  # no descriptor, no child process left behind
    assert obj1 - obj0 < 100, f"{obj1 - obj0} Python objects more after 120 runs"  # was 57 per run
    check_heap(marks)  # was about 50 KiB per run: 6 MiB
    assert window_growth(marks) < PER_RUN_BOUND


@pytest.mark.slow
def test_1000_pendulum_runs_in_process_grow_under_5_mib(tmp_path):
    marks = measure(pendulum_scenario(), 1000, tmp_path, warm_up=50)
    report("pendulum_lqr in process", marks)
    (_, rss0, fds0, kids0, obj0, _), (_, rss1, fds1, kids1, obj1, _) = marks
    assert fds1 == fds0 and kids1 == kids0  # no descriptor, no child process left behind
    assert obj1 - obj0 < 100
    check_heap(marks)
    assert rss1 - rss0 < 5 * MIB, f"resident set grew by {(rss1 - rss0) / MIB:.2f} MiB"


@pytest.mark.slow
@pytest.mark.parametrize("isolation, runs", [("none", 1000), ("process", 150)])
def test_many_c_fmu_runs_keep_memory_and_descriptors_flat(tmp_path, isolation, runs):
    fmu = faulty(tmp_path / "fmu")
    shutil.rmtree(tmp_path / "fmu" / "faulty")
    marks = measure(c_scenario(fmu, isolation), runs, tmp_path, warm_up=50)
    report(f"C FMU, isolation {isolation}", marks)
    (_, rss0, fds0, kids0, _, _), (_, rss1, fds1, kids1, _, _) = marks
    assert fds1 == fds0 and kids1 == kids0  # no descriptor, no child process left behind
    check_heap(marks)
    assert rss1 - rss0 < 5 * MIB, f"resident set grew by {(rss1 - rss0) / MIB:.2f} MiB"
