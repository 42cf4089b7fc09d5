"""Baseline turbine PI (Jonkman et al. 2009): published gains, gain schedule, torque-law regions,
and closed-loop behaviour on an independent one-DOF rotor with ROSCO's NREL 5-MW Cp table.

``OneDofRotor`` and ``closed_loop`` are also used by tests/controllers/test_discon.py.
"""
import math

import numpy as np
import pytest
from scipy.interpolate import RegularGridInterpolator
from scipy.optimize import brentq

from cosim.controllers.turbine.pi import (
    NREL5MW,
    NREL5MW_GAIN_DATA,
    RPM,
    TURBINES,
    WINDPACT15_GAIN_DATA,
    TurbinePI,
    gain_schedule,
    optimal_region2_k,
    pi_gains,
    pitch_sensitivity,
    torque_law,
)

RATED_GEN = 1173.7 * RPM  # rad/s (Jonkman 2009 table 7-2)


# ------------------------------------------------------------------------ test plant ----------
def read_rosco_cp(path):
    """(pitch_deg (np,), tsr (nt,), cp (nt, np)) from a ROSCO Cp_Ct_Cq file."""
    lines = [ln.strip() for ln in open(path)]

    def idx(tag):
        return next(k for k, ln in enumerate(lines) if ln.startswith("#") and tag in ln)

    pitch = np.array(lines[idx("Pitch angle") + 1].split(), float)
    tsr = np.array(lines[idx("TSR vector") + 1].split(), float)
    rows, i = [], idx("Power coefficient") + 1
    while len(rows) < len(tsr):
        if lines[i] and not lines[i].startswith("#"):
            rows.append([float(x) for x in lines[i].split()])
        i += 1
    return pitch, tsr, np.array(rows)


class OneDofRotor:
    """J dOmega/dt = Q_aero - N T_gen, Q_aero = 0.5 rho pi R^2 V^3 Cp(lambda, theta) / Omega.

    NREL 5-MW: R = 63 m, N = 97, J = 43,784,725 kg m^2 (LSS, Jonkman 2009), rho = 1.225,
    generator efficiency 94.4 %.  Pitch and torque follow their commands ideally.
    """

    def __init__(self, cp_path, omega0, pitch0=0.0, R=63.0, N=97.0, J=43784725.0, rho=1.225):
        p, tsr, cp = read_rosco_cp(cp_path)
        self.cp = RegularGridInterpolator((tsr, np.radians(p)), cp, bounds_error=False,
                                          fill_value=None)
        self.R, self.N, self.J, self.rho = R, N, J, rho
        self.omega, self.pitch, self.torque, self.azimuth = omega0, pitch0, 0.0, 0.0

    def aero_torque(self, omega, v, pitch):
        lam = omega * self.R / v
        cp = max(float(self.cp([[min(max(lam, 2.0), 14.5), pitch]])[0]), 0.0)
        return 0.5 * self.rho * math.pi * self.R**2 * v**3 * cp / max(omega, 1e-3)

    def advance(self, h, v, pitch_cmd, torque_cmd, substeps=5):
        self.pitch, self.torque = pitch_cmd, torque_cmd
        dt = h / substeps
        for _ in range(substeps):  # RK2 (midpoint)
            f = lambda w: (self.aero_torque(w, v, self.pitch) - self.N * self.torque) / self.J  # noqa
            k1 = f(self.omega)
            self.omega += dt * f(self.omega + 0.5 * dt * k1)
            self.azimuth += dt * self.omega

    def measurements(self, v):
        gs = self.omega * self.N
        return {"gen_speed": gs, "rotor_speed": self.omega, "pitch": self.pitch,
                "gen_torque": self.torque, "elec_power": 0.944 * self.torque * gs,
                "wind_speed": v, "tower_top_acc": 0.0, "azimuth": self.azimuth}


def closed_loop(ctrl, rotor, wind, t_end, h=0.05):
    """Sampled loop: at each t the controller reads the rotor at t, its command is held over
    [t, t + h).  Returns dict of arrays t, gen_speed, pitch, torque."""
    ctrl.setup(0.0)
    ctrl.set_inputs({k: v for k, v in rotor.measurements(wind(0.0)).items() if k in ctrl.inputs})
    ctrl.init_outputs(0.0)
    out = {"t": [], "gen_speed": [], "pitch": [], "torque": []}
    try:
        for n in range(int(round(t_end / h))):
            t = n * h
            v = wind(t)
            ctrl.set_inputs({k: x for k, x in rotor.measurements(v).items() if k in ctrl.inputs})
            ctrl.step(t, h)
            pc, tq = ctrl.outputs["pitch_command"], ctrl.outputs["gen_torque_command"]
            assert math.isfinite(pc) and math.isfinite(tq)
            out["t"].append(t); out["gen_speed"].append(rotor.omega * rotor.N)
            out["pitch"].append(pc); out["torque"].append(tq)
            rotor.advance(h, v, pc, tq)
    finally:
        ctrl.terminate()
    return {k: np.array(v) for k, v in out.items()}


