"""Python components riding along into the one child of an isolated run
(``cosim.master.isolation_riders``): an LQR on the pendulum FMU given by path (isolated by default)
gives the rows, metrics and end state of the in-process run, with no per-step round trip; a
failing rider is named with the time as in process; a component that cannot travel keeps the
per-step path with the same rows."""
from __future__ import annotations

import filecmp
import tomllib
from pathlib import Path

import numpy as np
import pytest

from cosim.core.component import PythonComponent
from cosim.core.system import Connection
from cosim.fmi import FMUComponent
from cosim.master.execution import Execution
from cosim.master.isolation import ProcessComponent
from cosim.master.isolation_riders import TRAVELLING_PACKAGES, can_ride, travels
from cosim.master.observers import Recorder
from cosim.run.scenario_runner import _prepare, load, run_scenario
from cosim.scenario.build_system import build_system

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def pendulum_fmu():
    return build_system(load(ROOT / "scenarios" / "pendulum_lqr.toml")).components["plant"].path


def lqr_scenario(fmu: Path, isolation: str | None) -> dict:
    raw = tomllib.loads((ROOT / "scenarios" / "pendulum_lqr.toml").read_text())
    raw["components"]["plant"] = {"fmu": str(fmu), "parameters": {"theta1_0": 0.1}} | (
        {"isolation": isolation} if isolation else {})
    raw["simulation"]["stop_time"] = 2.0
    raw["output"]["plots"] = False
    return raw


def test_lqr_on_an_isolated_fmu_rides_along_with_the_rows_of_in_process(pendulum_fmu, tmp_path):
    ex, _, _ = _prepare(load(lqr_scenario(pendulum_fmu, None), base_dir=tmp_path), tmp_path / "x", True)
    assert type(ex.components["plant"]) is ProcessComponent and can_ride(ex.components["ctrl"])
    summary = ex.run()
    assert summary.error is None and ex._group is not None  # the whole run in one child
    assert ex.components["ctrl"].K is not None  # the parent's object holds the end state
    for c in ex.components.values():
        c.terminate()
    iso = run_scenario(lqr_scenario(pendulum_fmu, None), tmp_path / "iso", base_dir=tmp_path)
    ref = run_scenario(lqr_scenario(pendulum_fmu, "none"), tmp_path / "ref", base_dir=tmp_path)
    assert iso.ok and ref.ok
    assert filecmp.cmp(tmp_path / "iso" / "results.csv", tmp_path / "ref" / "results.csv",
                       shallow=False)
    for key in ("regulation_cost", "final_state_norm", "max_force"):
        assert iso.metrics[key] == ref.metrics[key]
    assert iso.metrics["ctrl"]["K"] == ref.metrics["ctrl"]["K"]
    assert ref.metrics["final_state_norm"] < 0.05  # the LQR brought the pendulum back up


class Gain(PythonComponent):
    """u = -k y, failing from ``fail_at`` s on (a class outside the project's packages, as a
    user's installed controller package's: the child imports it from the parent's sys.path)."""

    INPUTS = {"y": 0.0}
    OUTPUTS = {"u": 0.0}
    PARAMETERS = {"k": 0.5, "fail_at": 1e9}
    float_outputs = frozenset({"u"})   # its rows go through the child's ring of floats

    def step(self, t: float, h: float) -> None:
        if t >= self.p("fail_at"):
            raise RuntimeError("gain saturated")
        self.outputs["u"] = -self.p("k") * self.inputs["y"]


def gain_loop(path: Path, gain: PythonComponent, isolated: bool):
    """The Van der Pol FMU at ``path`` with ``gain`` closing x0 -> u1, 1 s: (rows, execution)."""
    plant = FMUComponent("plant", path)
    comps = {"plant": ProcessComponent(plant) if isolated else plant, "gain": gain}
    conns = [Connection("plant", "x0", "gain", "y"), Connection("gain", "u", "plant", "u1")]
    rec = Recorder(None, [("plant", "x0"), ("plant", "x1"), ("gain", "u")])
    ex = Execution(comps, conns, step=1e-2, stop_time=1.0, algorithm="gauss-seidel",
                   observers=[rec])
    try:
        assert ex.run().error is None
    finally:
        for c in comps.values():   # an in-process FMU's unpacked folder goes with it
            c.terminate()
    return rec.array(), ex


@pytest.fixture
def vanderpol(vanderpol_cs_fmu):
    """The Van der Pol FMI 2.0 CS FMU (tests/helpers/c_fmus.py's session build)."""
    return vanderpol_cs_fmu


