"""The generated loop of an FMU-only system (``cosim.master.fused_loop``) against the general master loop
(the same execution with component timing, which takes the general path) and against a
hand-written fmpy ring: the same rows bit for bit, the same errors (component, time, reason), the
same end on an FMU's termination request."""
from __future__ import annotations

import numpy as np
import pytest

from cosim.core.system import Connection
from cosim.fmi import FMUComponent
from cosim.master.execution import Execution
from cosim.master.observers import Recorder
from tests.helpers import c_fmus
from tests.helpers.c_fmus import stopper_fmu  # noqa: F401  (fixture)
from tests.helpers.faulty_fmus import NAN, faulty_or_skip
from tests.master.test_lean_master import fmpy_ring

H = 1e-3


@pytest.fixture(scope="module")
def ring3(tmp_path_factory):
    dest = tmp_path_factory.mktemp("ring3")
    try:
        return [c_fmus.vanderpol_cs(dest, identifier=f"vdp{i}") for i in range(3)]
    except c_fmus.GccMissing as exc:
        pytest.skip(str(exc))


@pytest.fixture(scope="module")
def faulty_fmu(tmp_path_factory):
    return faulty_or_skip(tmp_path_factory)


def run(comps, conns, steps, algorithm="jacobi", general=False, h=H):
    """(rows, summary, execution); ``general``: component timing on, the general loop."""
    rec = Recorder(None, [(n, v) for n, c in comps.items() for v in c.outputs])
    ex = Execution(comps, conns, step=h, stop_time=steps * h, algorithm=algorithm,
                   observers=[rec], component_timing=general)
    summary = ex.run()
    return rec.array(), summary, ex


def ring(paths, mapped=False):
    comps = {f"fmu{i}": FMUComponent(f"fmu{i}", p) for i, p in enumerate(paths)}
    names, conns = list(comps), []
    for i, n in enumerate(names):
        conns += [Connection(names[i - 1], "x0", n, "u0")]
        conns += [Connection(names[i - 1], "x1", n, "u1", factor=0.5, offset=0.1) if mapped
                  else Connection(names[i - 1], "x1", n, "u1")]
    return comps, conns


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_fused_ring_with_a_linear_map_gives_the_general_loops_rows_exactly(ring3, algorithm):
    fused, s1, ex1 = run(*ring(ring3, mapped=True), 400, algorithm)
    general, s2, ex2 = run(*ring(ring3, mapped=True), 400, algorithm, general=True)
    assert ex1.fused and not ex2.fused
    assert s1.error is None and s2.error is None and s1.steps == s2.steps == 400
    assert fused.shape == (401, 7)
    np.testing.assert_array_equal(fused, general)
    assert np.ptp(fused[:, 1]) > 0.1  # the oscillators moved


def test_fused_ring_matches_a_hand_written_fmpy_ring(ring3):
    ours, _, ex = run(*ring(ring3), 300)
    assert ex.fused
    np.testing.assert_array_equal(ours, fmpy_ring(ring3, 300))


def faulty_plant(path, **parameters):
    return {"plant": FMUComponent("plant", path, parameters=parameters)}


@pytest.mark.parametrize("parameters", [{"fault": NAN, "fault_time": 1.0},  # NaN output at 1 s
                                        {"max_step": 0.05}])  # every 0.1 s step discarded
def test_a_failing_fmu_fails_the_fused_loop_as_the_general_one(faulty_fmu, parameters):
    fused, s1, ex1 = run(faulty_plant(faulty_fmu, **parameters), [], 30, h=0.1)
    general, s2, _ = run(faulty_plant(faulty_fmu, **parameters), [], 30, h=0.1, general=True)
    assert ex1.fused
    assert s1.error is not None and s2.error is not None
    assert (s1.error.component, s1.error.time, s1.error.reason) == \
        (s2.error.component, s2.error.time, s2.error.reason)
    assert s1.steps == s2.steps and s1.end_time == s2.end_time
    np.testing.assert_array_equal(fused, general)
    if "fault" in parameters:
        assert s1.error.time == pytest.approx(1.0) and len(fused) == 10  # the rows before 1 s
    else:
        assert s1.error.time == 0.0 and "discard" in s1.error.reason.lower()


def test_a_termination_request_ends_the_fused_loop_as_the_general_one(stopper_fmu):  # noqa: F811
    def clock():
        return {"clock": FMUComponent("clock", stopper_fmu, parameters={"stop_time": 0.35})}

    fused, s1, ex1 = run(clock(), [], 10, h=0.1)
    general, s2, _ = run(clock(), [], 10, h=0.1, general=True)
    assert ex1.fused
    assert s1.error is None and s1.terminated == s2.terminated and "0.35" in s1.terminated
    np.testing.assert_allclose(fused[:, 0], [0.0, 0.1, 0.2, 0.3, 0.35], atol=1e-12)
    np.testing.assert_array_equal(fused, general)


def test_a_discard_with_an_error_logged_is_a_failure_in_the_fused_loop(failing_fmu):
    """The tank FMU discards its step at 0.5 s and logs an error: a failure naming it, not an
    end of the run (the worst logged status survives the replay through the general path)."""
    def tank():
        return {"tank": FMUComponent("tank", failing_fmu, parameters={"fail_time": 0.5})}

    fused, s1, ex1 = run(tank(), [], 20, h=0.1)
    general, s2, _ = run(tank(), [], 20, h=0.1, general=True)
    assert ex1.fused and s1.terminated is None and s2.terminated is None
    assert (s1.error.component, s1.error.time, s1.error.reason) == \
        (s2.error.component, s2.error.time, s2.error.reason)
    assert s1.error.time == pytest.approx(0.5) and "pressure exceeded" in s1.error.reason
    np.testing.assert_array_equal(fused, general)