@pytest.fixture(scope="module")
def cp_path():
    discon = pytest.importorskip("cosim.controllers.turbine.discon")
    try:
        _, infile = discon.rosco_paths()
    except FileNotFoundError as exc:
        pytest.skip(f"ROSCO's NREL-5MW Cp table is needed for the rotor model: {exc}")
    return infile.parent / "Cp_Ct_Cq.NREL5MW.txt"


# ------------------------------------------------------------------------ gains ---------------
def test_gain_law_reproduces_published_gains():
    # Jonkman 2009 7.4: K_P(0) = 0.01882681 s, K_I(0) = 0.008068634 from I = 43,784,725 kg m^2,
    # Omega_0 = 12.1 rpm, N = 97, dP/dtheta = -25.52e6 W/rad, omega_n = 0.6, zeta = 0.7
    kp, ki = pi_gains(**NREL5MW_GAIN_DATA)
    assert kp == pytest.approx(0.01882681, rel=1e-4)
    assert ki == pytest.approx(0.008068634, rel=1e-4)
    assert (NREL5MW.kp0, NREL5MW.ki0) == (0.01882681, 0.008068634)
    with pytest.raises(ValueError, match="negative"):
        pi_gains(1.0, 1.0, 1.0, 5.0)


def test_gain_schedule_halves_at_theta_k():
    tk = math.radians(6.302336)
    assert gain_schedule(0.0, tk) == 1.0
    assert gain_schedule(tk, tk) * NREL5MW.kp0 == pytest.approx(0.01882681 / 2)
    assert gain_schedule(tk, tk) * NREL5MW.ki0 == pytest.approx(0.008068634 / 2)
    assert gain_schedule(2 * tk, tk) == pytest.approx(1 / 3)
    assert gain_schedule(-0.1, tk) == 1.0


def test_gain_schedule_in_the_controller_step():
    # pure proportional response at pitch theta_K: the command moves by GK K_P e h-independent
    c = TurbinePI("ctrl", ki0=1e-12, max_pitch_rate=10.0, corner_freq=1e6,
                  pitch_0=math.radians(6.302336))
    c.setup(0.0)
    c.set_inputs({"gen_speed": RATED_GEN})
    c.init_outputs(0.0)
    c.set_inputs({"gen_speed": RATED_GEN + 1.0})
    c.step(0.0, 0.01)
    # command = GK(theta_K) K_P e = 0.5 x 0.01882681 x 1 (integral ~ theta_K kept by init)
    assert c.outputs["pitch_command"] - math.radians(6.302336) == pytest.approx(
        0.5 * 0.01882681, rel=1e-3)


# ------------------------------------------------------------------------ torque law ----------
def test_torque_law_regions_against_published_numbers():
    p = NREL5MW
    assert torque_law(p, 600 * RPM, 0.0) == 0.0                          # region 1 (< 670 rpm)
    # region 2: K Omega^2, K = 0.0255764 N m/rpm^2
    for rpm in (900.0, 1000.0, 1100.0):
        assert torque_law(p, rpm * RPM, 0.0) == pytest.approx(0.0255764 * rpm**2, rel=1e-5)
    # region 1.5 ramps linearly from 0 at 670 rpm to K (871 rpm)^2 at 871 rpm
    mid = torque_law(p, 770.5 * RPM, 0.0)
    assert mid == pytest.approx(0.5 * 0.0255764 * 871**2, rel=1e-4)
    # region 3 at rated speed: rated torque 43,093.55 N m (constant power 5.29661 MW)
    assert torque_law(p, RATED_GEN, 0.0) == pytest.approx(43093.55, rel=1e-4)
    assert torque_law(p, 1.05 * RATED_GEN, 0.1) == pytest.approx(5296610 / (1.05 * RATED_GEN))
    assert torque_law(p, 1.05 * RATED_GEN, 0.1, "constant_torque") == pytest.approx(43093.55,
                                                                                    rel=1e-4)
    # pitch above 1 deg forces region 3 even below rated speed; torque capped at 47,402.91
    assert torque_law(p, 1000 * RPM, math.radians(2.0)) == pytest.approx(47402.91)
    # region 2.5: linear, continuous with K Omega^2 at the transition and P/Omega at 99 %
    tr = p.transition_speed
    assert torque_law(p, tr - 1e-9, 0.0) == pytest.approx(torque_law(p, tr + 1e-9, 0.0), rel=1e-6)
    hi = p.rated_torque_speed
    assert torque_law(p, hi - 1e-9, 0.0) == pytest.approx(5296610 / hi, rel=1e-6)
    a, b = torque_law(p, tr + 0.2, 0.0), torque_law(p, tr + 0.4, 0.0)
    assert b - a == pytest.approx(torque_law(p, tr + 0.6, 0.0) - b, rel=1e-9)
    assert 1100 < tr / RPM < 1161.963


