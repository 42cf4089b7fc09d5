"""FMU paths no Python tool here can export, on FMUs hand-written in C (tests/helpers/fmu_sources, built
by tests/helpers/c_fmus.py with gcc): FMI 2.0 Model Exchange with state events (a bouncing ball against
its analytic solution) and FMI 3.0 Co-Simulation (an exactly integrated Dahlquist equation against
its closed-form solution, a tunable-parameter event, an error status from doStep through
``cosim run``, feedthrough read from the ModelStructure) and ``cosim inspect`` on both."""
from __future__ import annotations

import csv
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from cosim.commands.cli import main
from cosim.core.errors import AlgebraicLoopError
from cosim.core.signals import Constant, Step
from cosim.core.system import Connection, Event
from cosim.fmi import FMUComponent, FMUInputError
from cosim.master.execution import Execution as Master
from cosim.master.observers import Recorder
from tests.helpers import c_fmus, run_cli

_build = c_fmus.built


@pytest.fixture(scope="session")
def dahlquist_fmu(tmp_path_factory) -> Path:
    """FMI 3.0 CS der(x) = -k x + u (k = 1, x0 = 1), output x without declared dependencies."""
    return _build(tmp_path_factory, c_fmus.dahlquist)


@pytest.fixture(scope="session")
def dahlquist_ft_fmu(tmp_path_factory) -> Path:
    """As dahlquist_fmu plus the output y = x + d u declared as depending on u."""
    return _build(tmp_path_factory, c_fmus.dahlquist, feedthrough=True)


# ----------------------------------------------------------------- FMI 2.0 Model Exchange
G = c_fmus.G
ball_reference = c_fmus.ball_reference


def run_ball(fmu, stop=3.0, h=0.01, parameters=None, events=()):
    ball = FMUComponent("ball", fmu, parameters=parameters, rtol=1e-8)
    rec = Recorder(None, [("ball", "h"), ("ball", "v")])
    s = Master({"ball": ball}, [], step=h, stop_time=stop, events=events, observers=[rec]).run()
    assert s.error is None, s.error
    return rec.array()


def bounce_times_from_samples(a, ref_bounces):
    """Each flight's bounce time, reconstructed from the first sample (h_s, v_s) inside it:
    h_s = v_s tau + g tau^2 / 2 gives the time tau since the bounce."""
    found = []
    for tk, tnext in zip(ref_bounces[:-1], ref_bounces[1:]):
        i = np.flatnonzero((a[:, 0] > tk + 1e-3) & (a[:, 0] < tnext - 1e-3))[0]
        t, hs, vs = a[i]
        tau = (-vs + math.sqrt(vs * vs + 2 * G * hs)) / G
        found.append(t - tau)
    return np.array(found)


def test_bouncing_ball_matches_analytic_solution(bouncing_ball_fmu):
    a = run_ball(bouncing_ball_fmu)
    bounces, speeds, state = ball_reference(3.0, 1.0, lambda t: 0.7)
    assert len(bounces) == 11 and speeds[-1] == 0.0  # the 11th rebound is below v_min: rest
    assert bounces[0] == pytest.approx(math.sqrt(2 / G))
    assert bounces[1] - bounces[0] == pytest.approx(2 * 0.7 * math.sqrt(2 * G) / G)
    ref = np.array([state(t) for t in a[:, 0]])
    np.testing.assert_allclose(a[:, 1], ref[:, 0], atol=1e-4)
    np.testing.assert_allclose(a[:, 2], ref[:, 1], atol=1e-3)
    # the ball bounces (h stays >= 0 up to the solver's root tolerance) and ends at rest
    assert a[:, 1].min() > -1e-6 and a[-1, 1] == pytest.approx(0.0, abs=1e-12)
    assert a[-1, 2] == 0.0
    measured = bounce_times_from_samples(a, bounces)
    np.testing.assert_allclose(measured, bounces[:-1], atol=1e-4)


