"""Reduced rotorcraft model (cosim.models.rotorcraft.longitudinal) and plant physics (cosim.models.rotorcraft.plant)."""
import math

import numpy as np
import pytest
from scipy.optimize import fsolve

from cosim.models.rotorcraft import longitudinal as rc
from cosim.models.rotorcraft import plant as rp

P = rc.RotorcraftParams()
F = rc.dynamics_function(P)
OUT = rc.output_function(P)
NAMES = OUT.name_out()


def _level_trim(V, guess):
    """Numerical level-flight trim (collective, cyclic, pitch) with scipy, rotor at nominal."""
    def res(z):
        x = [0, 50, V, 0, z[2], 0, P.omega_nominal, 1e6]
        return np.array(F(x, z[:2])).ravel()[[2, 3, 5]]

    z, info, ier, msg = fsolve(res, guess, xtol=1e-12, full_output=True)
    assert ier == 1, msg
    return z


def test_hover_trim_matches_momentum_theory():
    # numerical trim of the full reduced dynamics (inflow found by the model's Newton iteration)
    x0, u0, info = rc.hover_trim(20.0, P)
    z = _level_trim(1e-6, [u0[0] + 0.02, 0.01, 0.01])
    x = [0, 50, 1e-6, 0, z[2], 0, P.omega_nominal, 1e6]
    o = dict(zip(NAMES, (float(v) for v in OUT(x, z[:2]))))
    W = P.mass * P.g
    v_h = math.sqrt(W / (2 * P.rho * math.pi * P.radius ** 2))      # momentum theory
    assert o["T"] == pytest.approx(W, rel=1e-6)
    assert o["v_i"] == pytest.approx(v_h, rel=1e-5)
    # blade-element collective for that inflow, and the closed-form trim agrees
    ct = W / (P.rho * math.pi * P.radius ** 2 * (P.omega_nominal * P.radius) ** 2)
    th0 = 1.5 * (4 * ct / (P.lift_slope * P.solidity) + v_h / (P.omega_nominal * P.radius))
    assert z[0] == pytest.approx(th0, rel=1e-5)
    assert u0[0] == pytest.approx(th0, rel=1e-9)
    assert abs(z[1]) < 1e-6 and abs(z[2]) < 1e-6
    # ideal induced power T v_h + profile power, with the loss fraction
    prof = P.rho * math.pi * P.radius ** 2 * (P.omega_nominal * P.radius) ** 3 * P.solidity \
        * P.cd0 / 8
    assert o["P_req"] == pytest.approx((1 + P.power_loss_fraction) * (W * v_h + prof), rel=1e-5)
    # the closed-form trim is an equilibrium of the dynamics (except the engine-power lag row)
    xd = np.array(F(x0, u0)).ravel()
    assert np.max(np.abs(xd[:7])) < 1e-6


def test_power_required_curve_has_a_bucket():
    speeds = np.arange(0.0, 81.0, 5.0)
    guess = np.array([0.19, 0.0, 0.0])
    power, parts = [], []
    for V in speeds:
        guess = _level_trim(max(V, 1e-6), guess)
        x = [0, 50, max(V, 1e-6), 0, guess[2], 0, P.omega_nominal, 1e6]
        o = dict(zip(NAMES, (float(v) for v in OUT(x, guess[:2]))))
        power.append(o["P_req"])
        parts.append((o["P_induced"], o["P_profile"], o["P_parasite"]))
    power = np.array(power)
    k = int(np.argmin(power))
    assert 20.0 <= speeds[k] <= 60.0                  # minimum at a mid speed
    assert power[0] > 1.4 * power[k] and power[-1] > power[k]
    assert np.all(np.diff(power[:k + 1]) < 0) and np.all(np.diff(power[k:]) > 0)
    ind, prof, par = np.array(parts).T
    assert np.all(np.diff(ind) < 0)                   # induced falls with speed
    assert np.all(np.diff(prof) > 0) and np.all(np.diff(par[1:]) > 0)
    # in level flight the rotor's work on the vehicle is the parasite power D V
    for V, z in ((40.0, _level_trim(40.0, guess)),):
        x = [0, 50, V, 0, z[2], 0, P.omega_nominal, 1e6]
        o = dict(zip(NAMES, (float(v) for v in OUT(x, z[:2]))))
        assert o["P_main"] - o["P_induced"] - o["P_profile"] == pytest.approx(
            o["P_parasite"], rel=1e-3)


