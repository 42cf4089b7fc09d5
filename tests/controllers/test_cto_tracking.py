"""Tracking of a CTO plan on the plant FMU (cosim.controllers.rotorcraft.tracking): the run through
cosim's master equals an independent direct fmpy loop; the NMPC follows the plan."""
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


def _fmpy_track(fmu, plan, s, tracker, end_time):
    """The tracking loop written directly on fmpy's FMU2Slave (independent of cosim's master):
    trim controls over the freeze, then tracker.control every control_every steps."""
    import shutil

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = extract(str(fmu))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="heli")
    states = [vr[n] for n in rc.STATE_NAMES]
    ders = [vr[f"der_{n}"] for n in rc.STATE_NAMES]
    try:
        slave.instantiate()
        slave.setupExperiment(startTime=0.0)
        slave.setReal([vr[k] for k in PLANT], list(PLANT.values()))
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        x = np.array(slave.getReal(states))
        u = np.array(slave.getReal([vr["trim_collective"], vr["trim_cyclic"]]))
        X, XD, U = [x], [np.array(slave.getReal(ders))], [u.copy()]
        k0 = int(round(plan.t[plan.ocp_start] / s.comm_step))
        for k in range(int(round(end_time / s.comm_step))):
            if k >= k0 and (k - k0) % s.control_every == 0:
                u = np.asarray(tracker.control(k * s.comm_step, x, u, plan, None), float)
            slave.setReal([vr["collective"], vr["cyclic"]], list(u))
            slave.doStep(currentCommunicationPoint=k * s.comm_step,
                         communicationStepSize=s.comm_step)
            x = np.array(slave.getReal(states))
            X.append(x); XD.append(np.array(slave.getReal(ders))); U.append(u.copy())
        slave.terminate()
        slave.freeInstance()
    finally:
        shutil.rmtree(unzip, ignore_errors=True)
    return np.array(X), np.array(XD), np.array(U)


def test_master_run_equals_a_direct_fmpy_loop(setup):
    fmu, model, plan = setup
    s = TrackingSettings(control_every=4, horizon_steps=5)
    a = track(plan, fmu, s, model=model, plant_parameters=PLANT, end_time=2.4)
    X, XD, U = _fmpy_track(fmu, plan, s, CTOTracker(model, None, s), 2.4)
    assert a.t.shape == (X.shape[0],) and a.t[-1] == pytest.approx(2.4)
    np.testing.assert_allclose(a.X, X, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(a.U, U, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(a.Xdot, XD, rtol=1e-9, atol=1e-9)
    # the controls are the trim over the freeze and then change (NMPC on)
    k1 = int(round(1.0 / 0.05))
    assert np.all(a.U[:k1 + 1] == a.U[0])
    assert np.max(np.abs(a.U[k1 + 1:] - a.U[0])) > 1e-3
    assert len(a.nmpc_solve_times) == 7          # t = 1.0, 1.2, ..., 2.2 s (every 0.2 s)


def test_removed_fmpy_driver_is_rejected_with_the_allowed_value():
    with pytest.raises(ValueError, match="driver' must be one of 'master'"):
        TrackingSettings.from_dict({"driver": "fmpy"})
    with pytest.raises(ValueError, match="did you mean 'control_every'"):
        TrackingSettings.from_dict({"control_evry": 2})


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


def test_online_steepest_descent_and_batch_lbfgs_both_lower_the_defect_loss(setup):
    """Both trainings of the defect network on one tracking run's plant data lower E (Eq. 6)
    from the untrained network's: the paper's on-line steepest descent (Eqs. 7-8) and L-BFGS."""
    from cosim.controllers.rotorcraft.procedure import make_network
    from cosim.controllers.rotorcraft.tracking import adapt_defect_online, fit_defect

    fmu, model, plan = setup
    s = TrackingSettings(control_every=4, horizon_steps=5)
    run = track(plan, fmu, s, model=model, plant_parameters=PLANT, end_time=4.0)
    results = {}
    for kind in ("steepest_descent", "lbfgs"):
        net = make_network(model, hidden=6, seed=0)
        data = net.samples(run.X[1:], run.Xdot[1:], run.U[1:])
        if kind == "lbfgs":
            results[kind] = fit_defect(net, [data], max_iter=100)
        else:
            results[kind] = adapt_defect_online(net, data, window=20, iterations=20,
                                                learning_rate=0.5)
        assert results[kind]["loss_after"] < 0.7 * results[kind]["loss_before"], (kind, results)
    assert results["lbfgs"]["loss_before"] == pytest.approx(results["steepest_descent"]["loss_before"])


def test_armijo_passes_over_all_runs_approach_the_batch_lbfgs_fit(setup):
    """The CTO's on-line steepest descent with the Armijo rule and repeated passes in flight
    order over all runs so far (training_data = "all", training_passes) ends near the batch
    L-BFGS minimum of the same E (Eq. 6), far below the single pass over the latest run
    (measured: 1.04 against L-BFGS 0.93 and the single pass 5.10, from 5.11)."""
    from cosim.controllers.rotorcraft.procedure import make_network
    from cosim.controllers.rotorcraft.tracking import adapt_defect_online, fit_defect

    fmu, model, plan = setup
    s = TrackingSettings(control_every=4, horizon_steps=5)
    run = track(plan, fmu, s, model=model, plant_parameters=PLANT, end_time=4.0)
    nets = {k: make_network(model, hidden=6, seed=0) for k in ("lbfgs", "one_pass", "armijo")}
    data = nets["lbfgs"].samples(run.X[1:], run.Xdot[1:], run.U[1:])
    half = data[0].shape[0] // 2
    runs = [(data[0][:half], data[1][:half]), (data[0][half:], data[1][half:])]
    lb = fit_defect(nets["lbfgs"], runs, weight_decay=0.0, max_iter=200)
    one = adapt_defect_online(nets["one_pass"], runs[-1], window=20, iterations=20,
                              learning_rate=0.5)
    arm = adapt_defect_online(nets["armijo"], runs, window=20, iterations=1, learning_rate=2.0,
                              passes=100, step_rule="armijo")
    everything = (data[0], data[1])
    loss = {k: n.loss(everything) for k, n in nets.items()}
    assert arm["loss_before"] == pytest.approx(lb["loss_before"])
    assert arm["samples"] == data[0].shape[0]
    assert loss["armijo"] == pytest.approx(arm["loss_after"])
    assert loss["armijo"] < 0.5 * loss["one_pass"]
    assert loss["armijo"] < 1.5 * loss["lbfgs"], (loss, arm, lb)
    assert arm["iterations"] <= 100 * int(np.ceil(half / 20) * 2)
