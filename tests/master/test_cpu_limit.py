"""``cpu_limit_s`` (issue 28, part 4): an isolated child that spins on the CPU ends at its
RLIMIT_CPU -- by SIGXCPU, or by SIGKILL two seconds later when the FMU ignores SIGXCPU -- and the
failure names the component, the time, and the limit (exit 1, one line); the rows before the
fault are kept and nothing is left behind.  A run within its limit is unchanged.  Bad values and
a limit without process isolation are bad input (exit 2, one line)."""
from __future__ import annotations

import csv
import math

import pytest

from tests.helpers.faulty_fmus import SPIN, SPIN_IGNORING_SIGXCPU, faulty_or_skip, write_scenario
from tests.helpers.hostile import cosim, leftovers, one_line


@pytest.fixture(scope="module")
def faulty_fmu(tmp_path_factory):
    return faulty_or_skip(tmp_path_factory)


def run(tmp, sc):
    return cosim(tmp, "run", str(sc), "--out", str(tmp / "out"), "--quiet", "--no-plots")


def _rows(tmp):
    with open(tmp / "out" / "results.csv", newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.parametrize("fault, signal_words", [
    (SPIN, "CPU time limit exceeded (SIGXCPU)"), (SPIN_IGNORING_SIGXCPU, "killed (SIGKILL)")])
def test_a_child_that_spins_ends_at_its_cpu_limit(tmp_path, faulty_fmu, fault, signal_words):
    sc = write_scenario(tmp_path, faulty_fmu, fault, extra="cpu_limit_s = 3", stop_time=2.0)
    one_line(run(tmp_path, sc), 1, "component 'plant' failed at t = 1 s", signal_words,
             "(cpu_limit_s = 3 reached)")
    rows = _rows(tmp_path)
    # up to the last completed step, each the exact solution x = exp(-t) (k = 1, x0 = 1, u = 0)
    assert [round(float(r["time"]), 6) for r in rows] == [round(0.1 * i, 6) for i in range(10)]
    for r in rows:
        assert float(r["plant.x"]) == pytest.approx(math.exp(-float(r["time"])), rel=1e-12)
    assert leftovers(tmp_path) == []


def test_a_run_within_its_cpu_limit_is_unchanged(tmp_path, faulty_fmu):
    sc = write_scenario(tmp_path, faulty_fmu, 0, stop_time=2.0,
                        component="cpu_limit_s = 60\nmemory_limit_mib = 1024")
    r = run(tmp_path, sc)
    assert r.returncode == 0, r.stderr
    rows = _rows(tmp_path)
    assert float(rows[-1]["time"]) == pytest.approx(2.0)
    assert float(rows[-1]["plant.x"]) == pytest.approx(math.exp(-2.0), rel=1e-12)


@pytest.mark.parametrize("where, value, words", [
    ("simulation", "0.5", "simulation.cpu_limit_s must be a number of CPU seconds from 1"),
    ("simulation", "true", "'simulation.cpu_limit_s' must be a number, got True"),
    ("component", "1e300", "components.plant.cpu_limit_s must be a number of CPU seconds"),
    ("none", "5", 'components.plant.cpu_limit_s needs isolation = "process"')])
def test_bad_cpu_limits_are_bad_input(tmp_path, faulty_fmu, where, value, words):
    key = f"cpu_limit_s = {value}"
    sc = write_scenario(tmp_path, faulty_fmu, 0, extra=key if where == "simulation" else "",
                        component={"simulation": "", "component": key,
                                   "none": f'{key}\nisolation = "none"'}[where])
    one_line(run(tmp_path, sc), 2, words)
