"""Faults contained: FMUs in a child process that crash, hang, exit or return NaN end the run
with exit 1 naming the component and the time, every row before the fault kept, and ``cosim``
itself never dies or hangs.  The FMU is hand-written C (tests/helpers/fmu_sources/faulty.c): its state
x(t) = x0 e^{-k t} (u = 0) is known exactly, so the kept rows are checked against it."""
from __future__ import annotations

import csv
import json
import math

import pytest

from tests.helpers import run_cli
from tests.helpers.faulty_fmus import EXIT, HANG, NAN, SEGFAULT, faulty, write_scenario


@pytest.fixture(scope="module")
def faulty_fmu(tmp_path_factory):
    try:
        return faulty(tmp_path_factory.mktemp("faulty"))
    except RuntimeError as exc:  # gcc missing
        pytest.skip(str(exc))


def scenario(tmp_path, fmu, fault, extra="", component_extra=""):
    return write_scenario(tmp_path, fmu, fault, extra, component_extra)


def rows(out):
    with open(out / "results.csv", newline="") as fh:
        return list(csv.reader(fh))[1:]


def check_rows_until_fault(out):
    r = rows(out)
    t = [float(x[0]) for x in r]
    assert t == pytest.approx([0.1 * i for i in range(10)])  # up to the last completed step
    assert [float(x[1]) for x in r] == pytest.approx([math.exp(-ti) for ti in t], rel=1e-12)


@pytest.mark.parametrize("fault, what", [
    (SEGFAULT, "its process died: segmentation fault (SIGSEGV)"),
    (EXIT, "its process died: exited with status 3"),
    (NAN, "output 'x' is nan"),
])
def test_crash_exit_and_nan_end_with_exit_1_naming_component_and_time(tmp_path, faulty_fmu, fault, what):
    out = tmp_path / "o"
    r = run_cli("run", str(scenario(tmp_path, faulty_fmu, fault)), "--out", str(out), "--no-plots")
    assert r.returncode == 1, r.stderr
    assert "component 'plant' failed at t = 1 s" in r.stderr and what in r.stderr
    assert "Traceback" not in r.stderr
    check_rows_until_fault(out)
    m = json.loads((out / "metrics.json").read_text())
    assert m["completed"] is False and what in m["error"]


def test_hung_step_is_killed_after_step_timeout(tmp_path, faulty_fmu):
    out = tmp_path / "o"
    p = scenario(tmp_path, faulty_fmu, HANG, extra="step_timeout = 5.0",
                 component_extra="step_timeout = 0.5")
    r = run_cli("run", str(p), "--out", str(out), "--no-plots")
    assert r.returncode == 1, r.stderr
    assert "component 'plant' failed at t = 1 s" in r.stderr
    assert "no answer within step_timeout = 0.5 s; its process was killed" in r.stderr
    check_rows_until_fault(out)


def test_isolated_and_in_process_runs_give_identical_rows(tmp_path, faulty_fmu):
    outs = []
    for mode in ("process", "none"):
        d = tmp_path / mode
        d.mkdir()
        p = scenario(d, faulty_fmu, 0, component_extra=f'isolation = "{mode}"')
        r = run_cli("run", str(p), "--out", str(d / "o"), "--no-plots", "--set",
                    "components.plant.parameters.k=0.5")
        assert r.returncode == 0, r.stderr
        outs.append((d / "o" / "results.csv").read_text())
    assert outs[0] == outs[1]
    t_x = [(float(a), float(b)) for a, b in (line.split(",") for line in outs[0].splitlines()[1:])]
    assert t_x[-1][0] == pytest.approx(3.0)
    assert all(x == pytest.approx(math.exp(-0.5 * t), rel=1e-12) for t, x in t_x)


def test_bad_isolation_and_timeout_values_are_bad_input(tmp_path, faulty_fmu):
    p = scenario(tmp_path, faulty_fmu, 0, component_extra='isolation = "thread"')
    r = run_cli("run", str(p), "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "components.plant.isolation must be 'process' or 'none'" in r.stderr
    p = scenario(tmp_path, faulty_fmu, 0, extra="step_timeout = -1.0")
    r = run_cli("run", str(p), "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "simulation.step_timeout must be a positive number" in r.stderr
    assert not (tmp_path / "o").exists()  # bad input never touches the results directory