def test_climb_power_is_weight_times_climb_rate():
    """Steady vertical climb at 2 m/s: extra main-rotor power over hover ~ W vz + induced change
    (momentum theory: v_i = -vz/2 + sqrt(vz^2/4 + v_h^2))."""
    vz = 2.0

    def res(z):
        x = [0, 50, 1e-6, vz, z[2], 0, P.omega_nominal, 1e6]
        return np.array(F(x, z[:2])).ravel()[[2, 3, 5]]

    z = fsolve(res, [0.2, 0.0, 0.0], xtol=1e-12)
    x = [0, 50, 1e-6, vz, z[2], 0, P.omega_nominal, 1e6]
    o = dict(zip(NAMES, (float(v) for v in OUT(x, z[:2]))))
    W = P.mass * P.g
    v_h = math.sqrt(W / (2 * P.rho * math.pi * P.radius ** 2))
    v_i = -vz / 2 + math.sqrt(vz ** 2 / 4 + v_h ** 2)
    assert o["v_i"] == pytest.approx(v_i, rel=1e-4)
    assert o["P_main"] - o["P_profile"] == pytest.approx(W * (vz + v_i), rel=1e-4)


def test_plant_hover_trim_is_equilibrium_and_ground_effect_reduces_power():
    pp = rp.PlantParams()
    import casadi as ca

    x = ca.SX.sym("x", 12)
    u = ca.SX.sym("u", 2)
    xp, up, info = rp.hover_trim(15.0, pp)
    pff = ca.SX.sym("p_ff")
    xd2, outs2 = rp.dynamics(x, u, 0.0, pff, pp)
    fp = ca.Function("fp", [x, u, pff], [xd2, outs2["P_req"], outs2["download"]])
    r, preq, dl = fp(xp, up, info["P_governor_ff"])
    assert np.max(np.abs(np.array(r).ravel())) < 1e-5   # all 12 rows, engines included
    assert float(dl) == pytest.approx(pp.download_fraction * pp.base.mass * pp.base.g
                                      / (1 - pp.download_fraction), rel=1e-5)
    # Cheeseman-Bennett: lower hover -> smaller k_G -> less power for the same weight
    low = rp.hover_trim(5.0, pp)[2]
    high = rp.hover_trim(40.0, pp)[2]
    assert low["k_G"] == pytest.approx(1 - (pp.base.radius / (4 * (5.0 + pp.base.hub_height))) ** 2)
    assert low["P_req"] < high["P_req"]


@pytest.mark.parametrize("speed", [0.0, 5.0, 10.0, 20.0])
def test_ground_effect_fades_with_forward_speed_as_cheeseman_bennett(speed):
    """k_G = 1 - (R/4z)^2 / (1 + (V/v_i)^2) (Cheeseman & Bennett 1955), V/v_i = mu/lambda_i
    computed here from the disc geometry (the in-plane speed mu Omega R over lambda_i Omega R)."""
    import casadi as ca

    pp = rp.PlantParams()
    p = pp.base
    xp, up, info = rp.hover_trim(5.0, pp)
    xp = list(xp)
    xp[2] = speed
    theta, li, omega = xp[4], xp[8], xp[6]
    x = ca.SX.sym("x", 12)
    kg = ca.Function("kg", [x], [rp.dynamics(x, up, 0.0, info["P_governor_ff"], pp)[1]["k_G"]])
    tau = up[1] - theta
    mu = speed * math.cos(tau) / (omega * p.radius)
    z = 5.0 + p.hub_height
    expected = 1 - (p.radius / (4 * z)) ** 2 / (1 + (mu / li) ** 2)
    assert float(kg(xp)) == pytest.approx(expected, rel=1e-12)
    if speed == 0.0:
        assert expected == pytest.approx(info["k_G"], rel=1e-12)   # hover: the hover trim's
    if speed >= 20.0:   # V/v_i = 1.5 with the hover inflow: two thirds of the cushion gone
        assert 1 - expected < 0.35 * (1 - info["k_G"])


def test_inflow_iteration_converges_over_the_cto_envelope():
    """The unrolled Newton iteration solves C_T(blade) = C_T(Glauert) wherever the CTO goes:
    speeds 0-40 m/s, climb/sink -4..4 m/s, pitch -20..15 deg, rotor speed 85-105 %."""
    import casadi as ca

    a = ca.SX.sym("a", 7)
    li, a1 = rc.quasi_steady_inflow(a[0], a[1], a[2], a[3], a[4], a[5], a[6], P)
    r, _ = rc._inflow_residual(li, a[0], a[1], a[2], a[3], a[4], a[5], a[6], P)
    ct = rc.thrust_coefficient_blade(a[0], *rc.disc_components(a[2], a[3], a[1] - a[4], a[6], P),
                                     li, P)
    fn = ca.Function("chk", [a], [r, ct, li])
    rng = np.random.default_rng(1)
    worst = 0.0
    for _ in range(400):
        th0 = rng.uniform(0.12, 0.26)
        thc = rng.uniform(-0.1, 0.1)
        vx, vz = rng.uniform(0, 40), rng.uniform(-4, 4)
        th, q = rng.uniform(-0.35, 0.26), rng.uniform(-0.3, 0.3)
        om = rng.uniform(0.85, 1.05) * P.omega_nominal
        r_, ct_, li_ = (float(v) for v in fn([th0, thc, vx, vz, th, q, om]))
        assert li_ > 0 and ct_ > 0
        worst = max(worst, abs(r_) / ct_)
    assert worst < 1e-9