def test_torque_rate_and_pitch_rate_limits():
    c = TurbinePI("ctrl", pitch_0=0.0, corner_freq=1e6)  # filter off: the jump passes at once
    c.setup(0.0)
    c.set_inputs({"gen_speed": 900 * RPM})
    c.init_outputs(0.0)
    t0 = c.outputs["gen_torque_command"]
    c.set_inputs({"gen_speed": 1.3 * RATED_GEN})  # big jump: region 3 and a large speed error
    c.step(0.0, 0.1)
    assert c.outputs["gen_torque_command"] - t0 == pytest.approx(1500.0)  # 15,000 N m/s x 0.1 s
    assert c.outputs["pitch_command"] == pytest.approx(math.radians(8.0) * 0.1)  # 8 deg/s


def test_parameters_validated():
    with pytest.raises(ValueError, match="turbine' must be one of 'nrel5mw', 'windpact15', got 'v164'"):
        TurbinePI("ctrl", turbine="v164")
    with pytest.raises(ValueError, match="region3' must be one of"):
        TurbinePI("ctrl", region3="mppt")
    with pytest.raises(ValueError, match="unknown key 'components.ctrl.parameters.kp' .did you mean 'kp0'"):
        TurbinePI("ctrl", kp=1.0)


def test_windpact_preset_uses_the_same_tuning_law():
    w = TURBINES["windpact15"]
    inertia = 2962444.0 + 56.442 * 87.965**2
    dpdt = WINDPACT15_GAIN_DATA["dp_dtheta"]
    kp = 2 * inertia * 20.463 * RPM * 0.7 * 0.6 / (87.965 * -dpdt)
    ki = inertia * 20.463 * RPM * 0.36 / (87.965 * -dpdt)
    assert w.kp0 == pytest.approx(kp) and w.ki0 == pytest.approx(ki)
    assert w.theta_k == pytest.approx(math.radians(5.8334))
    assert w.ref_gen_speed == pytest.approx(1800 * RPM)
    assert torque_law(w, w.ref_gen_speed, 0.0, "constant_torque") == pytest.approx(8376.58)


def test_sensitivity_procedure_against_published_5mw_and_windpact_constants():
    # Jonkman's procedure on the project's 5-MW rotor lands near the published numbers
    a5, tk5, rows5 = pitch_sensitivity("nrel5mw")
    assert a5 == pytest.approx(-25.52e6, rel=0.12)
    assert math.degrees(tk5) == pytest.approx(6.302336, rel=0.2)
    # region-3 operating pitch at 15 and 25 m/s: Jonkman 2009 table 7-1 (10.45, 23.47 deg)
    th = dict((v, math.degrees(t)) for v, t, _ in rows5)
    assert th[15.0] == pytest.approx(10.45, abs=0.5) and th[25.0] == pytest.approx(23.47, abs=0.6)
    k5, cp5, lam5 = optimal_region2_k("nrel5mw")
    assert k5 == pytest.approx(NREL5MW.region2_k, rel=0.06) and 0.47 < cp5 < 0.50
    # the stored WindPACT constants are what the same procedures give
    a, tk, _ = pitch_sensitivity("windpact15")
    assert a == pytest.approx(WINDPACT15_GAIN_DATA["dp_dtheta"], rel=0.01)
    assert math.degrees(tk) == pytest.approx(WINDPACT15_GAIN_DATA["theta_k_deg"], rel=0.01)
    k, _, _ = optimal_region2_k("windpact15")
    assert k == pytest.approx(WINDPACT15_GAIN_DATA["region2_k"], rel=0.01)


