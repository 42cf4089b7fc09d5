"""CTO planning OCP on the reduced rotorcraft model alone (cosim.controllers.rotorcraft.planner)."""

import numpy as np
import pytest

from cosim.controllers.rotorcraft.planner import CTOPlanner, CTOSettings, check_terminal
from cosim.models.rotorcraft import longitudinal as rc

MASS = 9000.0


@pytest.fixture(scope="module")
def planned():
    model = rc.reduced_model(mass=MASS)
    s = CTOSettings(intervals=20, horizon=12.0)
    planner = CTOPlanner(model, s)
    x, u, _ = rc.hover_trim(s.hover_height, rc.RotorcraftParams(mass=MASS))
    return model, s, planner, planner.plan(x, u), np.array(x), np.array(u)


def test_plan_meets_terminal_and_path_constraints(planned):
    model, s, planner, plan, x0, u0 = planned
    assert plan.success, plan.status
    assert plan.extra["terminal_feasible"], plan.extra["terminal_slack"]
    on = model.params.omega_nominal
    met = check_terminal(plan.X[-1], s, on, tol=1e-4)
    assert all(met.values()), met
    assert plan.X[:, 1].min() >= s.clearance_height - 1e-4
    assert np.all(plan.X[:, 6] >= 0.9 * on - 1e-3) and np.all(plan.X[:, 6] <= 1.05 * on + 1e-3)
    # control bounds and rates (from the frozen controls on)
    U = plan.U[plan.ocp_start:-1]
    assert np.all(U >= model.u_lb - 1e-6) and np.all(U <= model.u_ub + 1e-6)
    rates = np.diff(np.vstack([u0, U]), axis=0) / planner.dt
    assert np.all(rates <= model.du_ub + 1e-6) and np.all(rates >= model.du_lb - 1e-6)
    # cost = altitude loss, consistent with the trajectory
    assert plan.altitude_loss == pytest.approx(s.hover_height - plan.X[:, 1].min())
    assert plan.cost >= plan.altitude_loss - 1e-6
    rate_term = s.rate_weight * planner.dt * np.sum((rates / model.u_scale) ** 2)
    # slacks are zero (to IPOPT tolerance: 1e-8 relaxed bounds x 1000 x 113 weights ~ 1e-3 m)
    assert plan.cost == pytest.approx(plan.altitude_loss + rate_term, abs=3e-3)


def test_plan_is_a_trajectory_of_the_model(planned):
    """Integrate the reduced model (fine RK4) with the plan's piecewise-constant controls from the
    plan's start: the mid-point transcription must agree to within its discretisation error."""
    model, s, planner, plan, x0, u0 = planned
    f = rc.dynamics_function(rc.RotorcraftParams(mass=MASS))
    x = x0.copy()
    X = [x.copy()]
    sub = 40
    for k in range(len(plan.t) - 1):
        h = (plan.t[k + 1] - plan.t[k]) / sub
        u = plan.U[k]
        for _ in range(sub):
            k1 = np.array(f(x, u)).ravel()
            k2 = np.array(f(x + h / 2 * k1, u)).ravel()
            k3 = np.array(f(x + h / 2 * k2, u)).ravel()
            k4 = np.array(f(x + h * k3, u)).ravel()
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        X.append(x.copy())
    X = np.array(X)
    assert np.max(np.abs(X[:, 1] - plan.X[:, 1])) < 1.0          # height, m (dt = 0.6 s grid)
    assert np.max(np.abs(X[:, 2] - plan.X[:, 2])) < 1.0          # speed, m/s
    assert np.max(np.abs(X[:, 6] - plan.X[:, 6])) < 0.5          # rotor speed, rad/s


def test_infeasible_terminal_speed_is_reported(planned):
    model, s, planner, plan, x0, u0 = planned
    bad = CTOPlanner(model, CTOSettings(intervals=10, horizon=3.0, v_toss=60.0, max_iter=200))
    out = bad.plan(x0, u0)
    assert not out.extra["terminal_feasible"]
    assert out.extra["terminal_slack"][0] > 10.0      # the speed shortfall, m/s


def test_settings_reject_unknown_keys():
    with pytest.raises(ValueError, match=r"unknown key 'procedure.settings.planner.v_tos' \(did you mean 'v_toss'"):
        CTOSettings.from_dict({"v_tos": 3})
    assert CTOSettings.from_dict({"intervals": 12}).intervals == 12
    with pytest.raises(ValueError, match="'procedure.settings.planner.intervals' must be an integer"):
        CTOSettings.from_dict({"intervals": 12.5})
