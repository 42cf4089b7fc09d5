"""Clocked FMI 3.0 FMUs in ``cosim run`` (cosim/master/clock_phase.py, cosim/fmi/clocked.py,
cosim/fmi/scheduled_component.py).

The FMU is tests/helpers/fmu_sources/clocks.c, built once for Co-Simulation with event mode and for
Scheduled Execution; it follows the schedule the Reference FMUs' Clocks model documents in its
model description (inClock1 every second, inClock2 when the importer triggers it, the countdown
clock inClock3 at inClock1's 5th tick, outClock where the count of ticks reaches a multiple of 5).
The reference is that schedule, computed here tick by tick (``schedule``), for every row of the
run; a second instance ``b`` has its triggered inClock2 driven by ``a.outClock`` and its clocked
input input2 by ``a.totalInClockTicks``, so it must tick at a's outClock instants and add up a's
counts there.  The Reference FMUs' own Clocks.fmu runs too when ``REFERENCE_CLOCKS_FMU`` names
one (a binary of their release: its sources are not part of this project)."""
from __future__ import annotations

import copy
import math
import os
from pathlib import Path

import numpy as np
import pytest

import cosim
from cosim.commands.cli import main
from tests.helpers import c_fmus

TRIGGERED = [0, 1, 8, 9]


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    return c_fmus.built(tmp_path_factory, c_fmus.clocks)


@pytest.fixture(scope="module")
def shifted_fmu(tmp_path_factory):
    return c_fmus.built(tmp_path_factory, c_fmus.clocks, interval=0.5, shift=0.25,
                        identifier="clocks_shifted")


def schedule(times, interval=1.0, shift=0.0, triggered=(), stop=10.0):
    """The documented schedule at each row time: counts, outClock (1 at an instant where the
    total crosses a multiple of 5) and the last tick's time, ticks at shift + k interval < stop
    and at the triggered times; inClock3 once, at inClock1's 5th tick."""
    ticks1 = [shift + k * interval for k in range(int(math.ceil((stop - shift) / interval - 1e-9)))]
    ticks3 = ticks1[4:5]
    rows = []
    for t in times:
        n1 = sum(1 for s in ticks1 if s <= t + 1e-9)
        n2 = sum(1 for s in triggered if s <= t + 1e-9 and s < stop)
        n3 = sum(1 for s in ticks3 if s <= t + 1e-9)
        at = [s for s in ticks1 + list(triggered) + ticks3 if abs(s - t) < 1e-9 and s < stop]
        before = n1 + n2 + n3 - len(at)
        out = 1.0 if at and (n1 + n2 + n3) // 5 > before // 5 else 0.0
        last = max([s for s in ticks1 + list(triggered) + ticks3 if s <= t + 1e-9 and s < stop], default=0.0)
        rows.append((n1, n2, n3, n1 + n2 + n3, out, last))
    return np.array(rows, dtype=float)


def scenario(fmu: Path, interface: str, algorithm: str = "jacobi", step: float = 0.5) -> dict:
    return {
        "name": "clocks", "seed": 0,
        "simulation": {"stop_time": 10.0, "step": step, "algorithm": algorithm},
        "components": {
            "src": {"source": "ramp"},
            "a": {"fmu": str(fmu), "interface": interface, "clock_ticks": {"inClock2": TRIGGERED}},
            "b": {"fmu": str(fmu), "interface": interface},
        },
        "connections": ["src.value -> a.u", "a.outClock -> b.inClock2",
                        "a.totalInClockTicks -> b.input2"],
    }


COLS = ["inClock1Ticks", "inClock2Ticks", "inClock3Ticks", "totalInClockTicks", "outClock", "last_tick"]


def columns(res, comp: str) -> np.ndarray:
    return np.column_stack([res.series[f"{comp}.{c}"] for c in COLS]).astype(float)


@pytest.mark.parametrize("interface,algorithm", [("cs", "jacobi"), ("cs", "gauss-seidel"),
                                                 ("se", "jacobi"), ("se", "gauss-seidel")])
def test_clocked_fmus_follow_the_schedule_and_trigger_each_other(fmu, tmp_path, interface, algorithm):
    res = cosim.run(scenario(fmu, interface, algorithm), tmp_path / "run", plots=False)
    assert res.error is None, res.error
    t = res.series["time"]
    assert t[0] == 0 and t[-1] == 10 and len(t) == 21
    a = schedule(t, triggered=TRIGGERED)
    assert np.array_equal(columns(res, "a"), a)
    # b's inClock2 is a's outClock: it ticks where a's did, and adds a's count there
    a_out = [float(x) for x, flag in zip(t, a[:, 4]) if flag]
    assert a_out == [2.0, 6.0, 9.0]
    assert np.array_equal(columns(res, "b"), schedule(t, triggered=a_out))
    result2 = [sum(a[list(t).index(s), 3] for s in a_out if s <= x) for x in t]
    assert np.array_equal(res.series["b.result2"], result2)
    assert np.array_equal(res.series["a.output3"], np.where(t >= 4, 1000, 0))
    # a clocked input samples its source at the tick (a Python source: its last step's value)
    last1 = np.floor(t + 1e-9).clip(max=9)
    assert np.allclose(res.series["a.u_sampled"], np.maximum(last1 - 0.5, 0.0))
    assert res.metrics["a"]["clock_ticks"] == {"inClock1": 10, "inClock2": 4, "inClock3": 1}
    assert res.metrics["b"]["clock_ticks"] == {"inClock1": 10, "inClock2": 3, "inClock3": 1}


