"""Property-based tests of the master (hypothesis): random component graphs -- any number of
components, random rates (multi-rate), random connections (cycles included), either algorithm,
random step counts, a flush interval of zero so every row goes to disk at once -- never lose or
duplicate a row, and no row shows a value from a component's future.

Each component is a clock: after step(t, h) its output ``t_out`` is t + h (an FMU-like
component whose outputs belong to the end of its step) and ``seen`` is the sum of its inputs.
What the master promises (README "Master algorithm"), written independently of its code:
- rows at t0 + k h for k = 0..n, each once, in order, on disk as in memory;
- a component of rate r shows, at t_k, the end of its last step published by then: the largest
  multiple of r h not after t_k (its end-of-step values appear at its next due point).
"""
from __future__ import annotations

import csv
import math
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cosim.core.component import Component
from cosim.core.system import Connection
from cosim.master.execution import Execution
from cosim.master.observers import Recorder


class Clock(Component):
    """Outputs after step(t, h): t_out = t + h (s), seen = sum of the inputs at t."""

    feedthrough = False
    samples_at_step_start = False

    def __init__(self, name: str, n_inputs: int):
        super().__init__(name)
        self.inputs = {f"u{i}": 0.0 for i in range(n_inputs)}
        self.outputs = {"t_out": 0.0, "seen": 0.0}

    def setup(self, t0: float) -> None:
        self.outputs.update(t_out=t0, seen=0.0)

    def step(self, t: float, h: float) -> None:
        self.outputs.update(t_out=t + h, seen=float(sum(self.inputs.values())))


@st.composite
def systems(draw):
    n = draw(st.integers(1, 5))
    rates = draw(st.lists(st.integers(1, 3), min_size=n, max_size=n))
    n_inputs = draw(st.lists(st.integers(0, 3), min_size=n, max_size=n))
    connections = []
    for dst in range(n):
        for i in range(n_inputs[dst]):
            if draw(st.booleans()):
                connections.append((draw(st.integers(0, n - 1)), dst, i))
    return {
        "rates": rates, "n_inputs": n_inputs, "connections": connections,
        "algorithm": draw(st.sampled_from(["jacobi", "gauss-seidel"])),
        "steps": draw(st.integers(1, 40)),
        "h": draw(st.sampled_from([0.1, 0.25, 0.01])),
        "t0": draw(st.sampled_from([0.0, 1.5])),
    }


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(systems())
def test_random_graphs_keep_every_row_once_and_causal(spec):
    comps = {f"c{i}": Clock(f"c{i}", k) for i, k in enumerate(spec["n_inputs"])}
    for c, r in zip(comps.values(), spec["rates"]):
        c.rate = r
    conns = [Connection(f"c{s}", "t_out", f"c{d}", f"u{i}") for s, d, i in spec["connections"]]
    h, t0, n = spec["h"], spec["t0"], spec["steps"]
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "results.csv"
        rec = Recorder(path, [(name, "t_out") for name in comps], flush_s=0.0)
        summary = Execution(comps, conns, step=h, stop_time=t0 + n * h, start_time=t0,
                            algorithm=spec["algorithm"], observers=[rec]).run()
        assert summary.error is None, summary.error
        with open(path, newline="") as fh:
            disk = [[float(x) for x in row] for row in list(csv.reader(fh))[1:]]
    rows = rec.array()
    assert rows.shape == (n + 1, 1 + len(comps))           # no row lost, none duplicated
    assert [list(r) for r in rows] == disk                  # the file holds what was recorded
    for k, row in enumerate(rows):
        t = t0 + k * h
        assert math.isclose(row[0], t, rel_tol=0, abs_tol=1e-9 * h)
        for j, c in enumerate(comps.values(), start=1):
            span = c.rate * h
            published = t0 + math.floor((k + 1e-9) / c.rate) * span   # last due point <= t
            assert math.isclose(row[j], published, rel_tol=0, abs_tol=1e-9), (k, c.name, c.rate)
            assert row[j] <= t + 1e-9                                # never from the future