def test_bouncing_ball_parameters_and_restitution_event(bouncing_ball_fmu):
    """h0 set before initialisation; e changed mid-flight (between bounces 2 and 3) by an event,
    which puts the ME FMU through event mode: later bounces use the new e."""
    h0, t_ev = 1.5, 1.5
    a = run_ball(bouncing_ball_fmu, stop=2.5, parameters={"h0": h0},
                 events=[Event(t_ev, "ball", "e", 0.5)])
    bounces, _, state = ball_reference(2.5, h0, lambda t: 0.7 if t < t_ev else 0.5)
    assert bounces[1] < t_ev < bounces[2]
    ref = np.array([state(t) for t in a[:, 0]])
    np.testing.assert_allclose(a[:, 1], ref[:, 0], atol=1e-4)
    # with e = 0.7 throughout the third flight would be 1/0.7 times as long as the second
    np.testing.assert_allclose(bounce_times_from_samples(a, bounces), bounces[:-1], atol=1e-4)


def test_bouncing_ball_time_event_between_communication_points(bouncing_ball_fmu):
    """t_catch is announced as nextEventTime: the integration stops exactly there (not at the
    next communication point) and the ball is held at the height it had at t_catch."""
    t_catch = 0.8234  # in the first rebound flight, between communication points
    a = run_ball(bouncing_ball_fmu, stop=1.5, parameters={"t_catch": t_catch})
    _, _, state = ball_reference(1.5, 1.0, lambda t: 0.7)
    h_catch = state(t_catch)[0]
    ref = np.array([state(t) if t < t_catch else (h_catch, 0.0) for t in a[:, 0]])
    np.testing.assert_allclose(a[:, 1:], ref, atol=1e-4)
    # caught at the next communication point, t = 0.83, it would be held ~4 mm lower
    assert abs(state(0.83)[0] - h_catch) > 3e-3
    assert a[-1, 1] == pytest.approx(h_catch, abs=1e-5)


def test_bouncing_ball_fixed_parameter_cannot_change_during_run(bouncing_ball_fmu):
    ball = FMUComponent("ball", bouncing_ball_fmu)
    s = Master({"ball": ball}, [], step=0.1, stop_time=1.0, events=[Event(0.5, "ball", "g", 1.0)]).run()
    assert s.error is not None and s.error.component == "ball"
    assert s.error.time == pytest.approx(0.5) and "not tunable" in s.error.reason


# ---------------------------------------------------------------- FMI 3.0 Co-Simulation
def run_dahlquist(fmu, comps_extra, conns, stop=2.0, h=0.1, parameters=None, events=()):
    plant = FMUComponent("plant", fmu, parameters=parameters)
    assert plant.interface == "cs" and plant.fmi3
    comps = {**comps_extra, "plant": plant}
    rec = Recorder(None, [("plant", "x"), ("plant", "u")])
    s = Master(comps, conns, step=h, stop_time=stop, algorithm="gauss-seidel", events=events,
               observers=[rec]).run()
    assert s.error is None, s.error
    return rec.array()


def test_fmi3_cs_step_response_is_exact(dahlquist_fmu):
    k, x0, U, ts = 2.0, 0.5, 3.0, 0.3
    src = Step("src", initial=0.0, final=U, time=ts)
    a = run_dahlquist(dahlquist_fmu, {"src": src}, [Connection("src", "value", "plant", "u")],
                      parameters={"k": k, "x0": x0})
    t = a[:, 0]
    # closed-form solution of x' = -k x + U 1(t - ts), x(0) = x0 (ts is a communication point)
    exact = x0 * np.exp(-k * t) + np.where(t >= ts - 1e-12, U * (1 - np.exp(-k * (t - ts))) / k, 0.0)
    np.testing.assert_allclose(a[:, 1], exact, rtol=0, atol=1e-12)
    assert a[0, 1] == x0 and a[-1, 1] > 0.95 * U / k  # near its final value U / k


