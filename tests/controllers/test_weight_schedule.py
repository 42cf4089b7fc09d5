"""Gain-scheduled NMPC weights (cosim.controllers.mpc.weight_schedule, the NLP parameter q of
cosim.controllers.mpc.transcription): a constant schedule is the unscheduled NLP on every solver
path, the interpolation is numpy.interp's, the parameter reaches the objective (a hand-computed
cost), and bad schedules are one-line errors."""
import numpy as np
import pytest

from cosim.controllers.mpc.controller import NMPCController
from cosim.controllers.mpc.stage_problem import nmpc_problem
from cosim.controllers.mpc.weight_schedule import WeightSchedule, parse_weight_schedule
from cosim.models.pendulum import PendulumParams
from tests.controllers.test_nmpc import Q, closed_loop
from tests.controllers.test_transcription import A_OSC, B_OSC, linear_model

CONVERGED = {"ipopt": {"ipopt": {"tol": 1e-10, "acceptable_iter": 0}},
             "fatrop": {"fatrop": {"tol": 1e-10}}, "sqp": {}, "rti": {}}
NAMES = ("rotor_speed", "tower_top_disp", "tower_top_vel", "pitch", "pitch_rate", "gen_torque")
BASE = [1.0e4, 0.0, 1.0, 0.0, 1.0, 0.0]


def oscillator_case():
    m = linear_model(A_OSC, B_OSC, u_lb=[-2.0], u_ub=[2.0], du_lb=[-20.0], du_ub=[20.0])
    N, dt = 20, 0.05
    t = np.arange(N + 1) * dt
    x_ref = np.zeros((N + 1, 4)); x_ref[:, 0] = 0.3 * np.sin(3 * t)
    return m, N, dt, x_ref, np.full((N, 1), 0.1)


@pytest.mark.parametrize("solver", ["ipopt", "sqp", "rti", "fatrop"])
def test_constant_schedule_is_the_unscheduled_nlp(solver):
    """q = diag(Q) as a parameter gives the constant-Q optimum (every solver path); another q
    moves it (the parameter is used, not ignored)."""
    m, N, dt, x_ref, u_ref = oscillator_case()
    Qd, R = np.array([5.0, 1.0, 0.1, 0.1]), [0.01]
    kw = dict(solver=solver, solver_options=CONVERGED[solver], max_iter=200)
    fixed = nmpc_problem(m, N, dt, None, np.diag(Qd), R, **kw)
    sched = nmpc_problem(m, N, dt, None, np.diag(Qd), R, q_parameter=True, **kw)
    args = (np.array([0.5, 0.0, 0.0, 0.0]), None, x_ref, u_ref, [0.0])
    a, b = fixed.solve(*args), sched.solve(*args, q=Qd)
    assert a.success and b.success, (a.status, b.status)
    assert np.abs(b.u - a.u).max() < 1e-7 and np.abs(b.x - a.x).max() < 1e-8
    assert b.cost == pytest.approx(a.cost, rel=1e-9)
    assert sched.solve(*args).cost == pytest.approx(a.cost, rel=1e-9)  # q None: the Q given
    c = sched.solve(*args, q=Qd * [10, 1, 1, 1])
    assert c.success and np.abs(c.u - a.u).max() > 1e-3
    with pytest.raises(ValueError, match="q_parameter"):
        fixed.solve(*args, q=Qd)


@pytest.mark.parametrize("solver", ["ipopt", "fatrop"])
def test_weight_parameter_reaches_the_objective(solver):
    """The NLP's cost of a known trajectory with q = q1 equals the hand computation
    dt sum_k [sum_i q1_i (xm - xm*)_i^2 + R (u - u*)^2]."""
    m, N, dt, x_ref, u_ref = oscillator_case()
    R = 0.02
    prob = nmpc_problem(m, N, dt, None, np.eye(4), [R], solver=solver, q_parameter=True)
    q1 = np.array([3.0, 0.5, 7.0, 0.25])
    sol = prob.solve(np.array([0.2, -0.1, 0.3, 0.0]), None, x_ref, u_ref, [0.0], q=q1)
    rng = np.random.default_rng(3)
    x = sol.x + 0.01 * rng.standard_normal(sol.x.shape)   # any trajectory, not the optimum
    u = sol.u + 0.1 * rng.standard_normal(sol.u.shape)
    x[0] = [0.2, -0.1, 0.3, 0.0]
    p = prob.parameters(x[0], None, x_ref, u_ref, [0.0], None, q1)
    if solver == "fatrop":
        z = prob.stage_vector(x, u, [0.0])
    else:
        z = np.concatenate([np.concatenate([u[k] / m.u_scale, x[k + 1] / m.x_scale])
                            for k in range(N)])
    X, U, J = prob._traj(z, p)
    assert np.allclose(np.array(X), x) and np.allclose(np.array(U), u)
    xm, rm = 0.5 * (x[:-1] + x[1:]), 0.5 * (x_ref[:-1] + x_ref[1:])
    hand = dt * (np.sum(q1 * (xm - rm) ** 2) + R * np.sum((u - u_ref) ** 2))
    assert float(J) == pytest.approx(hand, rel=1e-12)


