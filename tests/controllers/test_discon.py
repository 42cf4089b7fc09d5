"""DISCON (Bladed avrSWAP) interface driving the installed NREL ROSCO library: steady
regulation on an independent one-DOF rotor, independent instances per process, files, errors."""
import math
import os
from importlib.metadata import entry_points
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from cosim.controllers.turbine.discon import (
    REC,
    DisconController,
    DisconLibrary,
    RoscoController,
    rosco_paths,
)
from cosim.core.component import ComponentError

try:
    LIB, INFILE = rosco_paths()
except FileNotFoundError as exc:  # pragma: no cover - depends on the machine
    pytest.skip(f"ROSCO not available: {exc}", allow_module_level=True)

# the shared one-DOF test rotor
from tests.controllers.test_turbine_pi import RATED_GEN, OneDofRotor, closed_loop  # noqa: E402

CP = INFILE.parent / "Cp_Ct_Cq.NREL5MW.txt"
RATED_TORQUE = 5.0e6 / (0.944 * RATED_GEN)  # ROSCO: VS_RtPwr 5 MW, VS_GenEff 94.4 %


def _pitch_eq(rotor, v):
    """Pitch at which the rotor at rated speed absorbs the rated mechanical power (same table)."""
    w = RATED_GEN / 97
    return brentq(lambda th: rotor.aero_torque(w, v, th) * w - RATED_TORQUE * RATED_GEN, 0.0, 0.6)


def test_rosco_paths_found():
    assert LIB.name == "libdiscon.so" and INFILE.name == "DISCON.IN"
    assert CP.is_file()


def test_rosco_regulates_rated_speed_at_15ms():
    rotor = OneDofRotor(CP, omega0=0.97 * RATED_GEN / 97, pitch0=math.radians(5.0))
    r = closed_loop(RoscoController("ctrl"), rotor, lambda t: 15.0, 90.0)
    late = r["t"] > 60.0
    err = r["gen_speed"][late] / RATED_GEN - 1.0
    assert abs(err.mean()) < 0.002 and np.abs(err).max() < 0.005
    assert r["pitch"][late].mean() == pytest.approx(_pitch_eq(rotor, 15.0), abs=math.radians(0.3))
    assert r["torque"][late].mean() == pytest.approx(RATED_TORQUE, rel=0.005)
    # ROSCO's own limits: pitch rate 0.1745 rad/s, torque <= VS_MaxTq 47,402.9 N m
    assert np.all(np.abs(np.diff(r["pitch"])) <= 0.1745 * 0.05 + 1e-6)
    assert r["torque"].max() <= 47402.9 + 1.0 and r["pitch"].min() >= -1e-6


def test_two_instances_in_one_process_are_independent():
    solo = closed_loop(RoscoController("a"), OneDofRotor(CP, RATED_GEN / 97, 0.15),
                       lambda t: 15.0, 20.0)
    # now two controllers live at once, stepped alternately on two rotors
    ca, cb = RoscoController("a"), RoscoController("b")
    ra, rb = OneDofRotor(CP, RATED_GEN / 97, 0.15), OneDofRotor(CP, RATED_GEN / 97, 0.25)
    h, pitches = 0.05, []
    for c, r, v in ((ca, ra, 15.0), (cb, rb, 20.0)):
        c.setup(0.0)
        c.set_inputs(r.measurements(v))
        c.init_outputs(0.0)
    try:
        for n in range(400):
            for c, r, v in ((ca, ra, 15.0), (cb, rb, 20.0)):
                c.set_inputs(r.measurements(v))
                c.step(n * h, h)
                r.advance(h, v, c.outputs["pitch_command"], c.outputs["gen_torque_command"])
            pitches.append(ca.outputs["pitch_command"])
    finally:
        ca.terminate(); cb.terminate()
    np.testing.assert_array_equal(np.array(pitches), solo["pitch"])  # unaffected by b
    assert rb.omega * 97 / RATED_GEN == pytest.approx(1.0, abs=0.01)
    assert rb.pitch > ra.pitch + math.radians(3)  # 20 m/s needs more pitch than 15 m/s


def _init_swap(lib, dt=0.05):
    lib[REC["status"]] = 0
    lib[REC["dt"]] = dt
    lib[REC["gen_speed"]] = RATED_GEN
    lib[REC["rotor_speed"]] = RATED_GEN / 97
    lib[REC["wind_speed"]] = 15.0
    lib[REC["num_blades"]] = 3
    for r in ("pitch1", "pitch2", "pitch3"):
        lib[REC[r]] = 0.18


def test_static_state_is_why_each_instance_loads_a_copy(tmp_path):
    lib = DisconLibrary(LIB, INFILE, tmp_path / "x.SvD", copy=True)
    try:
        _init_swap(lib)
        assert lib.call()[0] >= 0
        fail, msg = lib.call()  # iStatus = 0 again on the same loaded copy
        assert fail < 0 and "already been loaded" in msg
    finally:
        lib.close()


def test_second_instance_without_copy_is_refused():
    a = RoscoController("a", copy_library=False)
    b = RoscoController("b", copy_library=False)
    try:
        a.setup(0.0)
        with pytest.raises(ComponentError, match="already loaded without a copy.*'a'.*copy_library"):
            b.setup(0.0)
    finally:
        a.terminate(); b.terminate()


