"""metrics.json's timing fields: build, set-up, stepping, teardown and output are separate, they
add up to the measured wall times, and the real-time factor is stepping time over simulated time."""
from __future__ import annotations

import math

import cosim
from tests.helpers import ROOT


def test_the_real_time_factor_counts_the_steps_only(tmp_path):
    r = cosim.run(ROOT / "scenarios" / "pendulum_lqr.toml", out=tmp_path / "o",
                  set={"simulation.stop_time": 1.0})
    m = r.metrics
    span = m["end_time"] - m["start_time"]
    assert span == 1.0
    assert math.isclose(m["real_time_factor"], m["stepping_time_s"] / span, rel_tol=1e-12)
    parts = m["setup_time_s"] + m["stepping_time_s"] + m["teardown_time_s"]
    assert math.isclose(parts, m["wall_time_s"], rel_tol=1e-9, abs_tol=1e-9)
    assert 0 < m["stepping_time_s"] < m["wall_time_s"]
    assert m["build_time_s"] > 0 and m["output_time_s"] > 0       # loading and plots, outside
    # the Timing observer's step mean covers the same interval (one row per communication point)
    assert m["step_wall_time_mean_s"] * (m["steps"] - 1) <= m["stepping_time_s"] * (1 + 1e-9)