def test_interpolation_is_numpy_interp_clamped():
    points = np.array([15.0, 18.0, 22.0])
    table = np.array([[1.0, 0, 2, 0, 1, 0], [1.0, 0, 2, 0, 3, 0], [4.0, 0, 2, 0, 10, 0]])
    ws = WeightSchedule(points, table, "wind", lambda t, x: 19.0)
    for s in np.linspace(10.0, 26.0, 41):
        expect = [np.interp(s, points, table[:, i]) for i in range(6)]
        assert np.allclose(ws.at(s), expect, rtol=0, atol=1e-15)
    assert np.allclose(ws.at(5.0), table[0]) and np.allclose(ws.at(30.0), table[-1])
    assert ws(0.0, None)[4] == pytest.approx(3.0 + 7.0 * 0.25)
    # the per-entry form: the other entries stay at base
    var, pts, tab = parse_weight_schedule(
        {"variable": "wind", "points": [15, 18, 22], "pitch_rate": [1, 3, 10]}, NAMES, BASE,
        ("wind", "pitch"))
    assert var == "wind" and pts.tolist() == [15, 18, 22]
    assert tab[:, 4].tolist() == [1, 3, 10] and np.all(tab[:, [0, 1, 2, 3, 5]] == np.delete(
        np.array(BASE), 4))


@pytest.mark.parametrize("spec, match", [
    ({"variable": "wind", "points": [18, 15, 22], "pitch_rate": [1, 3, 10]}, "strictly increasing"),
    ({"variable": "wind", "points": [15, 18, 22], "pitch_rate": [1, 3]}, "needs 3 values"),
    ({"variable": "rpm", "points": [15, 18, 22], "pitch_rate": [1, 3, 10]}, "variable must be one of"),
    ({"variable": "wind", "points": [15, 22], "q_scaled": [BASE]}, "2 rows"),
    ({"variable": "wind", "points": [15, 22], "pitch_rte": [1, 2]}, "unknown key"),
    ({"variable": "wind", "points": [15, 22], "pitch_rate": [1, -2]}, ">= 0"),
    ({"variable": "wind", "points": [15, 22]}, "no weights"),
])
def test_bad_schedule_is_one_clear_error(spec, match):
    with pytest.raises(ValueError, match=match) as e:
        parse_weight_schedule(spec, NAMES, BASE, ("wind", "pitch"))
    assert "\n" not in str(e.value)


def test_turbine_nmpc_rejects_a_bad_schedule_naming_the_component():
    from cosim.controllers.turbine.nmpc import TurbineNMPC

    with pytest.raises(ValueError, match=r"component 'ctrl': weight_schedule.points") as e:
        TurbineNMPC("ctrl", weight_schedule={"variable": "wind", "points": [22, 15],
                                             "pitch_rate": [1, 10]})
    assert "\n" not in str(e.value)
    c = TurbineNMPC("ctrl", weight_schedule={"variable": "pitch", "points": [10, 20],
                                             "pitch_rate": [1, 10]})
    assert c.weights is not None and c.weights.variable == "pitch"
    x = np.zeros(6); x[3] = np.radians(15.0)
    q = c.weights(0.0, x) * np.asarray(c.model.x_scale) ** 2
    assert q == pytest.approx([1.0e4, 0.0, 1.0, 0.0, 5.5, 0.0])


def test_controller_with_constant_schedule_flies_the_unscheduled_closed_loop():
    """The NMPC controller with a constant ``weights`` piece flies the pendulum along the
    unscheduled controller's closed loop."""
    runs = {}
    for scheduled in (False, True):
        weights = (lambda t, x: np.diag(Q).copy()) if scheduled else None
        c = NMPCController("ctrl", prediction_window=0.6, steering_window=0.04, grid_step=0.04,
                           q=np.diag(Q).tolist(), r=[0.1], solver="ipopt",
                           solver_options=CONVERGED["ipopt"], weights=weights)
        runs[scheduled] = closed_loop(c, PendulumParams(), [0, 0.1, -0.05, 0, 0, 0], 0.5)
        assert c.problem.q_parameter == scheduled
        assert ("q_scaled_mean_" + c.model.state_names[0] in c.metrics()) == scheduled
    (j0, x0, _), (j1, x1, _) = runs[False], runs[True]
    assert np.abs(x1 - x0).max() < 1e-7 and j1 == pytest.approx(j0, rel=1e-7)


def test_jit_cache_key_follows_what_the_compiled_functions_depend_on():
    """compiled_nlpsol's key: scheduled NLPs with different base weights share one library
    (the weights are a parameter), the unscheduled NLP bakes its Q in (a key per Q)."""
    from cosim.controllers.mpc.jit import nlp_digest

    m, N, dt, _, _ = oscillator_case()
    key = lambda Qd, sched: nlp_digest(nmpc_problem(  # noqa: E731
        m, N, dt, None, np.diag(Qd), [0.01], solver="sqp", q_parameter=sched).nlp, "sqpmethod")
    a, b = [5.0, 1.0, 0.1, 0.1], [50.0, 1.0, 0.1, 0.1]
    assert key(a, True) == key(b, True)
    assert len({key(a, True), key(a, False), key(b, False)}) == 3
