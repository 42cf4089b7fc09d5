"""A run of isolated FMUs only is taken whole in one child process (``cosim.master.isolation_group``):
its rows must be those of the in-process run and of a hand-written fmpy loop, bit for bit, and a
crash of one FMU among several must still name that FMU, the time, the reason, and keep the rows
before it (checked against the faulty FMU's exact solution x = exp(-t))."""
from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from cosim.core.system import Connection, Event
from cosim.fmi import FMUComponent
from cosim.master.execution import Execution
from cosim.master.isolation import ProcessComponent
from cosim.master.observers import Recorder
from tests.helpers import c_fmus, run_cli
from tests.helpers.faulty_fmus import SEGFAULT, faulty
from tests.master.test_lean_master import H, fmpy_ring

N = 10


@pytest.fixture(scope="module")
def ring_fmus(tmp_path_factory):
    dest = tmp_path_factory.mktemp("ring")
    try:
        return [c_fmus.vanderpol_cs(dest, identifier=f"vdp{i}") for i in range(N)]
    except c_fmus.GccMissing as exc:
        pytest.skip(str(exc))


def ring(paths, steps, isolated: bool, events=()):
    """(rows, execution) of the jacobi ring of ``paths`` (one FMU: no connections)."""
    names = [f"fmu{i}" for i in range(len(paths))]
    comps = {n: FMUComponent(n, p) for n, p in zip(names, paths)}
    if isolated:
        comps = {n: ProcessComponent(c) for n, c in comps.items()}
    conns = []
    if len(paths) > 1:
        for i, n in enumerate(names):
            conns += [Connection(names[i - 1], "x0", n, "u0"), Connection(names[i - 1], "x1", n, "u1")]
    rec = Recorder(None, [(n, v) for n in names for v in ("x0", "x1")])
    ex = Execution(comps, conns, step=H, stop_time=steps * H, algorithm="jacobi", events=events,
                   observers=[rec])
    summary = ex.run()
    assert summary.error is None, summary.error
    return rec.array(), ex


def test_isolated_ring_is_one_child_with_the_rows_of_in_process_and_of_fmpy(ring_fmus):
    """10 000 rows pass the shared ring (8192 rows) more than once: still every bit equal."""
    steps = 10_000
    isolated, ex = ring(ring_fmus, steps, isolated=True)
    assert ex._group is not None  # taken whole in one child, not one child per FMU
    in_process, ex_none = ring(ring_fmus, steps, isolated=False)
    assert ex_none._group is None
    ref = fmpy_ring(ring_fmus, steps)
    assert isolated.shape == ref.shape == (steps + 1, 1 + 2 * N)
    np.testing.assert_array_equal(isolated, in_process)
    np.testing.assert_allclose(isolated, ref, rtol=0, atol=1e-12)
    assert np.ptp(isolated[:, 1]) > 1.0  # the oscillators move


def test_an_event_reaches_an_fmu_of_the_child_at_its_step(ring_fmus):
    """The scenario's events are applied in the child at the same communication point."""
    isolated, ex = ring(ring_fmus[:1], 200, isolated=True, events=[Event(0.1, "fmu0", "u1", 3.0)])
    assert ex._group is not None
    np.testing.assert_array_equal(isolated, fmpy_ring(ring_fmus[:1], 200, events=[(100, 0, "u1", 3.0)]))


def test_cosim_run_of_a_path_fmu_by_default_matches_in_process_and_fmpy(ring_fmus, tmp_path):
    """``cosim run`` as a user runs it (an FMU by path: isolated by default) writes the rows of
    ``isolation = "none"`` and of the bare fmpy loop."""
    steps = 2000
    tables = {}
    for mode in ("default", "none"):
        extra = "" if mode == "default" else 'isolation = "none"\n'
        p = tmp_path / f"{mode}.toml"
        p.write_text(f"[simulation]\nstop_time = {steps * H}\nstep = {H}\n"
                     f'[components.vdp]\nfmu = "{ring_fmus[0]}"\n{extra}')
        r = run_cli("run", str(p), "--out", str(tmp_path / mode), "--no-plots", "--quiet")
        assert r.returncode == 0, r.stderr
        with open(tmp_path / mode / "results.csv", newline="") as fh:
            tables[mode] = np.array([[float(x) for x in row] for row in list(csv.reader(fh))[1:]])
    np.testing.assert_array_equal(tables["default"], tables["none"])
    np.testing.assert_allclose(tables["default"], fmpy_ring(ring_fmus[:1], steps), rtol=0, atol=1e-12)


def test_a_crash_among_several_isolated_fmus_names_the_one_that_crashed(tmp_path):
    try:
        fmu = faulty(tmp_path / "fmu")
    except RuntimeError as exc:  # gcc missing
        pytest.skip(str(exc))
    comps = {"ok": FMUComponent("ok", fmu, parameters={"fault": 0}),
             "plant": FMUComponent("plant", fmu, parameters={"fault": SEGFAULT, "fault_time": 1.0})}
    comps = {n: ProcessComponent(c) for n, c in comps.items()}
    rec = Recorder(None, [("ok", "x"), ("plant", "x")])
    ex = Execution(comps, [], step=0.1, stop_time=3.0, observers=[rec])
    summary = ex.run()
    assert ex._group is not None
    err = summary.error
    assert err is not None and err.component == "plant" and err.time == pytest.approx(1.0)
    assert "its process died: segmentation fault (SIGSEGV)" in str(err)
    rows = rec.array()
    assert rows[:, 0] == pytest.approx([0.1 * k for k in range(10)])
    for col in (1, 2):
        assert rows[:, col] == pytest.approx([math.exp(-t) for t in rows[:, 0]], rel=1e-12)
    assert summary.steps == 10 and summary.end_time == pytest.approx(1.0)
