"""The bundled MuJoCo pendulum (plant ``pendulum_mujoco``) against cosim's own pendulum FMU, and
the paper's pendulum experiments on it (learning on against learning off, same start and seed).

Two independent codes -- MuJoCo's RK4 on its recursive multibody formulation and our CasADi
RK4 on Bogdanov's closed-form equations -- share only the published parameters (Bogdanov 2004).
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

from tests.fmus.test_pendulum_fmu import Plant  # noqa: E402

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
H = 0.01  # s
FORCES = [3.0 * math.sin(4.0 * k * H) - 1.0 for k in range(200)]  # N, 2 s
OURS = ["x", "theta1", "theta2", "v", "omega1", "omega2", "der_v", "der_omega1", "der_omega2"]
THEIRS = ["cart.q", "hinge1.q", "theta2", "cart.qd", "hinge1.qd", "omega2", "der_cart.qd",
          "der_hinge1.qd", "alpha2[1]"]


def test_registered_as_a_plant():
    from cosim.core import registry

    path = Path(registry.lookup("plant", "pendulum_mujoco")())
    assert path.is_file() and path.suffix == ".fmu"


def test_mujoco_and_cosim_pendulum_give_the_same_open_loop_trajectory():
    """Joint springs, dampers and cart friction set equal in both: states and accelerations
    agree over 2 s (the links swing through more than a radian) to 1e-8."""
    from cosim.fmus.mujoco_pendulum import build as build_mujoco
    from cosim.fmus.pendulum import build as build_ours

    k1, k2, c1, c2, cf = 2.0, 1.0, 0.05, 0.03, 0.3
    ours = Plant(build_ours(), dict(k1=k1, k2=k2, c1=c1, c2=c2, cart_friction=cf,
                                    theta1_0=0.1, theta2_0=-0.05, internal_step=1e-3))
    theirs = Plant(build_mujoco(), {"hinge1.stiffness": k1, "hinge2.stiffness": k2,
                                    "hinge1.damping": c1, "hinge2.damping": c2,
                                    "cart.damping": cf, "hinge1.q_0": 0.1,
                                    "hinge2.q_0": -0.15})  # relative angle theta2 - theta1
    a, b = [], []
    for u in FORCES:
        ours.step(H, u)
        theirs.step(H, u)
        a.append(ours.get(OURS))
        b.append(theirs.get(THEIRS))
    ours.close()
    theirs.close()
    a, b = np.array(a), np.array(b)
    assert np.ptp(a[:, 1]) > 1.0  # a large motion, not a linear one
    np.testing.assert_allclose(b, a, rtol=0, atol=1e-8)


def _run(scenario, tmp_path, tag, *sets):
    from cosim.commands.cli import main

    out = tmp_path / tag
    args = ["run", str(SCENARIOS / scenario), "--out", str(out), "--quiet", "--no-plots"]
    for s in sets:
        args += ["--set", s]
    assert main(args) == 0
    return json.loads((out / "metrics.json").read_text())


RLS = "components.ctrl.parameters.defect_update=rls"


def _nmpc_run(tmp_path, seed, tag, *sets):
    seeded = [f"seed={seed}", f"components.ctrl.parameters.seed={seed}", *sets]
    return _run("pendulum_mujoco_nmpc_adaptive.toml", tmp_path, f"{tag}{seed}", *seeded)


def _robust_lqr(tmp_path, stop_time):
    """The stabilising non-learning baseline: an LQR of the reduced model whose weights (cart
    velocity 10, r = 0.01) keep the linearised MuJoCo mismatch stable (closed-loop poles at
    most -0.29 1/s; the scenario's q, r: +0.29, a limit cycle of 0.4 rad), on the same plant,
    start and metric.  Returns its metrics and the largest |theta1| over the last second."""
    import tomllib

    from cosim.run.scenario_runner import run_scenario

    sc = tomllib.loads((SCENARIOS / "pendulum_mujoco_nmpc_adaptive.toml").read_text())
    ctrl = {"controller": "lqr", "step": 0.02,
            "parameters": {"model": "pendulum", "q": [10.0, 50.0, 50.0, 10.0, 1.0, 1.0],
                           "r": [0.01]}}
    res = run_scenario(SCENARIOS / "pendulum_mujoco_nmpc_adaptive.toml", tmp_path / "lqr",
                       overrides={"components.ctrl": ctrl, "simulation.stop_time": stop_time,
                                  "connections": [c for c in sc["connections"]
                                                  if "-> ctrl.der_" not in c],
                                  "output.variables": [v for v in sc["output"]["variables"]
                                                       if v.startswith("plant.")] + ["ctrl.force"]},
                       plots=False)
    t, th = np.asarray(res.series["time"]), np.asarray(res.series["plant.hinge1.q"])
    return res.metrics, float(np.abs(th[t >= t[-1] - 1.0]).max())


def test_adaptive_nmpc_on_mujoco_pendulum_short(tmp_path):
    """2 s, output-layer RLS (defect_update = "rls", its defaults): cost at most 0.85 x the
    stabilising LQR's (measured 19.2 against 24.6; learning off: 56.5, the pendulum going)."""
    lqr, _ = _robust_lqr(tmp_path, 2.0)
    on = _nmpc_run(tmp_path, 0, "on", "simulation.stop_time=2.0", RLS)
    assert on["regulation_cost"] <= 0.85 * lqr["regulation_cost"]
    assert on["solver_failures"] == 0


@pytest.mark.slow
def test_adaptive_nmpc_on_mujoco_pendulum_three_seeds(tmp_path):
    """5 s, three network seeds: RLS below the stabilising LQR on every seed (seed 0: 20.5,
    seed 2: 23.9, against 24.9; learning off loses the pendulum)."""
    lqr, lqr_tail = _robust_lqr(tmp_path, 5.0)
    assert lqr_tail < 0.05                       # the baseline is stabilising
    for seed in (0, 1, 2):
        on = _nmpc_run(tmp_path, seed, "on", RLS)
        assert on["solver_failures"] == 0
        assert on["regulation_cost"] < lqr["regulation_cost"], seed
        assert on["prediction_error_last"] < on["prediction_error_untrained_last"], seed


@pytest.mark.slow
def test_neural_beats_lqr_on_mujoco_pendulum_at_longest_window(tmp_path):
    """Neural (window 1.5 s) against the LQR of the window sweep, on the same MuJoCo plant."""
    import tomllib

    neural = _run("pendulum_mujoco_neural.toml", tmp_path, "neural")
    frozen = _run("pendulum_mujoco_neural.toml", tmp_path, "frozen",
                  "components.ctrl.parameters.learning_rate=0",
                  "components.ctrl.parameters.defect_learning_rate=0")
    from cosim.run.scenario_runner import run_scenario

    sweep = tomllib.loads((SCENARIOS / "pendulum_mujoco_window_sweep.toml").read_text())
    lqr_set = dict(sweep["sweep"]["controller"][0]["set"])  # the sweep's "lqr" rows
    lqr_set["output.variables"] = sweep["output"]["variables"]
    run_scenario(SCENARIOS / "pendulum_mujoco_neural.toml", tmp_path / "lqr", overrides=lqr_set,
                 plots=False)
    lqr = json.loads((tmp_path / "lqr" / "metrics.json").read_text())
    assert neural["regulation_cost"] <= 0.9 * lqr["regulation_cost"]
    assert neural["regulation_cost"] < frozen["regulation_cost"]
