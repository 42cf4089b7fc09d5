"""The bundled MuJoCo pendulum (plant ``pendulum_mujoco``) against cosim's own pendulum FMU, and
the paper's pendulum experiments on it (learning on against learning off, same start and seed).

Two independent codes -- MuJoCo's RK4 on its recursive multibody formulation and our CasADi
RK4 on Bogdanov's closed-form equations -- share only the published parameters (Bogdanov 2004).
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

from test_pendulum_fmu import Plant  # noqa: E402

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
H = 0.01  # s
FORCES = [3.0 * math.sin(4.0 * k * H) - 1.0 for k in range(200)]  # N, 2 s
OURS = ["x", "theta1", "theta2", "v", "omega1", "omega2", "der_v", "der_omega1", "der_omega2"]
THEIRS = ["cart.q", "hinge1.q", "theta2", "cart.qd", "hinge1.qd", "omega2", "der_cart.qd",
          "der_hinge1.qd", "alpha2[1]"]


@pytest.fixture(scope="module", autouse=True)
def _cache(tmp_path_factory):
    os.environ.setdefault("COSIM_FMU_CACHE", str(tmp_path_factory.mktemp("fmu_cache")))


def test_registered_as_a_plant():
    from cosim import registry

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
    from cosim.cli import main

    out = tmp_path / tag
    args = ["run", str(SCENARIOS / scenario), "--out", str(out), "--quiet", "--no-plots"]
    for s in sets:
        args += ["--set", s]
    assert main(args) == 0
    return json.loads((out / "metrics.json").read_text())


def _nmpc_pair(tmp_path, seed, *sets):
    seeded = [f"seed={seed}", f"components.ctrl.parameters.seed={seed}", *sets]
    on = _run("pendulum_mujoco_nmpc_adaptive.toml", tmp_path, f"on{seed}", *seeded)
    off = _run("pendulum_mujoco_nmpc_adaptive.toml", tmp_path, f"off{seed}", *seeded,
               "components.ctrl.parameters.adaptive=false")
    return on, off


def test_adaptive_nmpc_on_mujoco_pendulum_short(tmp_path):
    """2 s of the adaptive NMPC scenario: the network already cuts the cost below 0.7x."""
    on, off = _nmpc_pair(tmp_path, 0, "simulation.stop_time=2.0")
    assert on["regulation_cost"] <= 0.7 * off["regulation_cost"]
    assert on["solver_failures"] == 0


@pytest.mark.slow
def test_adaptive_nmpc_on_mujoco_pendulum_three_seeds(tmp_path):
    for seed in (0, 1, 2):
        on, off = _nmpc_pair(tmp_path, seed)
        assert on["solver_failures"] == 0
        assert on["regulation_cost"] <= 0.7 * off["regulation_cost"], seed
        assert on["prediction_error_last"] < 0.1 * on["prediction_error_first"]


@pytest.mark.slow
def test_neural_beats_lqr_on_mujoco_pendulum_at_longest_window(tmp_path):
    """Neural (window 1.5 s) against the LQR of the window sweep, on the same MuJoCo plant."""
    import tomllib

    neural = _run("pendulum_mujoco_neural.toml", tmp_path, "neural")
    frozen = _run("pendulum_mujoco_neural.toml", tmp_path, "frozen",
                  "components.ctrl.parameters.learning_rate=0",
                  "components.ctrl.parameters.defect_learning_rate=0")
    from cosim.runner import run_scenario

    sweep = tomllib.loads((SCENARIOS / "pendulum_mujoco_window_sweep.toml").read_text())
    lqr_set = dict(sweep["sweep"]["controller"][0]["set"])  # the sweep's "lqr" rows
    lqr_set["output.variables"] = sweep["output"]["variables"]
    run_scenario(SCENARIOS / "pendulum_mujoco_neural.toml", tmp_path / "lqr", overrides=lqr_set,
                 plots=False)
    lqr = json.loads((tmp_path / "lqr" / "metrics.json").read_text())
    assert neural["regulation_cost"] <= 0.9 * lqr["regulation_cost"]
    assert neural["regulation_cost"] < frozen["regulation_cost"]
