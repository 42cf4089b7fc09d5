"""Tracking of a CTO plan on the plant FMU (cosim.controllers.rotorcraft.tracking): the co-simulation master
and the direct fmpy loop give the same run; the NMPC follows the plan."""
import numpy as np
import pytest

from cosim.controllers.rotorcraft.planner import CTOPlanner, CTOSettings
from cosim.controllers.rotorcraft.tracking import CTOTracker, TrackingSettings, measured_hover, track
from cosim.models.rotorcraft import longitudinal as rc

MASS = 8600.0
PLANT = {"mass": MASS, "hover_height": 15.0}


@pytest.fixture(scope="module")
def setup():
    from cosim.fmus.helicopter import build

    fmu = build()
    model = rc.reduced_model(mass=MASS)
    x_h, u_h = measured_hover(fmu, PLANT)
    plan = CTOPlanner(model, CTOSettings(intervals=16, horizon=10.0)).plan(x_h, u_h)
    return fmu, model, plan


def test_master_and_fmpy_drivers_agree(setup):
    fmu, model, plan = setup
    runs = {}
    for driver in ("master", "fmpy"):
        s = TrackingSettings(control_every=4, horizon_steps=5, driver=driver)
        runs[driver] = track(plan, fmu, s, model=model, plant_parameters=PLANT, end_time=2.4)
    a, b = runs["master"], runs["fmpy"]
    assert a.t.shape == b.t.shape and a.t[-1] == pytest.approx(2.4)
    np.testing.assert_allclose(a.X, b.X, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(a.U, b.U, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(a.Xdot, b.Xdot, rtol=1e-9, atol=1e-9)
    # the controls are the trim over the freeze and then change (NMPC on)
    k1 = int(round(1.0 / 0.05))
    assert np.all(a.U[:k1 + 1] == a.U[0])
    assert np.max(np.abs(a.U[k1 + 1:] - a.U[0])) > 1e-3
    assert len(a.nmpc_solve_times) == 7          # t = 1.0, 1.2, ..., 2.2 s (every 0.2 s)


def test_nmpc_follows_the_plan_better_than_open_loop(setup):
    """Feeding only the planned controls (open loop) drifts away; the NMPC keeps close."""
    fmu, model, plan = setup
    s = TrackingSettings(control_every=4, horizon_steps=5)
    closed = track(plan, fmu, s, model=model, plant_parameters=PLANT, end_time=6.0)

    class OpenLoop(CTOTracker):
        def control(self, t, x, u_prev, plan, p_m):
            self.solve_times.append(0.0)
            return plan.control_at([t])[0]

    ol = OpenLoop(model, None, s)
    opened = track(plan, fmu, s, model=model, plant_parameters=PLANT, tracker=ol, end_time=6.0)
    e_closed = closed.position_error(plan)
    e_open = opened.position_error(plan)
    assert e_closed.max() < 0.5 * e_open.max()