def test_a_component_from_a_users_own_package_rides_along(vanderpol):
    """``Gain``'s module (top-level package ``tests``, not one of the project's) is imported
    by the child from the parent's sys.path: the run goes whole to the child, the rows are the
    in-process run's and the parent's object holds the end state."""
    assert Gain.__module__.split(".")[0] not in TRAVELLING_PACKAGES and travels(Gain.__module__)
    gain = Gain("gain", k=2.0)
    (iso, ex), (ref, _) = gain_loop(vanderpol, gain, True), gain_loop(vanderpol, Gain("gain", k=2.0), False)
    assert ex._group is not None       # no per-step round trip
    np.testing.assert_array_equal(iso, ref)
    assert gain.outputs["u"] == ref[-1, -1] != 0.0   # the end state came back to the parent


def test_a_package_on_a_path_the_parent_added_rides_along(vanderpol, tmp_path, monkeypatch):
    """A controller package in a folder only the parent's sys.path names (as a user's script
    adds its own folder): the child takes the parent's sys.path and imports it."""
    from tests.helpers.user_package import import_package

    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    Damper = import_package(tmp_path / "site", "users_damper").Damper
    assert travels("users_damper")
    (iso, ex), (ref, _) = gain_loop(vanderpol, Damper("gain", k=2.0), True), \
        gain_loop(vanderpol, Damper("gain", k=2.0), False)
    assert ex._group is not None
    np.testing.assert_array_equal(iso, ref)


def test_a_rider_the_child_cannot_import_stops_the_run_with_the_reason(vanderpol, tmp_path,
                                                                       monkeypatch):
    """A package whose import fails in any process but the parent's: the run stops at setup
    with the child's reason in one line, not with a dead process."""
    import os

    from tests.helpers.user_package import import_package

    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    Damper = import_package(tmp_path / "site", "users_picky", prelude=(
        f"import os\nif os.getpid() != {os.getpid()}:\n    raise ImportError('only in the parent')\n"
    )).Damper
    plant = ProcessComponent(FMUComponent("plant", vanderpol))
    ex = Execution({"plant": plant, "gain": Damper("gain")},
                   [Connection("plant", "x0", "gain", "y"), Connection("gain", "u", "plant", "u1")],
                   step=1e-2, stop_time=1.0, observers=[Recorder(None, [("plant", "x0")])])
    err = ex.run().error
    for c in ex.components.values():
        c.terminate()
    assert err is not None and err.time == 0.0
    assert "the isolation child cannot load the run: ImportError: only in the parent" in str(err)


def test_a_component_that_cannot_travel_keeps_the_per_step_path(vanderpol):
    """A class defined in a function (it does not pickle) and a module loaded from a file by
    path (the child cannot import it by name) stay in the parent, with the same rows."""
    class Local(Gain):
        pass

    assert not can_ride(Local("gain"))
    (iso, ex), (ref, _) = gain_loop(vanderpol, Local("gain"), True), gain_loop(vanderpol, Local("gain"), False)
    assert ex._group is None
    np.testing.assert_array_equal(iso, ref)


def test_a_module_loaded_by_path_or_main_does_not_travel(tmp_path, monkeypatch):
    import importlib.util
    import sys

    src = tmp_path / "users_controller.py"
    src.write_text("X = 1\n")
    spec = importlib.util.spec_from_file_location("users_controller_by_path", src)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    monkeypatch.setitem(sys.modules, "users_controller_by_path", module)
    assert not travels("users_controller_by_path")
    assert not travels("__main__")
    assert travels("json") and travels("numpy.linalg") and travels("cosim.core.signals")
    monkeypatch.syspath_prepend(str(tmp_path))   # now on sys.path, but not what was loaded
    assert not travels("users_controller_by_path")


def test_a_failing_rider_is_named_with_the_time_as_in_process(vanderpol):
    """A ramp overflowing to inf at t = 2 s (1e308 per second) stops the run there, naming it."""
    from cosim.core.signals import Ramp

    def run(isolated: bool):
        plant = FMUComponent("plant", vanderpol)
        ramp = Ramp("ramp", slope=1e308)
        comps = {"plant": ProcessComponent(plant) if isolated else plant, "ramp": ramp}
        rec = Recorder(None, [("plant", "x0"), ("plant", "x1")])
        ex = Execution(comps, [], step=0.5, stop_time=3.0, observers=[rec])  # ramp unread
        summary = ex.run()
        for c in comps.values():
            c.terminate()
        return summary, rec.array(), ex

    assert can_ride(Ramp("ramp"))
    (s1, rows1, ex1), (s2, rows2, _) = run(True), run(False)
    assert ex1._group is not None
    assert (s1.error.component, s1.error.time, s1.error.reason) == \
        (s2.error.component, s2.error.time, s2.error.reason) == ("ramp", 2.0, s2.error.reason)
    assert "inf" in s2.error.reason.lower()
    np.testing.assert_array_equal(rows1, rows2)
    assert len(rows1) == 4  # the rows at 0, 0.5, 1, 1.5 s
