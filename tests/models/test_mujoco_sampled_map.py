"""The discrete LQR of a wrapped MuJoCo FMU designs on the FMU's own step map
(``cosim.models.mujoco_linearization.SampledMap``), not on the zero-order hold of the continuous
model: on a coarse semi-implicit Euler step the two differ by percents.

Reference, independent of the project's derivation: MuJoCo's own ``mjd_transitionFD`` (one
physics step, centred differences) composed over the steps of the sample time, and scipy's
discrete Riccati solution on it.
"""
from __future__ import annotations

import pickle

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")
pytest.importorskip("pythonfmu")

from scipy.linalg import solve_discrete_are  # noqa: E402

from cosim.controllers.lqr import LQRController, zoh_discretize  # noqa: E402
from cosim.fmus.mujoco_wrap import wrap_mujoco  # noqa: E402

#: a pole on a hinge with a motor, semi-implicit Euler at 0.02 s (as dm_control's pendulum)
PENDULUM = """
<mujoco model="coarse_pendulum">
  <option timestep="0.02" integrator="Euler"/>
  <worldbody>
    <body name="pole">
      <joint name="hinge" type="hinge" axis="0 1 0" damping="0.1"/>
      <geom type="capsule" fromto="0 0 0 0 0 0.5" size="0.04" mass="1"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="torque" joint="hinge" gear="1" ctrllimited="true" ctrlrange="-5 5"/>
  </actuator>
</mujoco>
"""
Q, R = np.diag([10.0, 1.0]), np.array([[0.1]])


@pytest.fixture(scope="module")
def pendulum_fmu(tmp_path_factory):
    d = tmp_path_factory.mktemp("coarse")
    (d / "pendulum.xml").write_text(PENDULUM)
    return wrap_mujoco(d / "pendulum.xml", d / "CoarsePendulum.fmu")


def mujoco_map(steps: int, mass: float = 1.0):
    """(Ad, Bd) of ``steps`` physics steps at upright rest by MuJoCo's mjd_transitionFD."""
    m = mujoco.MjModel.from_xml_string(PENDULUM)
    m.body_mass[1] *= mass
    m.body_inertia[1] *= mass
    A, B = np.zeros((2, 2)), np.zeros((2, 1))
    mujoco.mjd_transitionFD(m, mujoco.MjData(m), 1e-6, True, A, B, None, None)
    Ad, Bd = np.eye(2), np.zeros((2, 1))
    for _ in range(steps):
        Ad, Bd = A @ Ad, A @ Bd + B
    return Ad, Bd


def dlqr(Ad, Bd):
    S = solve_discrete_are(Ad, Bd, Q, R)
    return np.linalg.solve(Bd.T @ S @ Bd + R, Bd.T @ S @ Ad)


def lqr(fmu, dt, parameters=None):
    mp = {"fmu": str(fmu), "states": ["hinge.q", "hinge.qd"], "inputs": ["torque"],
          "parameters": parameters or {}}
    ctrl = LQRController("ctrl", model="fmu", model_parameters=mp, q=[10.0, 1.0], r=[0.1],
                         discrete=True, dt=dt)
    ctrl.setup(0.0)
    return ctrl


@pytest.mark.parametrize("steps", [1, 2])
def test_discrete_lqr_is_dlqr_on_mujocos_own_step(pendulum_fmu, steps):
    """Sample time one and two physics steps: the gain of scipy's DARE on mjd_transitionFD's
    map, entry by entry; on the ZOH of the continuous model it is percents off (the check
    that the two differ here, so the test can fail)."""
    K = lqr(pendulum_fmu, 0.02 * steps).K
    K_ref = dlqr(*mujoco_map(steps))
    np.testing.assert_allclose(K, K_ref, rtol=1e-6)
    lin = lqr(pendulum_fmu, 0.02 * steps).model.params
    K_zoh = dlqr(*zoh_discretize(lin.A, lin.B, 0.02 * steps))
    assert np.max(np.abs(K_zoh - K_ref) / np.abs(K_ref)) > 0.02   # the rate gain: 3.4 %


def test_the_models_parameters_enter_the_map(pendulum_fmu):
    """A mass the model is told (``model_parameters.parameters``) is in the sampled map too."""
    K = lqr(pendulum_fmu, 0.02, {"pole.mass": 1.5}).K
    np.testing.assert_allclose(K, dlqr(*mujoco_map(1, mass=1.5)), rtol=1e-6)


def test_another_sample_time_designs_on_the_zero_order_hold(pendulum_fmu):
    """0.03 s is not a whole number of 0.02 s steps: the ZOH of the continuous model, as for
    any other model; and the controller with its map pickles (it rides into the isolation
    child) with the same gain."""
    ctrl = lqr(pendulum_fmu, 0.03)
    lin = ctrl.model.params
    assert lin.sampled(0.03) is None
    np.testing.assert_allclose(ctrl.K, dlqr(*zoh_discretize(lin.A, lin.B, 0.03)), rtol=1e-9)
    again = pickle.loads(pickle.dumps(lqr(pendulum_fmu, 0.02)))
    np.testing.assert_allclose(again.K, dlqr(*mujoco_map(1)), rtol=1e-6)


def test_the_disturbance_observer_predicts_with_the_same_map(pendulum_fmu):
    """``disturbance_observer = true``: the observer's prediction of x and u over the sample is
    MuJoCo's map too (the disturbance's column stays the ZOH of the continuous model)."""
    mp = {"fmu": str(pendulum_fmu), "states": ["hinge.q", "hinge.qd"], "inputs": ["torque"]}
    ctrl = LQRController("ctrl", model="fmu", model_parameters=mp, q=[10.0, 1.0], r=[0.1],
                         discrete=True, dt=0.02, disturbance_observer=True)
    ctrl.setup(0.0)
    ctrl.observer.discretize(0.02)
    Ad, Bd = mujoco_map(1)
    np.testing.assert_allclose(ctrl.observer.Aa[:2, :2], Ad, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(ctrl.observer.Ba[:2], Bd, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(ctrl.K, dlqr(Ad, Bd), rtol=1e-6)
