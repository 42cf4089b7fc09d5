"""A pythonfmu FMU reused across runs through fmi2Reset (cosim.fmi.pool) gives the same results,
bit for bit, as a freshly instantiated one and as fmpy's own simulate_fmu on the same file; C FMUs
are never pooled, and a pool belongs to one thread."""
from __future__ import annotations

import gc
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

import cosim
from cosim.core.scratch import root_name
from cosim.fmi import loading, pool

fmpy = pytest.importorskip("fmpy")

STATES = ("x", "theta1", "theta2", "v", "omega1", "omega2")
#: a power of two: fmpy's communication points (n + 1) h - n h are then exactly h, as the master's
STEP = 2.0 ** -6
STOP = 0.5


@pytest.fixture(autouse=True)
def empty_pool():
    pool.clear()
    yield
    pool.clear()


def scenario(fmu: Path) -> dict:
    """The pendulum alone from 0.1 rad with a constant 2 N force (its input's start value)."""
    return {
        "simulation": {"stop_time": STOP, "step": STEP},
        "components": {"plant": {"fmu": str(fmu), "isolation": "none",
                                 "parameters": {"theta1_0": 0.1, "force": 2.0}}},
        "output": {"variables": [f"plant.{s}" for s in STATES]},
    }


def states(result) -> np.ndarray:
    assert result.ok, result.error
    return np.column_stack([result.series[f"plant.{s}"] for s in STATES])


def fmpy_states(fmu: Path) -> np.ndarray:
    """fmpy.simulate_fmu on the same file (its own instance, its own import of the slave)."""
    with loading.contained_imports("pendulum_slave"):
        res = fmpy.simulate_fmu(str(fmu), start_time=0.0, stop_time=STOP, output_interval=STEP,
                                start_values={"theta1_0": 0.1, "force": 2.0}, output=list(STATES))
    return np.column_stack([res[s] for s in STATES])


def test_reused_instance_is_bit_identical_to_a_fresh_one_and_to_fmpy(pendulum_fmu, tmp_path):
    fresh = states(cosim.run(scenario(pendulum_fmu), out=tmp_path / "a", plots=False))
    [parked] = pool.idle()
    assert not parked.reused
    reused = states(cosim.run(scenario(pendulum_fmu), out=tmp_path / "b", plots=False))
    assert pool.idle() == [parked] and parked.reused  # the second run took the reset instance
    reference = fmpy_states(pendulum_fmu)
    assert fresh.shape == reference.shape == (round(STOP / STEP) + 1, len(STATES))
    assert abs(fresh[-1, 1] - 0.1) > 1e-3  # the pendulum moved: the comparison means something
    assert np.array_equal(reused, fresh)
    assert np.array_equal(fresh, reference)


def test_changed_parameters_reach_a_reused_instance(pendulum_fmu, tmp_path):
    """A reset instance starts from its defaults: values set by an earlier run do not stay."""
    sc = scenario(pendulum_fmu)
    sc["components"]["plant"]["parameters"] = {"theta1_0": 0.3, "force": -1.0, "c1": 0.5}
    states(cosim.run(sc, out=tmp_path / "a", plots=False))
    assert len(pool.idle()) == 1
    reused = states(cosim.run(scenario(pendulum_fmu), out=tmp_path / "b", plots=False))
    pool.clear()
    fresh = states(cosim.run(scenario(pendulum_fmu), out=tmp_path / "c", plots=False))
    assert np.array_equal(reused, fresh)


def test_pool_is_per_thread_and_skips_c_fmus(pendulum_fmu, tmp_path):
    from tests.helpers.faulty_fmus import faulty

    c_fmu = faulty(tmp_path / "fmu")
    sc = {"simulation": {"stop_time": 0.1, "step": 0.01},
          "components": {"plant": {"fmu": str(c_fmu), "isolation": "none"}}}
    assert cosim.run(sc, out=tmp_path / "c", plots=False).ok
    assert pool.idle() == []  # a C FMU is freed and unloaded at the end of its run
    assert pool.pool_key(c_fmu, "cs", "plant") is None

    seen = []

    def other_thread():
        r = cosim.run(scenario(pendulum_fmu), out=tmp_path / "t", plots=False)
        seen.append((r.ok, [i.unzipdir for i in pool.idle()]))

    t = threading.Thread(target=other_thread)
    t.start()
    t.join()
    [(ok, [folder])] = seen
    assert ok and pool.idle() == []  # the other thread's instance never reached this pool
    gc.collect()
    assert not Path(folder).exists()  # freed with the thread's pool when the thread ended


def test_idle_instances_are_freed_at_exit(pendulum_fmu, tmp_path):
    code = ("import sys, cosim; from cosim.fmi import pool; "
            f"r = cosim.run({scenario(pendulum_fmu)!r}, out=sys.argv[1], plots=False); "
            "assert r.ok; print(pool.idle()[0].unzipdir)")
    done = subprocess.run([sys.executable, "-c", code, str(tmp_path / "o")], capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    folder = Path(done.stdout.strip())
    assert folder.name.startswith("cosim-plant-") and not folder.exists()
    assert folder.parent.name == root_name()  # cosim.core.scratch's root
