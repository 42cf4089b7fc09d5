"""benchmarks/adaptation.py ``--family dm_control``: issue 24's LQR line on MJCF files of the
dm_control suite, which the project does not ship (skipped unless ``$COSIM_DM_CONTROL_SUITE``
names the folder ``dm_control/suite`` of an unzipped dm-control wheel:
``pip download dm-control==1.0.50 --no-deps``).

Reference, independent of the project's code paths: scipy's discrete Riccati solution on
MuJoCo's own one-step map of the plant over the control step, with the case's mismatch written
into the MjModel by hand -- ``mujoco.mjd_transitionFD`` where the file's integrator allows it
(the pendulum's semi-implicit Euler), else central differences of ``mj_step`` (the RK4 files) --
against the project's discrete LQR (``model = "fmu"``, the zero-order hold of MuJoCo's continuous
linearisation) designed on the nominal model and, as ``lqr_true``, on the true plant.
"""
from __future__ import annotations

import os

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are, solve_discrete_lyapunov

from tests.controllers.test_adaptation_benchmark import ac, bench, mujoco_model, one_step_map

KEYS = tuple(ac.DM_CONTROL)
pytestmark = pytest.mark.skipif(
    not os.path.isfile(os.path.join(os.environ.get(ac.DM_CONTROL_ENV, ""), "cartpole.xml")),
    reason=f"the dm_control suite's MJCF files (set {ac.DM_CONTROL_ENV})")


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return bench.wrap_all(KEYS, tmp_path_factory.mktemp("dmc_fmus"))


def reference_map(key: str, h: float, params: dict):
    """(Ad, Bd) of the plant over one control step h: mjd_transitionFD (one physics step of a
    non-RK4 file), else central differences of mj_step (``one_step_map``)."""
    import mujoco

    m = mujoco_model(key, params)
    if m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4 or round(h / m.opt.timestep) != 1:
        return one_step_map(key, h, params=params)
    nx = 2 * m.nv
    A, B = np.zeros((nx, nx)), np.zeros((nx, m.nu))
    mujoco.mjd_transitionFD(m, mujoco.MjData(m), 1e-6, True, A, B, None, None)
    return A, B


@pytest.mark.parametrize("kind", ["lqr", "lqr_true"])
@pytest.mark.parametrize("key", KEYS)
def test_project_lqr_equals_an_independent_discrete_lqr(fmus, key, kind, tmp_path):
    """Within 3 % (issue 24): the gain in norm, and the cost of the project's gain on the
    plant's own one-step map from the case's start against the optimum there; and entry by
    entry.  The project designs on the FMU's own step map (``LinearModel.sampled``); on the
    ZOH of the continuous model, as before, the pendulum (semi-implicit Euler at 0.02 s, the
    control step) had its angle-rate gain 5.4 % off (4.4 % on the true plant)."""
    p = ac.DM_CONTROL[key]
    case = ac.Case(p, "all", p.default_start)
    truth = ac.mismatch(key, "all") if kind == "lqr_true" else {}
    row = bench.run_one((case, kind, str(fmus[key]), 2 * p.step, str(tmp_path / "run")))
    assert row["status"] == "ok", row
    K = np.asarray(row["K"], float).reshape(len(bench.actuators(key)), len(p.states))
    Ad, Bd = reference_map(key, p.step, truth)
    Q, R = np.diag(p.q), np.diag(p.r)
    S = solve_discrete_are(Ad, Bd, Q, R)
    K_ref = np.linalg.solve(Bd.T @ S @ Bd + R, Bd.T @ S @ Ad)
    assert np.linalg.norm(K - K_ref) <= 0.03 * np.linalg.norm(K_ref), (K, K_ref)
    closed = Ad - Bd @ K
    assert np.max(np.abs(np.linalg.eigvals(closed))) < 1.0
    P = solve_discrete_lyapunov(closed.T, Q + K.T @ R @ K)         # cost-to-go of the gain K
    x0 = np.array([case.plant.starts[case.start].get(f"{s}_0", 0.0) for s in p.states])
    assert x0 @ P @ x0 <= 1.03 * (x0 @ S @ x0), (x0 @ P @ x0, x0 @ S @ x0)
    np.testing.assert_allclose(K, K_ref, rtol=1e-5, atol=1e-6 * np.abs(K_ref).max())
