"""TurbineNMPC (controllers/turbine_nmpc.py): references against operating_point, the power
re-parametrisation against the torque model, a short closed loop on the bundled NREL 5-MW plant
FMU (speed regulated near rated, pitch-rate and torque bounds respected) and, marked slow, the
paper's gust (ECG 10.6 -> 25 m/s) against the baseline PI."""
import math

import numpy as np
import pytest

import cosim.models
from cosim.controllers.turbine.nmpc import (
    OperatingTable,
    TurbineNMPC,
    operating_reference,
    power_controlled_model,
    wind_estimator,
)
from cosim.models.turbine.operating import operating_point
from cosim.models.turbine.params import DEG, turbine_params

P5 = turbine_params("nrel5mw")
OMEGA_R = P5.rated_rotor_speed

STATES = ("rotor_speed", "tower_top_disp", "tower_top_vel", "pitch", "pitch_rate", "gen_torque")
NMPC_CONNECTIONS = [
    "wind.wind_speed -> plant.wind_speed", "wind.wind_speed -> ctrl.wind_speed",
    *[f"plant.{s} -> ctrl.{s}" for s in STATES],
    *[f"plant.der_{s} -> ctrl.der_{s}" for s in STATES],
    "ctrl.pitch_command -> plant.pitch_command",
    "ctrl.gen_torque_command -> plant.gen_torque_command",
]
PI_CONNECTIONS = [
    "wind.wind_speed -> plant.wind_speed", "plant.gen_speed -> ctrl.gen_speed",
    "plant.pitch -> ctrl.pitch", "ctrl.pitch_command -> plant.pitch_command",
    "ctrl.gen_torque_command -> plant.gen_torque_command",
]


@pytest.mark.parametrize("wind", [12.0, 16.0, 18.5, 24.0])
def test_reference_matches_operating_point(wind):
    ctrl = TurbineNMPC("ctrl")
    x_ref, u_ref = ctrl.schedule.at(wind)
    op = operating_point("nrel5mw", wind)          # grid nodes: exact
    assert x_ref[0] == pytest.approx(op["rotor_speed"], rel=1e-12)
    assert x_ref[0] == pytest.approx(OMEGA_R, rel=1e-9)       # region 3: rated speed
    assert x_ref[3] == pytest.approx(op["pitch"], abs=1e-12)
    assert x_ref[5] == pytest.approx(op["gen_torque"], rel=1e-12)
    assert u_ref[0] == pytest.approx(op["pitch"], abs=1e-12)
    power = P5.gear_ratio * op["gen_torque"] * op["rotor_speed"]
    assert u_ref[1] == pytest.approx(power, rel=1e-12)
    # steady tower deflection = model thrust / tower stiffness
    m = cosim.models.reduced_model("nrel5mw")
    thrust = float(m.params.aero(x_ref, [wind])[1])
    assert x_ref[1] == pytest.approx(thrust / P5.tower_stiffness, rel=1e-9)


def test_reference_between_grid_nodes():
    for wind in (14.3, 17.8, 21.1):
        om, th, tg = operating_reference("nrel5mw", wind)
        op = operating_point("nrel5mw", wind)
        assert th == pytest.approx(op["pitch"], abs=0.2 * DEG)   # linear interpolation on 0.5 m/s
        assert tg == pytest.approx(op["gen_torque"], rel=1e-9)
        assert om == pytest.approx(op["rotor_speed"], rel=1e-9)


def test_filled_table_is_cached_by_content(tmp_path, monkeypatch):
    """fill() computes every node once and writes them; a second table reads the same floats
    without building the BEM rotor; the nodes equal operating_point's; a corrupt file is
    recomputed; another turbine has another file."""
    monkeypatch.setenv("COSIM_JIT_CACHE", str(tmp_path))
    first = OperatingTable("nrel5mw")
    first.fill()
    path = first.table_cache_path()
    assert path.exists() and path.parent == tmp_path
    second = OperatingTable("nrel5mw")
    second.fill()
    assert second._points is None                 # nothing computed
    assert second._nodes == first._nodes and len(first._nodes) == 55
    for wind in (12.0, 18.5):
        op = operating_point("nrel5mw", wind)
        assert second(wind) == (op["rotor_speed"], op["pitch"], op["gen_torque"])
    assert OperatingTable("windpact15").table_cache_path() != path
    path.write_text("not json")
    third = OperatingTable("nrel5mw")
    third.fill()
    assert third._nodes == first._nodes


