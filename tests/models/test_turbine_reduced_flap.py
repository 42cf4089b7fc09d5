"""The reduced model's flap variant (models/turbine/flap.py, reduced_model(..., flap=True)):
tower and collective-flap frequencies against an independent eigen-analysis of the plant's
4-DOF tower + 3 blade system and against Jonkman 2009 Table 9-1; the steady state equals the
6-state model's; the parameters are the plant's; the NMPC's flap observer and schedule."""
import casadi as ca
import numpy as np
import pytest
import scipy.linalg
from scipy.optimize import fsolve

import cosim.models
from cosim.models.turbine.flap import coupling_at, flap_coupling
from cosim.models.turbine.flexible_modes import published_frequencies
from cosim.models.turbine.params import turbine_params
from cosim.models.turbine.reduced import reduced_dynamics_flap
from cosim.models.turbine.structure import modal_props


@pytest.fixture(scope="module")
def models():
    return (cosim.models.reduced_model("nrel5mw_exudyn"),
            cosim.models.reduced_model("nrel5mw_exudyn_flap"))


def _plant_matrices(mp, B=3):
    """The plant's tower + B blades (M, K(Omega), C), written out here from ModalProps
    (structure.py's docstring): M = [[M_T, m_c ...], [m_c, m_f, 0 ..], ...]."""
    def mats(omega):
        M = np.diag([mp.M_T] + [mp.m_f] * B)
        M[0, 1:] = M[1:, 0] = mp.m_c
        K = np.diag([mp.k_T] + [mp.k_f + mp.k_cf * omega ** 2] * B)
        C = np.diag([mp.c_T] + [mp.c_f] * B)
        return M, K, C
    return mats


def _structural_eigs(model, omega):
    """Eigenvalues (4,) of the variant's tower/flap rows without aerodynamics (rho = 0)."""
    prm = model.params
    x, u, w = ca.SX.sym("x", 8), ca.SX.sym("u", 2), ca.SX.sym("w", 1)
    xdot, _ = reduced_dynamics_flap(prm.turbine, prm.flap, prm.cp, prm.ct, x, u, w, rho=0.0)
    A = np.array(ca.Function("A", [x, u, w], [ca.jacobian(xdot, x)])(
        [omega, 0, 0, 0.1, 0, 4e4, 0, 0], [0.1, 4e4], [15.0]))
    idx = [1, 2, 6, 7]
    return np.linalg.eigvals(A[np.ix_(idx, idx)])


@pytest.mark.parametrize("omega", [0.0, 1.2671])
def test_frequencies_against_eigen_analysis(models, omega):
    m8 = models[1]
    lam = _structural_eigs(m8, omega)
    M, K, C = _plant_matrices(modal_props(turbine_params("nrel5mw")))(omega)
    n = M.shape[0]
    # damped: the first-order form of the plant's 4-DOF system (scipy); the collective subspace
    # is invariant, so each of the variant's 4 eigenvalues is one of the plant's 8
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    full = scipy.linalg.eigvals(A)
    for z in lam:
        assert np.min(np.abs(full - z)) < 1e-8 * abs(z)
    # undamped: generalized symmetric eigenproblem K v = w^2 M v; tower lowest, collective highest
    w2 = scipy.linalg.eigh(K, M, eigvals_only=True)
    f_ref = np.sqrt(w2[[0, -1]]) / (2 * np.pi)
    f = np.sort(np.unique(np.round(np.abs(lam) / (2 * np.pi), 9)))
    assert f == pytest.approx(f_ref, rel=2e-4)     # damping 0.5-1 % of critical: |lambda| ~ w_n


def test_frequencies_against_table_9_1(models):
    f = np.sort(np.unique(np.round(np.abs(_structural_eigs(models[1], 0.0)) / (2 * np.pi), 9)))
    pub = published_frequencies(1)                    # Jonkman et al. 2009, Table 9-1, FAST
    assert f[0] == pytest.approx(pub["tower_fa_1"], rel=0.05)
    assert f[1] == pytest.approx(pub["flap_coll_1"], rel=0.05)


