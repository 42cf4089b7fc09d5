"""Master algorithms against hand-computed sequences; ordering, multi-rate, events, failures."""
from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.core.component import PythonComponent
from cosim.core.errors import AlgebraicLoopError
from cosim.core.system import Connection, Event
from cosim.master.execution import Execution as Master
from cosim.master.observers import Recorder


class Integrator(PythonComponent):
    """x(t + h) = x(t) + h u: outputs belong to the end of the step, like an FMU."""

    INPUTS = {"u": 0.0}
    OUTPUTS = {"x": 0.0}
    PARAMETERS = {"x0": 1.0}
    feedthrough = False
    samples_at_step_start = False

    def setup(self, t0):
        self.outputs["x"] = self.p("x0")

    def step(self, t, h):
        self.outputs["x"] += h * self.inputs["u"]


class Gain(PythonComponent):
    """y = k u (direct feedthrough, a sampled controller)."""

    INPUTS = {"u": 0.0}
    OUTPUTS = {"y": 0.0}
    PARAMETERS = {"k": -1.0, "fail_at": math.inf}

    def init_outputs(self, t0):
        self.outputs["y"] = self.p("k") * self.inputs["u"]

    def step(self, t, h):
        if t >= self.p("fail_at"):
            self.outputs["y"] = float("nan")
            return
        self.outputs["y"] = self.p("k") * self.inputs["u"]


def loop(algorithm, h=0.1, n=5, gain_rate=1, events=(), k=-1.0, fail_at=math.inf):
    integ, gain = Integrator("integ"), Gain("gain", k=k, fail_at=fail_at)
    gain.rate = gain_rate
    rec = Recorder(None, [("integ", "x"), ("gain", "y")])
    m = Master({"integ": integ, "gain": gain},
               [Connection("integ", "x", "gain", "u"), Connection("gain", "y", "integ", "u")],
               step=h, stop_time=n * h, algorithm=algorithm, events=events, observers=[rec])
    summary = m.run()
    return m, summary, rec.array()


def test_gauss_seidel_orders_controller_before_plant_and_has_no_delay():
    m, s, a = loop("gauss-seidel")
    assert m.order == ["gain", "integ"]
    # hand computation: y_n = -x_n, x_{n+1} = x_n + h y_n = 0.9 x_n
    np.testing.assert_allclose(a[:, 1], 0.9 ** np.arange(6), rtol=1e-12)
    np.testing.assert_allclose(a[:-1, 2], -(0.9 ** np.arange(5)), rtol=1e-12)
    np.testing.assert_allclose(a[:, 0], np.arange(6) * 0.1, atol=1e-12)
    assert s.error is None and s.steps == 5


def test_jacobi_reads_last_communication_point():
    m, s, a = loop("jacobi")
    # x_{n+1} = x_n + h y_{n-1}, y_n = -x_n, y_{-1} = -x_0 (initial outputs)
    x = [1.0, 0.9]
    for _ in range(4):
        x.append(x[-1] - 0.1 * x[-2])
    np.testing.assert_allclose(a[:, 1], x, rtol=1e-12)  # 1, .9, .8, .71, .63, .559
    np.testing.assert_allclose(a[:-1, 2], -np.array(x[:5]), rtol=1e-12)


def test_multirate_controller_holds_its_output():
    _, _, a = loop("gauss-seidel", gain_rate=2, n=4)
    # gain samples at n = 0, 2: y0 = -1, y2 = -x2; x1 = 0.9, x2 = 0.8, x3 = 0.8 - 0.08, x4 = 0.64
    np.testing.assert_allclose(a[:, 1], [1.0, 0.9, 0.8, 0.72, 0.64], rtol=1e-12)


def test_event_changes_parameter_between_steps():
    _, _, a = loop("gauss-seidel", events=[Event(0.2, "gain", "k", 0.0)])
    # from t = 0.2 on the gain is zero: x stays at 0.81
    np.testing.assert_allclose(a[:, 1], [1.0, 0.9, 0.81, 0.81, 0.81, 0.81], rtol=1e-12)