def test_power_model_equals_torque_model():
    base = cosim.models.reduced_model("nrel5mw")
    pm = power_controlled_model(base)
    rng = np.random.default_rng(0)
    for _ in range(5):
        x = np.array([OMEGA_R * rng.uniform(0.8, 1.2), 0.3, 0.05, 0.2, 0.01, 4.0e4])
        th, P, w = 0.25, rng.uniform(3e6, 5.5e6), rng.uniform(12, 24)
        tq = P / (P5.gear_ratio * x[0])
        np.testing.assert_allclose(np.array(pm.f(x, [th, P], [w])).ravel(),
                                   np.array(base.f(x, [th, tq], [w])).ravel(), rtol=1e-12)
    # box bounds: power <= rated shaft power, pitch rate 8 deg/s
    assert pm.u_ub[1] == pytest.approx(P5.rated_gen_torque * P5.gear_ratio * OMEGA_R)
    assert pm.du_ub[0] == pytest.approx(8 * DEG)
    assert TurbineNMPC("c", power_max=4e6).model.u_ub[1] == 4e6


def test_wind_estimator_inverts_the_rotor_equation():
    """The estimate v solves J dOmega/dt = M_a(v) - N T_g, with dOmega/dt from the model's f."""
    pm = power_controlled_model(cosim.models.reduced_model("nrel5mw"))
    est = wind_estimator(pm)
    for v, om, th, tg, vt in ((13.0, 1.20, 0.10, 40e3, 0.1), (17.5, 1.30, 0.22, 43e3, -0.2),
                              (23.0, 1.25, 0.35, 41e3, 0.0)):
        x = np.array([om, 0.2, vt, th, 0.0, tg])
        acc = float(pm.f(x, [th, P5.gear_ratio * tg * om], [v])[0])   # torque cmd = tg
        assert float(est(x, acc, v + 2.5)) == pytest.approx(v, abs=1e-3)
        assert float(est(x, acc, v - 2.5)) == pytest.approx(v, abs=1e-3)


def test_rejects_non_turbine_model():
    with pytest.raises(ValueError, match="not a turbine"):
        TurbineNMPC("ctrl", model="pendulum")


def _scenario(controller, connections, wind_source, wind_params, stop, plant_params,
              ctrl_params=None, extra=None):
    """A scenario dict: plant, wind, ctrl (and the ``extra`` components)."""
    if controller == "nmpc_turbine" and connections is NMPC_CONNECTIONS:
        ctrl_params = {"information": "plant_states", **(ctrl_params or {})}
    sc = {
        "name": "turbine_nmpc_test", "seed": 0, "connections": connections,
        "simulation": {"stop_time": stop, "step": 0.05, "algorithm": "gauss-seidel"},
        "components": {
            "plant": {"plant": "nrel5mw", "parameters": plant_params},
            "wind": {"source": wind_source, "parameters": wind_params},
            "ctrl": {"controller": controller, "step": 0.05, "parameters": ctrl_params or {}},
        },
        "metrics": {"rotor_speed_overshoot": {"kind": "max", "signal": "plant.rotor_speed",
                                              "reference": OMEGA_R}},
        "output": {"plots": False},
    }
    sc["components"].update(extra or {})
    return sc