# ------------------------------------------------------------------------ closed loop ---------
def test_regulates_rated_speed_at_15ms(cp_path):
    rotor = OneDofRotor(cp_path, omega0=RATED_GEN / 97, pitch0=math.radians(5.0))
    r = closed_loop(TurbinePI("ctrl"), rotor, lambda t: 15.0, 90.0)
    late = r["t"] > 60.0
    err = r["gen_speed"][late] / RATED_GEN - 1.0
    assert abs(err.mean()) < 0.002 and np.abs(err).max() < 0.01
    # equilibrium pitch from the same Cp table: aero power = 5.29661 MW at rated speed
    pitch_eq = brentq(lambda th: rotor.aero_torque(RATED_GEN / 97, 15.0, th) * RATED_GEN / 97
                      - 5296610.0, 0.0, 0.5)
    assert r["pitch"][late].mean() == pytest.approx(pitch_eq, abs=math.radians(0.2))
    assert r["torque"][late].mean() == pytest.approx(43093.55, rel=0.005)
    assert np.all(np.abs(np.diff(r["pitch"])) <= math.radians(8.0) * 0.05 + 1e-12)


def test_region2_settles_on_the_k_omega2_equilibrium(cp_path):
    v = 8.0
    rotor = OneDofRotor(cp_path, omega0=0.8, pitch0=0.0)
    r = closed_loop(TurbinePI("ctrl"), rotor, lambda t: v, 200.0)
    # independent equilibrium: Q_aero(Omega) = N K (N Omega)^2
    w_eq = brentq(lambda w: rotor.aero_torque(w, v, 0.0) - 97 * NREL5MW.region2_k * (97 * w)**2,
                  0.5, 1.25)
    assert r["gen_speed"][-1] / 97 == pytest.approx(w_eq, rel=0.005)
    assert np.all(r["pitch"] == 0.0)  # anti-windup: below rated the integrator sits at 0 pitch
    assert 7.0 < w_eq * 63 / v < 8.2


def test_gust_response_bounded_and_recovers(cp_path):
    from cosim.models.turbine.wind import ecg_speed
    rotor = OneDofRotor(cp_path, omega0=RATED_GEN / 97 * 0.99, pitch0=0.0)
    r = closed_loop(TurbinePI("ctrl"), rotor, lambda t: ecg_speed(t, 10.6, 14.4, 10.0, 5.0), 60.0)
    over = r["gen_speed"].max() / RATED_GEN - 1.0
    assert 0.0 < over < 0.35
    assert abs(r["gen_speed"][-40:].mean() / RATED_GEN - 1.0) < 0.01
    assert np.all(np.abs(np.diff(r["pitch"])) <= math.radians(8.0) * 0.05 + 1e-12)


# ------------------------------------------------------------------------ scenarios -----------
SCENARIOS = __import__("pathlib").Path(__file__).resolve().parents[2] / "scenarios"


@pytest.mark.parametrize("name", ["wind_ecg", "wind_turbulence"])
def test_turbine_scenarios_and_their_sweeps_validate(name):
    from cosim.scenario.scenario_file import load_scenario
    from cosim.sweep.parameter_sweep import combinations, parse_axes

    path = SCENARIOS / f"{name}.toml"
    sc = load_scenario(path)
    axes = parse_axes(sc["sweep"])
    combos = combinations(axes)
    labels = {c[0]["controller"] for c in combos}
    assert labels == {"pi", "rosco", "nmpc"}
    for _, ov in combos:  # every combination is a valid scenario
        load_scenario(path, ov)
    if name == "wind_turbulence":
        keys = {a.name for a in axes}
        speeds = next(a.values for a in axes if a.name.endswith("mean_speed"))
        seeds = next(a.values for a in axes if a.name.endswith("seed"))
        assert speeds == [float(v) for v in range(13, 23)] and len(seeds) >= 2
        assert len(combos) == 10 * len(seeds) * 3 and len(keys) == 3
        assert sc["simulation"]["stop_time"] == 300.0
        assert sc["components"]["wind"]["parameters"]["turbulence_class"] == "A"


def test_wind_ecg_scenario_runs_with_the_pi(tmp_path):
    from cosim.run.scenario_runner import run_scenario

    res = run_scenario(SCENARIOS / "wind_ecg.toml", tmp_path, ["simulation.stop_time=45"])
    assert res.error is None, res.error
    m = res.metrics
    # the gust (20-30 s) drives the rotor above rated; the PI limits it and pitches at <= 8 deg/s
    assert 0.05 < m["rotor_speed_overshoot"] < 0.5
    assert m["pitch_rate_max_deg_s"] <= 8.0 + 1e-6
    assert (tmp_path / "results.csv").is_file()