def test_fmi3_cs_tunable_parameter_event(dahlquist_fmu):
    u, k1, k2, te = 1.0, 1.0, 5.0, 1.0
    a = run_dahlquist(dahlquist_fmu, {"src": Constant("src", value=u)},
                      [Connection("src", "value", "plant", "u")], events=[Event(te, "plant", "k", k2)])
    t = a[:, 0]
    x_te = np.exp(-k1 * te) + u * (1 - np.exp(-k1 * te)) / k1
    exact = np.where(
        t <= te + 1e-12,
        np.exp(-k1 * t) + u * (1 - np.exp(-k1 * t)) / k1,
        x_te * np.exp(-k2 * (t - te)) + u * (1 - np.exp(-k2 * (t - te))) / k2,
    )
    np.testing.assert_allclose(a[:, 1], exact, rtol=0, atol=1e-12)
    # without the event the run would still be far from u / k2 = 0.2 at the end
    assert a[-1, 1] == pytest.approx(u / k2, abs=0.01)


def test_fmi3_feedthrough_is_read_from_model_structure(dahlquist_fmu, dahlquist_ft_fmu):
    plain, ft = FMUComponent("a", dahlquist_fmu), FMUComponent("b", dahlquist_ft_fmu)
    assert plain.feedthrough is False and ft.feedthrough is True
    assert FMUComponent("c", dahlquist_ft_fmu, feedthrough=False).feedthrough is False
    # the master uses it: a loop of two feedthrough FMUs is an algebraic loop ...
    loop = lambda out: [Connection("a", out, "b", "u"), Connection("b", out, "a", "u")]
    with pytest.raises(AlgebraicLoopError, match="algebraic loop"):
        Master({"a": FMUComponent("a", dahlquist_ft_fmu), "b": ft}, loop("y"), step=0.1,
               stop_time=1.0, algorithm="gauss-seidel")
    # ... while a loop through state outputs (no feedthrough) is cut and runs in name order:
    # a steps with b's x(0), then b (gauss-seidel) with the x(h) that a just produced
    a_ = FMUComponent("a", dahlquist_fmu, parameters={"x0": 1.0})
    b_ = FMUComponent("b", dahlquist_fmu, parameters={"x0": 0.0})
    rec = Recorder(None, [("a", "x"), ("b", "x")])
    s = Master({"a": a_, "b": b_}, loop("x"), step=0.1, stop_time=0.2, algorithm="gauss-seidel",
               observers=[rec]).run()
    assert s.error is None, s.error
    r = rec.array()
    e = math.exp(-0.1)
    xa1 = 1.0 * e + 0.0 * (1 - e)
    xb1 = 0.0 * e + xa1 * (1 - e)
    np.testing.assert_allclose(r[1, 1:], [xa1, xb1], atol=1e-12)


def test_fmi3_feedthrough_output_uses_current_input(dahlquist_ft_fmu):
    d = 0.5
    plant = FMUComponent("plant", dahlquist_ft_fmu)
    plant.setup(0.0)
    try:
        plant.set_inputs({"u": 2.0})
        plant.step(0.0, 0.1)
        x = math.exp(-0.1) + 2.0 * (1 - math.exp(-0.1))
        assert plant.outputs["x"] == pytest.approx(x, abs=1e-12)
        assert plant.outputs["y"] == pytest.approx(x + d * 2.0, abs=1e-12)
    finally:
        plant.terminate()


def test_fmi3_non_tunable_and_unknown_parameters(dahlquist_fmu):
    with pytest.raises(FMUInputError, match="has no variable 'kk'.*did you mean 'k'"):
        FMUComponent("plant", dahlquist_fmu, parameters={"kk": 1.0})
    with pytest.raises(FMUInputError, match="no Model Exchange interface"):
        FMUComponent("plant", dahlquist_fmu, interface="me")
    plant = FMUComponent("plant", dahlquist_fmu)
    s = Master({"plant": plant}, [], step=0.1, stop_time=1.0, events=[Event(0.5, "plant", "x0", 3.0)]).run()
    assert s.error is not None and "not tunable" in s.error.reason