def test_short_closed_loop_regulates_and_respects_bounds(tmp_path):
    from cosim.run.scenario_runner import run_scenario
    # start 4 % over rated speed at the 16 m/s operating point with a 2 deg pitch error
    op = operating_point("nrel5mw", 16.0)
    sc = _scenario("nmpc_turbine", NMPC_CONNECTIONS, "wind_steady", {"speed": 16.0}, 25.0,
                   {"rotor_speed_0": 1.04 * OMEGA_R, "pitch_0": op["pitch"] - 2 * DEG,
                    "gen_torque_0": P5.rated_gen_torque, "init_steady": 1})
    res = run_scenario(sc, tmp_path / "run")
    assert res.ok, res.error
    import pandas as pd
    d = pd.read_csv(tmp_path / "run" / "results.csv")
    t = d["time"].to_numpy()
    om = d["plant.rotor_speed"].to_numpy()
    late = t >= 15.0
    assert np.max(np.abs(om[late] / OMEGA_R - 1)) < 0.01
    assert abs(np.mean(om[late]) / OMEGA_R - 1) < 0.003
    # pitch rate (plant state and command) within 8 deg/s
    assert np.max(np.abs(d["plant.pitch_rate"])) <= 8 * DEG * 1.001
    h = np.diff(t)
    # the command is piecewise constant on the 0.2 s NLP grid: each jump <= 8 deg/s x 0.2 s
    assert np.max(np.abs(np.diff(d["ctrl.pitch_command"]))) <= 8 * DEG * 0.2 * 1.001
    # torque command within limits and rate limit; power command at most rated shaft power
    tq = d["ctrl.gen_torque_command"].to_numpy()
    assert tq.min() >= 0.0 and tq.max() <= P5.gen_torque_max + 1e-6
    assert np.max(np.abs(np.diff(tq) / h)) <= P5.gen_torque_rate_max * 1.001
    p_rated = P5.rated_gen_torque * P5.gear_ratio * OMEGA_R
    assert d["ctrl.gen_power_command"].max() <= p_rated * (1 + 1e-9)
    # the torque sent is P / (N Omega) of the measured speed
    k = len(t) // 2
    p_k = d["ctrl.gen_power_command"][k]
    assert tq[k] == pytest.approx(p_k / (P5.gear_ratio * om[k]), rel=1e-6)
    m = res.metrics
    assert m["ctrl"]["n_solves"] >= 120
    assert m["ctrl"]["solver_failures"] <= 5
    assert math.isfinite(m["ctrl"]["solve_time_median_ms"])


@pytest.mark.slow
def test_gust_overshoot_below_half_of_pi(tmp_path):
    """Paper Fig. 2: ECG 10.6 -> 25 m/s in 10 s; NMPC overshoot <= 0.5 x the baseline PI's."""
    from cosim.run.scenario_runner import run_scenario
    plant = {"rotor_speed_0": 1.2348, "pitch_0": 0.0, "gen_torque_0": 36100.0, "init_steady": 1}
    gust = {"preset": "paper", "start_time": 20.0}
    over = {}
    for name, ctrl, conns in (("pi", "turbine_pi", PI_CONNECTIONS),
                              ("nmpc", "nmpc_turbine", NMPC_CONNECTIONS)):
        res = run_scenario(_scenario(ctrl, conns, "wind_ecg", gust, 60.0, plant), tmp_path / name)
        assert res.ok, res.error
        over[name] = res.metrics["rotor_speed_overshoot"]
    assert over["pi"] > 0.1
    assert over["nmpc"] <= 0.5 * over["pi"]


def test_pi_fallback_flies_the_turbine_when_every_solve_fails(tmp_path):
    """fallback = "pi": with a solver that cannot succeed (1 iteration), every window is flown by
    the baseline PI running alongside, which regulates rated speed as the PI alone does."""
    import pandas as pd

    from cosim.run.scenario_runner import run_scenario

    op = operating_point("nrel5mw", 16.0)
    plant = {"rotor_speed_0": OMEGA_R, "pitch_0": op["pitch"], "gen_torque_0": P5.rated_gen_torque,
             "init_steady": 1}
    sc = _scenario("nmpc_turbine", NMPC_CONNECTIONS, "wind_steady", {"speed": 16.0}, 20.0, plant,
                   {"fallback": "pi", "max_iter": 1})
    res = run_scenario(sc, tmp_path / "run")
    assert res.ok, res.error
    m = res.metrics["ctrl"]
    assert m["solver_failures"] == m["n_solves"] > 0
    d = pd.read_csv(tmp_path / "run" / "results.csv")
    late = d["time"] >= 10.0
    om = d["plant.rotor_speed"][late].to_numpy()
    assert np.max(np.abs(om / OMEGA_R - 1)) < 0.01
    with pytest.raises(ValueError, match="fallback.*must be one of .hold., .pi."):
        TurbineNMPC("ctrl", fallback="lqr")