def test_algebraic_loop_is_reported_not_cut():
    a, b = Gain("a"), Gain("b")
    with pytest.raises(AlgebraicLoopError, match="a -> b -> a"):
        Master({"a": a, "b": b}, [Connection("a", "y", "b", "u"), Connection("b", "y", "a", "u")],
               step=0.1, stop_time=1.0, algorithm="gauss-seidel")
    # jacobi has no ordering problem: every connection is delayed by one step
    Master({"a": a, "b": b}, [Connection("a", "y", "b", "u"), Connection("b", "y", "a", "u")],
           step=0.1, stop_time=1.0, algorithm="jacobi")


def test_chain_of_plants_reads_fresh_outputs_in_gauss_seidel():
    """Classical Gauss-Seidel: B reads A's output at t + h when A steps first."""
    src, a, b = Gain("src", k=0.0), Integrator("a", x0=0.0), Integrator("b", x0=0.0)

    class One(PythonComponent):
        OUTPUTS = {"y": 1.0}

        def step(self, t, h):
            pass

    one = One("one")
    rec = Recorder(None, [("a", "x"), ("b", "x")])
    m = Master({"b": b, "a": a, "one": one},
               [Connection("one", "y", "a", "u"), Connection("a", "x", "b", "u")],
               step=0.5, stop_time=1.0, algorithm="gauss-seidel", observers=[rec])
    m.run()
    assert m.order == ["one", "a", "b"]
    arr = rec.array()
    # a: 0, .5, 1 ; b integrates a's fresh value: 0, .25, .75
    np.testing.assert_allclose(arr[:, 1], [0, 0.5, 1.0])
    np.testing.assert_allclose(arr[:, 2], [0, 0.25, 0.75])


def test_nan_output_stops_with_component_time_and_keeps_rows():
    _, s, a = loop("gauss-seidel", n=10, fail_at=0.3)
    assert s.error is not None
    assert s.error.component == "gain"
    assert s.error.time == pytest.approx(0.3)
    assert "nan" in s.error.reason
    # rows at t = 0, 0.1, 0.2 are complete; nothing after the failure
    np.testing.assert_allclose(a[:, 0], [0.0, 0.1, 0.2], atol=1e-12)


def test_exception_in_component_is_reported_and_everything_terminated():
    terminated = []

    class Boom(Gain):
        def step(self, t, h):
            if t > 0.15:
                raise RuntimeError("sensor cable cut")
            super().step(t, h)

        def terminate(self):
            terminated.append(self.name)

    integ, boom = Integrator("integ"), Boom("boom")
    m = Master({"integ": integ, "boom": boom},
               [Connection("integ", "x", "boom", "u"), Connection("boom", "y", "integ", "u")],
               step=0.1, stop_time=1.0, algorithm="jacobi")
    s = m.run()
    assert "component 'boom' failed at t = 0.2 s: sensor cable cut" == str(s.error)
    assert terminated == ["boom"]


def test_slow_fmu_like_component_publishes_at_its_next_due_point():
    """A component whose outputs belong to the end of its step (an FMU) at rate 2 shows x(t) until
    t + 2h: rows never hold values from the component's future."""

    class One(PythonComponent):
        OUTPUTS = {"y": 1.0}

        def step(self, t, h):
            pass

    one, slow = One("one"), Integrator("slow", x0=0.0)
    slow.rate = 2
    rec = Recorder(None, [("slow", "x")])
    Master({"one": one, "slow": slow}, [Connection("one", "y", "slow", "u")], step=0.1,
           stop_time=0.6, algorithm="gauss-seidel", observers=[rec]).run()
    a = rec.array()
    # slow steps 0 -> 0.2, 0.2 -> 0.4, 0.4 -> 0.6: x is 0 until 0.2, 0.2 until 0.4, ...
    np.testing.assert_allclose(a[:, 1], [0.0, 0.0, 0.2, 0.2, 0.4, 0.4, 0.6], atol=1e-12)
