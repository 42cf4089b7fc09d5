"""Many short runs in one process leave resident memory, the C heap, Python objects and open file
descriptors flat after a warm-up, and no child process behind (psutil); the criterion
(``memory_growth.failures``: Theil-Sen slope per run after discounting one step, and total growth
under 5 MiB) flags an injected leak and lets a one-off step pass.

Plants: the hand-written C FMU (in process and in a child process) and the bundled pythonfmu
pendulum under LQR, in process (``pendulum_lqr`` shortened to 0.2 s).  pythonfmu 0.7 keeps a slave
class and its module alive per ``fmi2Instantiate`` (about 50 KiB per run for the pendulum); the
pendulum is instantiated once and reset between runs (``cosim.fmi.pool``), and the bundled
slaves hold no reference cycle (``cosim.fmus.runtime``), so an old slave and its CasADi functions
are freed at the reset instead of waiting for a full garbage collection.
``python -m pytest -s tests/run/test_leaks.py`` (and ``-m slow`` for the 1000-run versions) prints
the figures.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import shutil
import tomllib

import pytest

from tests.helpers import ROOT
from tests.helpers.faulty_fmus import faulty

psutil = pytest.importorskip("psutil")

from tests.helpers.memory_growth import (  # noqa: E402
    HEAP_SLOPE_BOUND,
    KIB,
    MIB,
    failures,
    growth,
    heap_in_use,
    measure,
    report,
    steady_slope,
)


def c_scenario(fmu, isolation, stop_time=0.5):
    """The C FMU under a PID fed by a sine, ``stop_time`` s at 0.01 s."""
    return {
        "connections": ["src.value -> pid.measurement", "pid.command -> plant.u"],
        "simulation": {"stop_time": stop_time, "step": 0.01, "algorithm": "gauss-seidel"},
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


def check(label, marks):
    g = growth(marks)
    print("\n" + report(label, g))
    assert not failures(g), failures(g)
    return g


def c_fmu(tmp_path):
    fmu = faulty(tmp_path / "fmu")
    shutil.rmtree(tmp_path / "fmu" / "faulty")
    return fmu


def test_pendulum_runs_in_process_keep_memory_flat(tmp_path):
    # was about 50 KiB per run (6 MiB) and 57 Python objects per run before cosim.fmi.pool
    check("pendulum_lqr in process", measure(pendulum_scenario(), 100, tmp_path, warm_up=20,
                                             every=8))


@pytest.mark.slow
def test_1000_pendulum_runs_in_process_grow_under_5_mib(tmp_path):
    check("pendulum_lqr in process", measure(pendulum_scenario(), 1000, tmp_path, warm_up=50,
                                             every=25))


@pytest.mark.slow
@pytest.mark.parametrize("isolation, runs", [("none", 1000), ("process", 150)])
def test_many_c_fmu_runs_keep_memory_and_descriptors_flat(tmp_path, isolation, runs):
    sc = c_scenario(c_fmu(tmp_path), isolation)
    check(f"C FMU, isolation {isolation}",
          measure(sc, runs, tmp_path, warm_up=50, every=25 if runs > 500 else 10))


def _libc():
    libc = ctypes.CDLL(ctypes.util.find_library("c"))
    libc.malloc.restype, libc.malloc.argtypes = ctypes.c_void_p, [ctypes.c_size_t]
    libc.free.argtypes = [ctypes.c_void_p]
    return libc


needs_glibc = pytest.mark.skipif(heap_in_use() is None, reason="reads the C heap from glibc")
LEAK = 2 * KIB  # per run: under the resident-set slope bound (5.1 KiB), over the heap's (1.0 KiB)


@needs_glibc
@pytest.mark.parametrize("kind", ["malloc", "python"])
def test_the_criterion_flags_a_leak_of_2_kib_per_run(tmp_path, kind):
    """The C FMU's runs in process, each followed by a 2 KiB block kept for ever: malloc'd and
    written through ctypes, or a Python bytes object appended to a list.  The same criterion
    the leak tests use must flag it, and measure the injected rate."""
    libc, kept = _libc(), []

    def leak(i):
        if kind == "malloc":
            p = libc.malloc(LEAK)
            ctypes.memset(p, 1, LEAK)
            kept.append(p)
        else:
            kept.append(bytes([i % 256]) * LEAK)

    try:
        g = growth(measure(c_scenario(c_fmu(tmp_path), "none", 0.1), 40, tmp_path, warm_up=10,
                           every=5, after_run=leak))
    finally:
        if kind == "malloc":
            for p in kept:
                libc.free(p)
    print("\n" + report(f"C FMU with a {kind} leak of 2 KiB per run", g))
    problems = failures(g)
    assert any(p.startswith("C heap in use grows") for p in problems), problems
    assert g.heap_slope == pytest.approx(LEAK, rel=0.25)  # the injected rate


@needs_glibc
def test_the_criterion_lets_a_one_off_step_pass(tmp_path):
    """The same runs with one 3 MiB block taken and written once, at run 25 (like CPython's
    interned-string table doubling, +1.83 MiB net, in the C FMU's 1000 runs after the
    pendulum's): flat."""
    libc, kept = _libc(), []
    step = 3 * MIB

    def once(i):
        if i == 25:
            kept.append(libc.malloc(step))
            ctypes.memset(kept[0], 1, step)

    try:
        marks = measure(c_scenario(c_fmu(tmp_path), "none", 0.1), 40, tmp_path, warm_up=10, every=5,
                        after_run=once)
    finally:
        for p in kept:
            libc.free(p)
    g = check("C FMU with a one-off 3 MiB step", marks)
    assert g.heap[1] - g.heap[0] > 0.9 * step  # the step is in the figures the criterion judged
    # a straight Theil-Sen fit through the step would call it a leak
    assert steady_slope([m.run for m in marks], [m.heap for m in marks], steps=0) > HEAP_SLOPE_BOUND


def test_the_criterion_counts_python_objects_by_their_steady_slope(tmp_path):
    """One small list kept per run (a registry or cache that grows with every run) fails the
    object slope; 2000 objects made once, at run 25 (a cache filled on first use), pass.  (A
    dict of plain numbers would not do: CPython leaves it untracked by the collector.)"""
    kept = []

    def leak(i):
        kept.append([i])

    def once(i):
        if i == 25:
            kept.extend([{"k": k}] for k in range(2000))

    sc = c_scenario(c_fmu(tmp_path), "none", 0.1)
    g = growth(measure(sc, 40, tmp_path, warm_up=10, every=5, after_run=leak))
    print("\n" + report("C FMU keeping a list per run", g))
    assert any(p.startswith("Python objects grow") for p in failures(g)), failures(g)
    assert g.objects_slope >= 1.0  # the kept list, and one mark every five runs
    kept.clear()
    g = check("C FMU with 2000 objects made once", measure(sc, 40, tmp_path, warm_up=10,
                                                            every=5, after_run=once))
    assert g.objects[1] - g.objects[0] >= 2000
