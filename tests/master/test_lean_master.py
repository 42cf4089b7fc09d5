"""The lean master path (direct FMI calls, inputs written when they change, compiled routes, the
block-writing recorder) against hand-written fmpy loops making the FMI calls themselves, and the
recorder's file contract (whole rows, on disk within the flush interval)."""
from __future__ import annotations

import csv

import numpy as np
import pytest

from cosim.core.component import PythonComponent
from cosim.core.system import Connection, Event
from cosim.fmi import FMUComponent
from cosim.master.execution import Execution
from cosim.master.observers import Recorder
from tests.helpers import c_fmus

H = 1e-3
N = 10  # FMUs in the ring


@pytest.fixture(scope="module")
def ring_fmus(tmp_path_factory):
    dest = tmp_path_factory.mktemp("ring")
    try:
        return [c_fmus.vanderpol_cs(dest, identifier=f"vdp{i}") for i in range(N)]
    except c_fmus.GccMissing as exc:
        pytest.skip(str(exc))


def fmpy_ring(paths, steps, events=()):
    """Jacobi ring by hand in fmpy: read every output, set every input, step every FMU.
    events: (step index, FMU index, input, value) set on an otherwise unconnected input."""
    slaves = [c_fmus.fmpy_cs_slave(p, f"fmu{i}") for i, p in enumerate(paths)]
    ring = len(paths) > 1
    rows = []
    for k in range(steps + 1):
        outs = [fmu.getReal([vr["x0"], vr["x1"]]) for fmu, vr in slaves]
        rows.append([k * H] + [x for o in outs for x in o])
        if k == steps:
            break
        for step, i, name, value in events:
            if step == k:
                slaves[i][0].setReal([slaves[i][1][name]], [value])
        for i, (fmu, vr) in enumerate(slaves):
            if ring:
                fmu.setReal([vr["u0"], vr["u1"]], outs[i - 1])
            fmu.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
    for fmu, _ in slaves:
        fmu.terminate()
        fmu.freeInstance()
    return np.array(rows)


def cosim_ring(paths, steps, events=(), path=None, flush_s=1.0):
    comps = {f"fmu{i}": FMUComponent(f"fmu{i}", p) for i, p in enumerate(paths)}
    names = list(comps)
    conns = []
    if len(paths) > 1:
        for i, n in enumerate(names):
            conns += [Connection(names[i - 1], "x0", n, "u0"), Connection(names[i - 1], "x1", n, "u1")]
    rec = Recorder(path, [(n, v) for n in names for v in ("x0", "x1")], flush_s=flush_s)
    ex = Execution(comps, conns, step=H, stop_time=steps * H, algorithm="jacobi", events=events,
                   observers=[rec])
    summary = ex.run()
    assert summary.error is None, summary.error
    return rec.array()


def test_ring_of_ten_fmus_matches_a_hand_written_fmpy_loop_exactly(ring_fmus):
    """Same FMI calls in the same order: the same numbers, to the last bit."""
    ours, ref = cosim_ring(ring_fmus, 300), fmpy_ring(ring_fmus, 300)
    assert ours.shape == ref.shape == (301, 1 + 2 * N)
    np.testing.assert_array_equal(ours, ref)
    assert np.ptp(ours[:, 1]) > 0.05  # the oscillators move (x0 from 2 over 0.3 s)


def test_unconnected_input_set_by_an_event_reaches_the_fmu_once_and_stays(ring_fmus):
    """Inputs are written only when they change: an event's value must still reach the FMU at its
    step and hold afterwards, as the hand-written loop that sets it once."""
    events = [Event(0.1, "fmu0", "u1", 3.0)]
    ours = cosim_ring(ring_fmus[:1], 200, events=events)
    ref = fmpy_ring(ring_fmus[:1], 200, events=[(100, 0, "u1", 3.0)])
    np.testing.assert_array_equal(ours, ref)
    free = fmpy_ring(ring_fmus[:1], 200)
    assert np.abs(ours[-1, 2] - free[-1, 2]) > 1e-3  # the input changed the trajectory


class FileWatcher(PythonComponent):
    """Reads results.csv at every step: the file must always end in a whole row."""

    OUTPUTS = {"rows_seen": 0.0}
    PARAMETERS = {"path": ""}

    def step(self, t, h):
        text = open(self.p("path"), newline="").read()
        assert text.endswith("\n"), f"torn row at t = {t}: {text[-40:]!r}"
        rows = list(csv.reader(text.splitlines()))
        assert len({len(r) for r in rows}) == 1, "rows of different lengths"
        self.outputs["rows_seen"] = float(len(rows) - 1)


