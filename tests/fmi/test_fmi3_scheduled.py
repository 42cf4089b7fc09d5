"""FMI 3.0 Scheduled Execution (cosim/fmi/scheduled.py) of a clocked model: always the one of
tests/helpers/fmu_sources/clocks.c (written for these tests on the schedule of the Reference FMUs'
``Clocks`` model), and the Reference FMUs' own ``Clocks.fmu`` too when the environment variable
``REFERENCE_CLOCKS_FMU`` names one the user built (skipped without it: the project neither ships
nor builds those sources).

The reference is the schedule the Reference model documents in its model description (the
Reference-FMUs repository has no reference result for Clocks): inClock1 ticks every second
(0..9 s), inClock2 at 0, 1, 8 and 9 s (given by the importer), the countdown clock inClock3
once, at 4 s, when partition 1 sets its interval to 0; every partition adds one to
totalInClockTicks, and outClock ticks at the instants where that count reaches a multiple of 5."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

from cosim.fmi.scheduled import run_scheduled
from tests.helpers import c_fmus

FMU = os.environ.get("REFERENCE_CLOCKS_FMU")


@pytest.fixture(scope="module", params=["ours", "reference"])
def clocks_fmu(request, tmp_path_factory):
    if request.param == "ours":
        return c_fmus.built(tmp_path_factory, c_fmus.clocks)
    if not FMU or not Path(FMU).is_file():
        pytest.skip("set REFERENCE_CLOCKS_FMU to a Clocks.fmu built from modelica/Reference-FMUs")
    return Path(FMU)


def test_the_reference_clocks_model_follows_its_documented_schedule(clocks_fmu):
    cols, rows = run_scheduled(clocks_fmu, 10.0, {"inClock2": [0, 1, 8, 9]})
    col = {name: [r[cols.index(name)] for r in rows] for name in cols}
    times = list(range(10))
    assert col["time"] == times
    ticks1 = [t + 1 for t in times]
    ticks2 = [sum(1 for s in (0, 1, 8, 9) if s <= t) for t in times]
    ticks3 = [1 if t >= 4 else 0 for t in times]
    assert col["inClock1Ticks"] == ticks1 and col["inClock2Ticks"] == ticks2
    assert col["inClock3Ticks"] == ticks3
    total = [a + b + c for a, b, c in zip(ticks1, ticks2, ticks3)]
    assert col["totalInClockTicks"] == total
    before = [0] + total[:-1]
    assert [t for t in times if col["outClock"][t]] == \
        [t for t in times if total[t] // 5 > before[t] // 5]
    assert col["output3"] == [1000.0 if t >= 4 else 0.0 for t in times]  # partition 3 ran at 4 s


def test_a_scheduled_run_removes_the_fmu_it_unpacked(clocks_fmu, tmp_path, monkeypatch):
    """run_scheduled unpacks the FMU (bounded, into the run's scratch) and removes it again:
    with the temporary directory pointed at an empty folder, nothing but empty folders is
    left in it afterwards."""
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    run_scheduled(clocks_fmu, 3.0, {"inClock2": [0, 1]})
    assert [p for p in (tmp_path / "tmp").rglob("*") if p.is_file()] == []
