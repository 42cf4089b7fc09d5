"""The explicit-stage form solved by fatrop (cosim.controllers.mpc.stage_problem) against an
independent solver: IPOPT converged on the implicit mid-point transcription, from the same
initial guess, on the pendulum, on a linear system with active rate and state bounds and a
control horizon, and on real turbine NLPs (adaptive, with the defect network, rate bounds
active) recorded from the converged-IPOPT closed loop by benchmarks/record_turbine_nlp.py."""
from pathlib import Path

import numpy as np
import pytest

from cosim.controllers.mpc.controller import NMPCController
from cosim.controllers.mpc.stage_problem import StageProblem, nmpc_problem
from cosim.controllers.mpc.transcription import Solution, TranscriptionProblem
from cosim.models.pendulum import PendulumParams, reduced_model
from tests.controllers.test_nmpc import Q, closed_loop
from tests.controllers.test_transcription import A_OSC, B_OSC, linear_model

DATA = Path(__file__).resolve().parent / "data" / "turbine_nlp_samples.npz"
CONVERGED = {"ipopt": {"tol": 1e-10, "acceptable_iter": 0}}
FATROP = {"fatrop": {"tol": 1e-10}}


def pair(model, N, dt, Nc=None, Q_=None, R=None, P=None, **kw):
    ref = TranscriptionProblem(model, N, dt, Nc, Q_, R, P, solver="ipopt", max_iter=300,
                               solver_options=CONVERGED, **kw)
    stage = nmpc_problem(model, N, dt, Nc, Q_, R, P, solver="fatrop", max_iter=300,
                         solver_options=FATROP, **kw)
    assert isinstance(stage, StageProblem)
    return ref, stage


def test_pendulum_stage_form_has_the_transcription_optimum():
    ref, stage = pair(reduced_model(force_limit=50.0), 20, 0.05, None, np.diag(Q), [0.1],
                      np.diag(Q))
    x0 = np.array([0.0, 0.2, -0.1, 0.0, 0.0, 0.0])
    a = (x0, None, np.zeros(6), np.zeros(1), [0.0])
    r, s = ref.solve(*a), stage.solve(*a)
    assert r.success and s.success and s.status == "Solve_Succeeded"
    assert np.abs(s.u - r.u).max() < 1e-6 and np.abs(s.x - r.x).max() < 1e-7
    assert s.cost == pytest.approx(r.cost, rel=1e-9)
    assert np.abs(stage.stage_residual(r, *a)).max() < 1e-8
    # warm start from the shifted solution (the controller's use): the next sample's optimum
    x1 = r.x[1]
    nxt, full = stage.solve(x1, None, np.zeros(6), np.zeros(1), r.u[0], warm=stage.shift(s, 1)), \
        ref.solve(x1, None, np.zeros(6), np.zeros(1), r.u[0])
    assert nxt.success and np.abs(nxt.u - full.u).max() < 1e-6


def test_rate_state_bounds_and_control_horizon_active():
    m = linear_model(A_OSC, B_OSC, du_lb=[-5.0], du_ub=[5.0],
                     x_lb=[-np.inf, -np.inf, -0.8, -np.inf])
    N, dt = 40, 0.05
    t = np.arange(N + 1) * dt
    x_ref = np.zeros((N + 1, 4)); x_ref[:, 0] = 0.2 * np.sin(2 * t)
    ref, stage = pair(m, N, dt, 10, [1, 1, 0.1, 0.1], [0.01], np.eye(4))
    a = (np.array([1.0, -0.5, 0.0, 0.3]), None, x_ref, np.zeros(1), [0.5])
    r, s = ref.solve(*a), stage.solve(*a)
    assert r.success and s.success
    rates = np.diff(np.concatenate([[0.5], r.u[:, 0]])) / dt
    assert np.abs(rates).max() > 5.0 - 1e-6 and r.x[1:, 2].min() < -0.8 + 1e-6  # both active
    assert np.allclose(s.u[10:], s.u[9], atol=1e-9)                        # du/dt = 0 after Tc
    assert np.abs(s.u - r.u).max() < 1e-6 and np.abs(s.x - r.x).max() < 1e-7
    assert s.cost == pytest.approx(r.cost, rel=1e-9)
    # zero up to IPOPT's bound relaxation (bound_relax_factor 1e-8 x the rate bound 5)
    assert np.abs(stage.stage_residual(r, *a)).max() < 1e-7
    # a point off the feasible set is seen: a rate beyond its bound
    bad = Solution(r.x, r.u + np.where(np.arange(N) == 3, 1.0, 0.0)[:, None], "", True, 0, 0)
    assert np.abs(stage.stage_residual(bad, *a)).max() > 1.0


@pytest.fixture(scope="module")
def turbine():
    from cosim.controllers.turbine.nmpc import TurbineNMPC
    c = TurbineNMPC("ctrl", adaptive=True)
    c.setup(0.0)
    p = c.problem
    return c, pair(p.model, p.N, p.dt, p.Nc, p.Q, p.R, p.P, defect=c.net)


@pytest.mark.parametrize("k", [0, 3, 100, 250])
def test_turbine_adaptive_nlp_same_optimum_as_converged_ipopt(turbine, k):
    c, (ref, stage) = turbine
    d = np.load(DATA)
    a = tuple(d[f"{n}_{k}"] for n in ("x0", "w", "x_ref", "u_ref", "u_prev", "p_m"))
    warm = None if f"warm_x_{k}" not in d else \
        Solution(d[f"warm_x_{k}"], d[f"warm_u_{k}"], "", True, 0, 0)
    r, s = ref.solve(*a, warm=warm), stage.solve(*a, warm=warm)
    m = ref.model
    assert r.success and s.success, (r.status, s.status)
    assert np.abs(stage.stage_residual(r, *a)).max() < 1e-7
    assert np.abs((s.u - r.u) / m.u_scale).max() < 1e-6
    assert np.abs((s.x - r.x) / m.x_scale).max() < 1e-6
    assert s.cost == pytest.approx(r.cost, rel=1e-6)
    if k:    # the pitch-rate bound is active at the optimum (warm samples)
        rate = np.diff(np.vstack([a[4], r.u]), axis=0) / ref.dt
        assert np.isclose(np.abs(rate[:, 0]), m.du_ub[0], rtol=1e-6).any()


def test_controller_with_fatrop_flies_the_ipopt_closed_loop():
    """The NMPC controller builds the stage form for solver = "fatrop" and flies the pendulum
    along IPOPT's closed loop (both converged at every sample)."""
    runs = {}
    for solver in ("ipopt", "fatrop"):
        opts = CONVERGED if solver == "ipopt" else FATROP
        c = NMPCController("ctrl", prediction_window=0.6, steering_window=0.04, grid_step=0.04,
                           q=np.diag(Q).tolist(), r=[0.1], solver=solver, solver_options=opts)
        runs[solver] = closed_loop(c, PendulumParams(), [0, 0.1, -0.05, 0, 0, 0], 1.0)
        assert isinstance(c.problem, StageProblem) == (solver == "fatrop")
        assert c.metrics()["solver_failures"] == 0
    (j_i, x_i, _), (j_f, x_f, _) = runs["ipopt"], runs["fatrop"]
    assert np.abs(x_f - x_i).max() < 1e-6 and j_f == pytest.approx(j_i, rel=1e-6)
    with pytest.raises(ValueError, match="fatrop"):
        StageProblem(reduced_model(), 10, 0.05, solver="ipopt")
    with pytest.raises(ValueError, match="primal"):
        StageProblem(reduced_model(), 10, 0.05, solver="fatrop", warm_start="primal-dual")