def test_recorder_writes_whole_rows_within_the_flush_interval(tmp_path):
    """flush_s = 0: every row is on disk before the next step (the watcher sees them all);
    the final file is every row, parsed back to the same numbers."""
    path = tmp_path / "results.csv"
    watcher = FileWatcher("watch", path=str(path))
    rec = Recorder(path, [("watch", "rows_seen")], flush_s=0.0)
    Execution({"watch": watcher}, [], step=0.1, stop_time=2.0, observers=[rec]).run()
    a = rec.array()
    # at the step from t_k the rows of t_0 .. t_{k-1} are on disk (row k is recorded after it)
    np.testing.assert_array_equal(a[:-1, 1], np.arange(20))
    on_disk = np.loadtxt(path, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(on_disk, a)


def test_recorder_holds_rows_until_the_interval_then_writes_all(tmp_path):
    path = tmp_path / "results.csv"
    watcher = FileWatcher("watch", path=str(path))
    rec = Recorder(path, [("watch", "rows_seen")], flush_s=3600.0)
    Execution({"watch": watcher}, [], step=0.1, stop_time=1.0, observers=[rec]).run()
    assert rec.array()[:, 1].max() == 0.0  # only the header was on disk during the run
    assert len(np.loadtxt(path, delimiter=",", skiprows=1)) == 11


class Big(PythonComponent):
    """Two huge finite outputs whose sum overflows: finite, so the run must not fail."""

    OUTPUTS = {"a": 1e308, "b": 1e308}

    def step(self, t, h):
        pass


def test_outputs_whose_sum_overflows_are_still_finite():
    summary = Execution({"big": Big("big")}, [], step=0.1, stop_time=0.5).run()
    assert summary.error is None


class Mixed(PythonComponent):
    """Outputs of every kind a Python component may publish, and an input fed by the ring."""

    INPUTS = {"x": 0.0}
    OUTPUTS = {"count": 0, "flag": False, "label": "a,b", "scaled": 0.0, "big": 2**70}

    def step(self, t, h):
        n = self.outputs["count"] + 1
        self.outputs.update(count=n, flag=n % 2 == 0, label=f'say "{n}"',
                            scaled=np.float64(self.inputs["x"]) * 3.0, big=2**70 + n)


def test_float_blocks_write_the_same_file_as_the_value_by_value_path(ring_fmus, tmp_path):
    """The recorder's float path (FMU outputs declared floats, kept as float64 blocks) writes
    results.csv byte for byte as the path that checks every value's type (the same FMUs with
    no output declared a float), beside integer, Boolean, text, numpy and beyond-64-bit columns
    and a recorded input; the file parses back to the recorder's arrays."""
    files = []
    for declared in (True, False):
        comps = {f"fmu{i}": FMUComponent(f"fmu{i}", p) for i, p in enumerate(ring_fmus[:2])}
        if not declared:
            for c in comps.values():
                c.float_outputs = frozenset()
        comps["mix"] = Mixed("mix")
        conns = [Connection("fmu0", "x0", "fmu1", "u0"), Connection("fmu1", "x1", "fmu0", "u0"),
                 Connection("fmu1", "x0", "mix", "x")]
        variables = [("fmu0", "x0"), ("mix", "count"), ("fmu1", "x1"), ("mix", "flag"),
                     ("mix", "label"), ("fmu1", "u0"), ("mix", "scaled"), ("mix", "big"),
                     ("mix", "x"), ("fmu0", "x1")]
        path = tmp_path / f"declared_{declared}.csv"
        rec = Recorder(path, variables, flush_s=3600.0)
        rec.WRITE_ROWS = 64  # several blocks in 300 rows
        ex = Execution(comps, conns, step=H, stop_time=300 * H, algorithm="jacobi", observers=[rec])
        assert ex.run().error is None
        files.append((path.read_bytes(), rec.array()))
    (fast, a_fast), (slow, a_slow) = files
    assert fast == slow
    np.testing.assert_array_equal(a_fast, a_slow)
    rows = list(csv.reader(fast.decode().splitlines()))
    assert len(rows) == 302 and rows[2][2] == "2" and rows[2][4] == "1" and rows[2][5] == 'say "2"'
    assert rows[2][8] == str(2**70 + 2)  # every digit
    numeric = [0, 1, 2, 3, 6, 7, 9, 10]
    np.testing.assert_array_equal(np.array([[float(r[j]) for j in numeric] for r in rows[1:]]),
                                  a_fast[:, numeric])