def test_output_dir_gets_the_debug_file(tmp_path):
    out = tmp_path / "run"
    c = RoscoController("ctrl", output_dir=str(out), logging_level=1, outname="rosco")
    closed_loop(c, OneDofRotor(CP, RATED_GEN / 97, 0.18), lambda t: 15.0, 2.0)
    dbg = out / "rosco.RO.dbg"
    assert dbg.is_file()
    rows = [ln for ln in dbg.read_text().splitlines() if ln.strip()[:1].isdigit()]
    assert len(rows) >= 39  # one row per call (40 steps)
    patched = (out / "rosco.IN").read_text()
    assert str(CP.resolve()) in patched
    # what ROSCO printed at its first call is kept off the terminal, in the component and a log
    assert "Running ROSCO" in c.init_output
    assert "Running ROSCO" in (out / "rosco.init.log").read_text()


def test_temporary_workdir_removed_and_no_debug_files_by_default():
    c = RoscoController("ctrl")
    rotor = OneDofRotor(CP, RATED_GEN / 97, 0.18)
    c.setup(0.0)
    try:
        workdir = Path(c.workdir)
        for n in range(5):
            c.set_inputs(rotor.measurements(15.0))
            c.step(n * 0.05, 0.05)
        assert workdir.is_dir()
        assert not list(workdir.glob("*.dbg*"))  # LoggingLevel 0 in the patched infile
        assert "0                   ! LoggingLevel" in (workdir / "discon.IN").read_text()
    finally:
        c.terminate()
    assert c.workdir is None and not workdir.exists()


def test_controller_errors_are_reported(tmp_path):
    c = RoscoController("ctrl")
    c.setup(0.0)
    try:
        c.set_inputs({"gen_speed": RATED_GEN, "rotor_speed": RATED_GEN / 97, "wind_speed": 15.0})
        with pytest.raises(ComponentError, match="DT must be greater than zero"):
            c.step(0.0, 0.0)
    finally:
        c.terminate()
    with pytest.raises(FileNotFoundError, match="nowhere.IN"):
        DisconController("x", infile=str(tmp_path / "nowhere.IN")).setup(0.0)
    libm = Path("/lib/x86_64-linux-gnu/libm.so.6")
    if libm.is_file():
        with pytest.raises(ComponentError, match="exports no DISCON symbol"):
            DisconController("x", library=str(libm), logging_level=-1).setup(0.0)


def test_entry_points_registered():
    eps = {e.name: e for e in entry_points(group="cosim.controllers")}
    for name, cls in (("discon", DisconController), ("rosco", RoscoController)):
        assert name in eps, f"entry point {name} missing (pip install -e /work/main --no-deps)"
        assert eps[name].load() is cls
    from cosim.controllers.turbine.pi import TurbinePI
    assert eps["turbine_pi"].load() is TurbinePI


def test_wind_ecg_scenario_runs_with_rosco(tmp_path):
    from cosim.run.scenario_runner import run_scenario
    from cosim.scenario.scenario_file import load_scenario
    from cosim.sweep.parameter_sweep import combinations, parse_axes

    path = Path(__file__).resolve().parents[2] / "scenarios" / "wind_ecg.toml"
    ov = next(o for lab, o in combinations(parse_axes(load_scenario(path)["sweep"]))
              if lab["controller"] == "rosco")
    res = run_scenario(path, tmp_path, {**ov, "simulation.stop_time": 45.0})
    assert res.error is None, res.error
    assert 0.0 < res.metrics["rotor_speed_overshoot"] < 0.5
    assert res.metrics["discon_calls"] == 900


def test_first_calls_in_threads_restore_stdout_and_each_keep_their_banner():
    """ROSCO's first call prints through file descriptor 1, which is the process's: calls from
    several threads at once (a threaded sweep) must each capture their own banner and leave
    descriptor 1 the file it was."""
    import threading

    before = os.fstat(1)
    ctrls = [RoscoController(f"c{k}") for k in range(4)]
    rotors = [OneDofRotor(CP, RATED_GEN / 97, 0.15) for _ in ctrls]
    barrier = threading.Barrier(len(ctrls))
    errors = []

    def first_call(c, r):
        try:
            c.setup(0.0)
            c.set_inputs(r.measurements(15.0))
            c.init_outputs(0.0)
            barrier.wait()
            c.step(0.0, 0.05)  # ROSCO's first call (status 0) prints its banner
        except Exception as exc:  # pragma: no cover - reported below
            errors.append(exc)

    threads = [threading.Thread(target=first_call, args=cr) for cr in zip(ctrls, rotors)]
    try:
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        for c in ctrls:
            c.terminate()
    assert not errors
    after = os.fstat(1)
    assert (after.st_dev, after.st_ino) == (before.st_dev, before.st_ino)
    assert all(c.init_output.count("Running ROSCO") == 1 for c in ctrls), \
        [c.init_output.count("Running ROSCO") for c in ctrls]


def test_what_rosco_prints_is_written_out_when_the_controller_ends(tmp_path, capfd):
    """ROSCO with logging on prints a status line every few seconds into gfortran's stdout
    buffer; it must reach descriptor 1 when the controller ends, not when the process exits
    (after everything else, e.g. pytest's summary)."""
    c = RoscoController("ctrl", output_dir=str(tmp_path / "run"), logging_level=1)
    closed_loop(c, OneDofRotor(CP, RATED_GEN / 97, 0.18), lambda t: 15.0, 30.0)
    assert "Generator speed" in capfd.readouterr().out