def test_steady_state_equals_six_state_model(models):
    m6, m8 = models
    u, w = np.array([0.26, 43093.55]), np.array([18.0])
    x6 = fsolve(lambda z: np.array(m6.f(z, u, w)).ravel(),
                [1.25, 0.1, 0.0, 0.26, 0.0, 43093.55], xtol=1e-12)
    assert np.max(np.abs(np.array(m6.f(x6, u, w)).ravel())) < 1e-8
    x8 = fsolve(lambda z: np.array(m8.f(z, u, w)).ravel(), np.r_[x6, 1.0, 0.0], xtol=1e-12)
    assert x8[:6] == pytest.approx(x6, rel=1e-9, abs=1e-10)
    assert x8[7] == pytest.approx(0.0, abs=1e-10)
    fm, thrust = m8.params.flap, float(m6.params.aero(x6, w)[1])
    assert x8[6] == pytest.approx(fm.static_deflection(thrust, x6[0]), rel=1e-9)
    # at rest (qdot = 0) the rotor, pitch and torque rows and the loads are the 6-state model's,
    # for any state
    rng = np.random.default_rng(0)
    for _ in range(5):
        z = x6 * (1 + 0.1 * rng.standard_normal(6))
        z8 = np.r_[z, rng.standard_normal(), 0.0]
        d6, d8 = np.array(m6.f(z, u, w)).ravel(), np.array(m8.f(z8, u, w)).ravel()
        assert d8[[0, 1, 3, 4, 5]] == pytest.approx(d6[[0, 1, 3, 4, 5]], rel=1e-12, abs=1e-12)
        assert np.array(m8.params.aero(z8, w)).ravel() == pytest.approx(
            np.array(m6.params.aero(z, w)).ravel(), rel=1e-12)
    # a flap velocity downwind lowers the relative wind: thrust and torque as with a tower
    # velocity of eta qdot
    cpl = fm.coupling
    z8 = np.r_[x6, 0.5, 0.3]
    for k, eta in ((0, cpl.torque_factor), (1, cpl.thrust_factor)):
        moved = x6.copy()
        moved[2] = eta * 0.3
        assert float(m8.params.aero(z8, w)[k]) == pytest.approx(
            float(m6.params.aero(moved, w)[k]), rel=1e-12)


def test_parameters_are_the_plants(models):
    from cosim.models.turbine.plant import PlantModel

    p = turbine_params("nrel5mw")
    fm = models[1].params.flap
    plant_mp = PlantModel(p).mp
    for name in ("m_f", "m_c", "k_f", "k_cf", "c_f", "M_T", "k_T", "c_T"):
        assert getattr(fm.modal, name) == getattr(plant_mp, name)
    assert np.array_equal(fm.modal.phi_el, plant_mp.phi_el)
    assert fm.n_blades == p.n_blades and fm.precone == p.precone
    assert fm.coupling == flap_coupling("nrel5mw")
    # BEM annuli are independent: the element-load Jacobian is diagonal, so the thrust factor
    # (mode-shaped wind step, ratio of thrusts) equals the load fraction of a uniform wind step
    # (to 0.1 %: the central differences of the two differ at third order)
    c = fm.coupling.per_wind
    assert c["thrust_factor"] == pytest.approx(c["load_fraction_wind"], rel=3e-3)
    # a uniform mode shape would be the tower's: every factor 1
    from dataclasses import replace
    flat = replace(plant_mp, phi_el=np.ones_like(plant_mp.phi_el))
    one = coupling_at(p, flat, 18.0, 1.2671, 0.26)
    assert [one[k] for k in ("load_fraction_static", "load_fraction_wind", "load_fraction_pitch",
                             "thrust_factor", "torque_factor")] == pytest.approx([1.0] * 5)


def test_flap_observer_and_schedule(models):
    from cosim.controllers.turbine.estimation import FlapObserver
    from cosim.controllers.turbine.nmpc import OperatingSchedule, power_controlled_model

    m6, m8 = (power_controlled_model(m) for m in models)
    fm = m8.params.flap
    s6 = OperatingSchedule(m6, "nrel5mw", lambda: 18.0)
    s8 = OperatingSchedule(m8, "nrel5mw", lambda: 18.0)
    (x6, u6), (x8, u8) = s6.at(18.0), s8.at(18.0)
    assert x8[:6] == pytest.approx(x6, rel=1e-12) and u8 == pytest.approx(u6, rel=1e-12)
    thrust = float(m6.params.aero(x6, [18.0])[1])
    q_static = fm.static_deflection(thrust, x6[0])
    assert x8[6] == pytest.approx(q_static, rel=1e-12) and x8[7] == 0.0
    # open-loop observer: from 1 m off the static deflection, constant wind, no tower motion,
    # it settles on the static deflection of the model's thrust (aerodynamic damping)
    obs = FlapObserver(m8)
    obs.start(x8, 18.0)
    assert obs.q == pytest.approx(q_static, rel=1e-9)
    obs.q += 1.0
    for _ in range(200):                       # 10 s in 0.05 s samples
        obs.step(0.05, x8, 18.0, 0.0)
    assert obs.q == pytest.approx(q_static, abs=1e-3) and abs(obs.qd) < 1e-3
    # a steady tower-top acceleration a deflects it by -m_c a / stiffness (the coupling mass)
    for _ in range(200):
        obs.step(0.05, x8, 18.0, 0.1)
    k = fm.flap_stiffness(x8[0])
    assert obs.q == pytest.approx(q_static - fm.modal.m_c * 0.1 / k, abs=1e-3)