def test_fmi3_cs_terminate_request_ends_the_run_normally(dahlquist_fmu):
    """doStep from t = 0.5 returns terminateSimulation: the run ends there without an error and
    keeps the row of t = 0.5 (x from the closed form, u = 0: x0 e^{-k t})."""
    plant = FMUComponent("plant", dahlquist_fmu, parameters={"stop_time": 0.5})
    rec = Recorder(None, [("plant", "x")])
    s = Master({"plant": plant}, [], step=0.1, stop_time=1.0, observers=[rec]).run()
    assert s.error is None
    assert s.end_time == pytest.approx(0.5)
    assert s.terminated == "FMU 'plant' requested the end of the simulation at t = 0.5 s (fmi3DoStep)"
    a = rec.array()
    np.testing.assert_allclose(a[:, 0], [0.0, 0.1, 0.2, 0.3, 0.4, 0.5], atol=1e-12)
    np.testing.assert_allclose(a[:, 1], np.exp(-a[:, 0]), atol=1e-12)


FAIL_SCENARIO = """
connections = ["src.value -> plant.u"]
[simulation]
stop_time = 2.0
step = 0.1
[components.src]
source = "constant"
parameters = { value = 1.0 }
[components.plant]
fmu = "dahlquist.fmu"
parameters = { fail_time = 0.5, k = 2.0 }
"""


def test_fmi3_error_status_stops_cosim_run_and_keeps_rows(tmp_path, dahlquist_fmu):
    shutil.copy(dahlquist_fmu, tmp_path / "dahlquist.fmu")
    (tmp_path / "s.toml").write_text(FAIL_SCENARIO)
    out = tmp_path / "o"
    r = run_cli("run", str(tmp_path / "s.toml"), "--out", str(out), "--quiet", "--no-plots")
    assert r.returncode == 1, r.stderr
    assert "component 'plant' failed at t = 0.5 s" in r.stderr
    assert "x left its admissible range at t = 0.5 s" in r.stderr
    assert "Traceback" not in r.stderr
    rows = list(csv.DictReader(open(out / "results.csv")))
    t = np.array([float(x["time"]) for x in rows])
    np.testing.assert_allclose(t, [0.0, 0.1, 0.2, 0.3, 0.4], atol=1e-12)
    x = np.array([float(x["plant.x"]) for x in rows])
    np.testing.assert_allclose(x, np.exp(-2 * t) + (1 - np.exp(-2 * t)) / 2, atol=1e-12)


# ---------------------------------------------------------------------------- inspect
def test_c_fmus_pass_fmpy_validation(bouncing_ball_fmu, dahlquist_fmu, dahlquist_ft_fmu):
    from fmpy.validation import validate_fmu

    for fmu in (bouncing_ball_fmu, dahlquist_fmu, dahlquist_ft_fmu):
        assert validate_fmu(str(fmu)) == [], fmu.name


def _inspect(path, capsys):
    assert main(["inspect", str(path)]) == 0
    out = capsys.readouterr().out
    lines = {l.split()[0]: l.split()[1:] for l in out.splitlines()[2:] if l.strip()}
    return out.splitlines()[0], lines


def test_inspect_lists_variables_of_c_fmus(bouncing_ball_fmu, dahlquist_ft_fmu, capsys):
    head, v = _inspect(bouncing_ball_fmu, capsys)
    assert "FMI 2.0; Model Exchange" in head and head.startswith("BouncingBall")
    assert v["h"][0] == "output" and v["v"][0] == "output" and v["der(h)"][0] == "local"
    assert v["e"][:4] == ["parameter", "tunable", "Real", "0.7"]
    assert v["g"][:2] == ["parameter", "fixed"] and v["h0"][0] == "parameter"
    head, v = _inspect(dahlquist_ft_fmu, capsys)
    assert "FMI 3.0; Co-Simulation" in head and head.startswith("Dahlquist")
    assert v["u"][0] == "input" and v["x"][0] == "output" and v["y"][0] == "output"
    assert v["k"][:3] == ["parameter", "tunable", "Float64"] and v["fail_time"][0] == "parameter"
