"""The per-step channel of an isolated component (``cosim.master.isolation_channel``): with a
controller that stays in the parent (``may_ride = False``) the FMU's child is stepped through
shared memory, one byte each way, with the rows of the in-process run; values that are not
floats still arrive (as pickled messages), an error in the child's step names the component,
the time and the reason as in process, a crash says how the child died, a hung step is killed
at ``step_timeout``, and nothing is left in /dev/shm."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from cosim.core.component import PythonComponent
from cosim.core.system import Connection
from cosim.fmi import FMUComponent
from cosim.master.execution import Execution
from cosim.master.isolation import ProcessComponent
from cosim.master.observers import Recorder
from tests.helpers.faulty_fmus import EXIT, HANG, NAN, SEGFAULT, faulty_or_skip


class Staying(PythonComponent):
    """u = -k y, kept in the parent: the FMU's process is called once per step."""

    INPUTS = {"y": 0.0}
    OUTPUTS = {"u": 0.0}
    PARAMETERS = {"k": 2.0}
    may_ride = False

    def step(self, t: float, h: float) -> None:
        self.outputs["u"] = -self.p("k") * self.inputs["y"]


class Mixed(PythonComponent):
    """A source of every kind of value, changing over time: an int, a bool, a string, a float."""

    OUTPUTS = {"n": 0, "on": False, "word": "", "x": 0.0}
    may_ride = False

    def step(self, t: float, h: float) -> None:
        k = round(t * 10.0)   # the step index at 0.1 s steps
        self.outputs.update(n=k // 3, on=k % 4 < 2, word=f"w{k // 5}", x=0.25 * k)


def run(comps: dict, conns: list, variables: list, step: float, stop: float, csv: Path | None = None):
    """(summary, recorded rows, execution); the components terminated."""
    rec = Recorder(csv, variables)
    ex = Execution(comps, conns, step=step, stop_time=stop, algorithm="gauss-seidel",
                   observers=[rec])
    try:
        summary = ex.run()
    finally:
        for c in comps.values():
            c.terminate()
    return summary, rec.array(), ex


def vanderpol_loop(path: Path, plant_wrap):
    plant = plant_wrap(FMUComponent("plant", path))
    comps = {"plant": plant, "gain": Staying("gain")}
    conns = [Connection("plant", "x0", "gain", "y"), Connection("gain", "u", "plant", "u1")]
    return run(comps, conns, [("plant", "x0"), ("plant", "x1"), ("gain", "u")], 1e-2, 2.0) + (plant,)


def shm_entries() -> set[str]:
    """The names in /dev/shm but multiprocessing's semaphores (``sem.mp-*``: other processes on
    the machine, a test run on other workers, make and remove them all the time)."""
    names = os.listdir("/dev/shm") if os.path.isdir("/dev/shm") else []
    return {n for n in names if not n.startswith("sem.")}


def test_the_steps_go_through_shared_memory_with_the_rows_of_in_process(vanderpol_cs_fmu):
    before = shm_entries()
    s_iso, iso, ex, proxy = vanderpol_loop(vanderpol_cs_fmu, ProcessComponent)
    s_ref, ref, _, _ = vanderpol_loop(vanderpol_cs_fmu, lambda c: c)
    s_old, old, _, old_proxy = vanderpol_loop(vanderpol_cs_fmu,
                                              lambda c: ProcessComponent(c, shared_memory=False))
    assert s_iso.error is s_ref.error is s_old.error is None and ex._group is None  # per step
    np.testing.assert_array_equal(iso, ref)
    np.testing.assert_array_equal(old, ref)
    assert ref[-1, 1] != 0.0 and len(ref) == 201
    # every step (and the initial outputs) through the block; pickled: the setup alone
    assert proxy.channel == "shared memory" and proxy.round_trips["shared"] >= 200
    assert proxy.round_trips["pickled"] <= 2
    assert old_proxy.channel == "pickled messages" and old_proxy.round_trips["shared"] == 0
    assert shm_entries() <= before   # nothing left behind


def test_values_that_are_not_floats_still_arrive(all_types_fmu, tmp_path):
    """Ints, Booleans and strings into and out of the FMU (y_T = u_T) alongside a float: the
    results files of the isolated and the in-process run are the same, byte for byte; the
    steps where only the float changed went through the block."""
    outputs, proxies = {}, []
    for mode in ("process", "none"):
        fmu = FMUComponent("a", all_types_fmu)
        plant = ProcessComponent(fmu) if mode == "process" else fmu
        proxies += [plant] if mode == "process" else []
        comps = {"src": Mixed("src"), "a": plant}
        conns = [Connection("src", "n", "a", "u_Int32"), Connection("src", "on", "a", "u_Boolean"),
                 Connection("src", "word", "a", "u_String"), Connection("src", "x", "a", "u_Float64")]
        cols = [("a", "y_Int32"), ("a", "y_Boolean"), ("a", "y_String"), ("a", "y_Float64")]
        s, _, ex = run(comps, conns, cols, 0.1, 3.0, tmp_path / f"{mode}.csv")
        assert s.error is None and ex._group is None
        outputs[mode] = (tmp_path / f"{mode}.csv").read_text()
    assert outputs["process"] == outputs["none"]
    last = outputs["none"].splitlines()[-1].split(",")
    assert last[1:] == ["9", "1", '"w5"', "7.25"]   # the step from k = 29 (t = 2.9 s)
    # of the 30 steps, the 22 where an int, a bool or a string changed went pickled (with the
    # setup), the 8 where only the float did through the block (k = 1, 7, 11, 13, 17, ...)
    trips = proxies[0].round_trips
    assert trips["pickled"] >= 23 and trips["shared"] >= 8


@pytest.fixture(scope="module")
def faulty_fmu(tmp_path_factory):
    return faulty_or_skip(tmp_path_factory)


def faulty_loop(path: Path, parameters: dict, isolated: bool, step_timeout: float | None = None):
    fmu = FMUComponent("plant", path, parameters=parameters)
    plant = ProcessComponent(fmu, step_timeout=step_timeout) if isolated else fmu
    comps = {"plant": plant, "gain": Staying("gain", k=0.5)}
    conns = [Connection("plant", "x", "gain", "y"), Connection("gain", "u", "plant", "u")]
    s, rows, _ = run(comps, conns, [("plant", "x")], 0.1, 2.0)
    return s.error, rows, plant


@pytest.mark.parametrize("parameters, where", [
    ({"max_step": 1e-9}, "step at t = 0 s: fmi2DoStep failed with status 2 (discard)"),  # the child raises
    ({"fault": NAN, "fault_time": 1.0}, "output 'x' is nan"),   # a NaN through the block
])
def test_an_error_in_the_childs_step_names_the_component_time_and_reason(faulty_fmu, parameters,
                                                                         where):
    (iso, rows_iso, proxy), (ref, rows_ref, _) = (faulty_loop(faulty_fmu, parameters, True),
                                                  faulty_loop(faulty_fmu, parameters, False))
    assert (iso.component, iso.time, iso.reason) == (ref.component, ref.time, ref.reason)
    assert where in iso.reason and iso.component == "plant"
    np.testing.assert_array_equal(rows_iso, rows_ref)
    assert proxy.channel == "shared memory" and proxy.round_trips["shared"] >= 2


@pytest.mark.parametrize("fault, how", [(SEGFAULT, "segmentation fault (SIGSEGV)"),
                                        (EXIT, "exited with status 3")])
def test_a_child_dying_in_its_step_is_named_with_how(faulty_fmu, fault, how):
    err, rows, proxy = faulty_loop(faulty_fmu, {"fault": fault, "fault_time": 1.0}, True)
    assert (err.component, err.time, err.reason) == ("plant", 1.0, f"step at t = 1 s: its process died: {how}")
    assert len(rows) == 10 and proxy.round_trips["shared"] >= 10


def test_a_hung_step_is_killed_at_step_timeout_and_nothing_is_left(faulty_fmu):
    before = shm_entries()
    err, rows, proxy = faulty_loop(faulty_fmu, {"fault": HANG, "fault_time": 1.0}, True, 0.5)
    assert (err.component, err.time) == ("plant", 1.0)
    assert "no answer within step_timeout = 0.5 s; its process was killed" in err.reason
    assert proxy.channel == "shared memory" and len(rows) == 10   # t = 0 .. 0.9 s
    assert proxy.round_trips["shared"] >= 10
    assert shm_entries() <= before