def test_a_periodic_clock_with_a_shift_ticks_at_shift_plus_k_intervals(shifted_fmu, tmp_path):
    sc = scenario(shifted_fmu, "cs", step=0.25)
    res = cosim.run(sc, tmp_path / "run", plots=False)
    assert res.error is None, res.error
    t = res.series["time"]
    expected = schedule(t, interval=0.5, shift=0.25, triggered=TRIGGERED)
    assert np.array_equal(columns(res, "a"), expected)
    assert res.series["a.last_tick"][t == 9.75][0] == 9.75  # the last tick before the stop time


def test_an_exported_ssp_keeps_the_clock_connections_and_ticks(fmu, tmp_path):
    """``cosim export-ssp`` writes a clock connection as an ssd:Connection and keeps clock_ticks
    in the archive's sidecar: ``cosim run system.ssp`` gives the scenario run's rows."""
    from cosim.core.toml_writer import dumps
    from cosim.ssp.sidecar import read_sidecar
    from cosim.ssp.writer import write_ssp

    sc = _with(scenario(fmu, "se"), connections=["a.outClock -> b.inClock2",
                                                 "a.totalInClockTicks -> b.input2"])
    del sc["components"]["src"]
    (tmp_path / "sc.toml").write_text(dumps(sc))
    write_ssp(tmp_path / "sc.toml", tmp_path / "system.ssp")
    direct = cosim.run(tmp_path / "sc.toml", tmp_path / "direct", plots=False)
    ssp = cosim.run(tmp_path / "system.ssp", tmp_path / "ssp", plots=False)
    assert direct.error is None and ssp.error is None, (direct.error, ssp.error)
    assert (tmp_path / "direct/results.csv").read_text() == (tmp_path / "ssp/results.csv").read_text()
    assert ssp.metrics["b"]["clock_ticks"] == {"inClock1": 10, "inClock2": 3, "inClock3": 1}
    stored = read_sidecar(tmp_path / "system.ssp")["components"]
    assert stored == {"a": {"clock_ticks": {"inClock2": TRIGGERED}, "interface": "se"},
                      "b": {"interface": "se"}}


def _exit(sc: dict, tmp_path: Path, capsys) -> tuple[int, str]:
    from cosim.core.toml_writer import dumps

    path = tmp_path / "sc.toml"
    path.write_text(dumps(sc))
    code = main(["run", str(path), "--out", str(tmp_path / "out")])
    return code, capsys.readouterr().err.strip().splitlines()[-1]


def _with(sc: dict, **changes) -> dict:
    sc = copy.deepcopy(sc)
    for path, value in changes.items():
        *keys, last = path.split("__")
        d = sc
        for k in keys:
            d = d[k]
        d[last] = value
    return sc


@pytest.mark.parametrize("change,message", [
    ({"simulation__step": 0.4}, "not a communication point"),
    ({"components__a__isolation": "process"}, "runs in the master's process"),
    ({"connections": ["a.outClock -> b.u"]}, "a clock connects only to a clock"),
    ({"connections": ["a.outClock -> b.inClock1"]}, "only triggered input clocks"),
    ({"connections": ["a.outClock -> b.inClock2", "b.outClock -> a.inClock2"]}, "form a loop"),
    ({"components__b__clock_ticks": {"inClock1": [1.0]}}, "not a triggered input clock"),
    ({"components__a__interface": "me"}, "Co-Simulation ('cs') or Scheduled Execution"),
    ({"simulation__step_control": {"rtol": 1e-3}}, "need fixed communication steps"),
    ({"components__a__step": 1.0}, "steps with the communication step"),
])
def test_what_is_not_supported_is_one_line_with_exit_code_2(fmu, tmp_path, capsys, change, message):
    code, line = _exit(_with(scenario(fmu, "cs"), **change), tmp_path, capsys)
    assert code == 2 and message in line, line


def test_an_output_clock_ticking_inside_a_step_stops_the_run(fmu, tmp_path):
    sc = _with(scenario(fmu, "cs"), components__a__parameters={"event_at": 3.2})
    res = cosim.run(sc, tmp_path / "run", plots=False)
    assert res.exit_code == 1
    assert "'a' failed at t = 3 s" in res.error and "output clock outClock ticked at t = 3.2 s" in res.error
    assert 2.5 <= res.series["time"][-1] <= 3.0  # the rows before the failing step are kept


REFERENCE = os.environ.get("REFERENCE_CLOCKS_FMU")


@pytest.mark.skipif(not REFERENCE, reason="set REFERENCE_CLOCKS_FMU to the Reference FMUs' Clocks.fmu")
def test_the_reference_clocks_fmu_follows_its_documented_schedule_in_cosim_run(tmp_path):
    sc = {"name": "reference_clocks", "seed": 0,
          "simulation": {"stop_time": 10.0, "step": 1.0},
          "components": {"clocks": {"fmu": REFERENCE, "clock_ticks": {"inClock2": TRIGGERED}}}}
    res = cosim.run(sc, tmp_path / "run", plots=False)
    assert res.error is None, res.error
    t = res.series["time"]
    cols = np.column_stack([res.series[f"clocks.{c}"] for c in COLS[:5]]).astype(float)
    assert np.array_equal(cols, schedule(t, triggered=TRIGGERED)[:, :5])
    assert np.array_equal(res.series["clocks.output3"], np.where(t >= 4, 1000, 0))