@pytest.mark.parametrize("wind", [12.0, 22.0])
def test_flap_self_damping_is_the_bems(models, wind):
    """The variant's aerodynamic + structural damping of the flap row, d g_f / d qdot (g_f =
    m_c xddot_T + m_f qddot, the flap row's generalised force), against the plant's BEM
    self-damping sum(d f_n / dv phi^2) + c_f at the operating point (flap.coupling_at; the
    model's is the average over 12-22 m/s of its residual plus gamma eta_T dF/dv of its table)."""
    from cosim.controllers.turbine.nmpc import operating_reference
    from cosim.models.turbine.flap import collective_matrices

    m8 = models[1]
    fm = m8.params.flap
    om, th, tg = operating_reference("nrel5mw", wind)
    x = np.array([om, 0.0, 0.0, th, 0.0, tg, 0.0, 0.0])
    xs = ca.SX.sym("x", 8)
    J = np.array(ca.Function("J", [xs], [ca.jacobian(m8.f(xs, [th, tg], [wind]), xs)])(x))
    M, _, _ = collective_matrices(fm.modal, fm.n_blades)
    model_damping = -float(M[1] @ J[[2, 7], 7])
    p = turbine_params("nrel5mw")
    bem = coupling_at(p, fm.modal, wind, om, th)["self_damping"] + fm.modal.c_f
    assert model_damping == pytest.approx(bem, rel=0.06)      # 0.96-1.03 at 12-22 m/s
    # without the residual term the model damps the mode by only about two thirds of that
    assert (model_damping - fm.coupling.residual_damping) / bem < 0.8


@pytest.mark.parametrize("mode", ["observer", "quasi_static"])
def test_estimator_flap_states_in_steady_operation(models, mode):
    """The measured-signal estimator of the flap variant, constant measurements at the 18 m/s
    operating point: the flap states settle on the static deflection at the estimated thrust
    (quasi_static: at every sample), rate 0; the 6 common states equal the 6-state model's."""
    from types import SimpleNamespace

    from cosim.controllers.turbine.estimation import TurbineStateEstimator
    from cosim.controllers.turbine.nmpc import operating_reference, power_controlled_model

    s = SimpleNamespace(notch_frequency=0.0, notch_beta_num=0.0, notch_beta_den=0.25,
                        speed_corner=10.0, pitch_corner=6.0, torque_corner=10.0, acc_corner=10.0,
                        tower_leak=0.1, wind_free_stream=False, flap_estimate=mode)
    om, th, tg = operating_reference("nrel5mw", 18.0)
    m6, m8 = (power_controlled_model(m) for m in models)
    inputs = {"gen_speed": om * 97.0, "pitch": th, "gen_torque": tg, "tower_top_acc": 0.0}
    u = np.array([th, 97.0 * tg * om])
    out = {}
    for name, m in (("6", m6), ("8", m8)):
        est = TurbineStateEstimator(m, lambda: s, lambda t, v: np.array([v]))
        for k in range(400):                                   # 20 s
            x, xd, w = est.measure(0.05 * k, inputs, u)
        out[name] = (x, xd, w)
    x6, x8 = out["6"][0], out["8"][0]
    assert x8[:6] == pytest.approx(x6, rel=1e-9, abs=1e-12)
    assert out["8"][2] == pytest.approx(out["6"][2], rel=1e-12)
    thrust = float(m8.params.aero(np.r_[x8[:6], 0.0, 0.0], out["8"][2])[1])
    assert x8[6] == pytest.approx(m8.params.flap.static_deflection(thrust, x8[0]), rel=1e-6)
    assert abs(x8[7]) < 1e-6 and abs(out["8"][1][7]) < 1e-5
