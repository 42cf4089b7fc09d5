"""Steady BEM of the turbine plant vs ROSCO's table, an independent classic BEM, and the NREL
5-MW published figures."""
import numpy as np
import pytest

from cosim.models.turbine.bem import SteadyRotor, polar_function
from cosim.models.turbine.deck import find_deck
from cosim.models.turbine.params import DEG, RPM, nrel5mw, turbine_params, windpact15
from cosim.models.turbine.reduced import read_table

_DECK = find_deck()
ROSCO_TABLE = None if _DECK is None else _DECK / "Cp_Ct_Cq.NREL5MW.txt"


@pytest.fixture(scope="module")
def rotor():
    return SteadyRotor(nrel5mw())


def test_polar_lookup_matches_source_data():
    p = nrel5mw()
    f = polar_function(p)
    rng = np.random.default_rng(0)
    for i, (alpha, cl, cd) in enumerate(p.blade.polars):
        for a in rng.uniform(-np.pi, np.pi, 20):
            got = np.array(f([a, i])).ravel()
            assert got == pytest.approx([np.interp(a, alpha, cl), np.interp(a, alpha, cd)], abs=1e-12)


@pytest.mark.skipif(ROSCO_TABLE is None, reason="rosco wheel's NREL-5MW deck not installed")
def test_steady_cp_ct_vs_rosco_table(rotor):
    """Model differences (no tilt/precone-induced skew, Hansen-form BEM, Buhl) give |dCp| up to
    ~0.02 and |dCt| up to ~0.015 in the operating region (measured: dCp +0.019 at TSR 7.5, 0 deg)."""
    t = read_table(ROSCO_TABLE)
    for pitch, tsr in [(0, 6), (0, 7.5), (0, 9), (2, 7.5), (5, 6), (5, 9), (10, 6), (10, 4)]:
        i, j = list(t["tsr"]).index(tsr), list(t["pitch_deg"]).index(pitch)
        r = rotor(10.0, tsr * 10.0 / 63.0, pitch * DEG)
        assert r["cp"] == pytest.approx(t["cp"][i, j], abs=0.025), (pitch, tsr)
        assert r["ct"] == pytest.approx(t["ct"][i, j], abs=0.02), (pitch, tsr)


def test_peak_cp_near_jonkman(rotor):
    """Jonkman et al. 2009: peak Cp 0.482 at TSR 7.55, pitch 0."""
    tsr = np.arange(6.0, 9.51, 0.25)
    cp = np.array([rotor(8.0, x * 8.0 / 63.0, 0.0)["cp"] for x in tsr])
    k = int(np.argmax(cp))
    assert cp[k] == pytest.approx(0.482, abs=0.01)
    assert 7.0 <= tsr[k] <= 8.25


def test_rated_aero_torque(rotor):
    """11.4 m/s, 12.1 rpm, pitch 0: aero torque close to rated (5.29661 MW / 12.1 rpm = 4.18 MN m)."""
    r = rotor(11.4, 12.1 * RPM, 0.0)
    assert r["torque"] == pytest.approx(5.29661e6 / (12.1 * RPM), rel=0.03)
    assert r["residual"] < 1e-5


def _classic_bem(p, wind, omega, pitch):
    """Textbook BEM (a, a' iteration with Prandtl F and Buhl's correction), written separately."""
    b = p.blade
    B, rho, R, Rh = p.n_blades, p.air_density, p.tip_radius, p.hub_radius
    cone = p.precone
    v0 = wind * np.cos(cone) * np.cos(p.shaft_tilt)
    torque = thrust = 0.0
    for r, dr, c, tw, af in zip(b.r, b.dr, b.chord, b.twist, b.airfoil):
        al, cl_t, cd_t = b.polars[af]
        rp = r * np.cos(cone)
        a, ap = 0.2, 0.0
        for _ in range(3000):
            phi = np.arctan2(v0 * (1 - a), omega * rp * (1 + ap))
            cl, cd = np.interp(phi - tw - pitch, al, cl_t), np.interp(phi - tw - pitch, al, cd_t)
            cn, ct = cl * np.cos(phi) + cd * np.sin(phi), cl * np.sin(phi) - cd * np.cos(phi)
            s = max(abs(np.sin(phi)), 1e-3)
            F = (2 / np.pi) ** 2 * np.arccos(np.exp(-B / 2 * (R - r) / (r * s))) * \
                np.arccos(np.exp(-B / 2 * (r - Rh) / (Rh * s)))
            w2 = (v0 * (1 - a)) ** 2 + (omega * rp * (1 + ap)) ** 2
            # local thrust coefficient of the annulus and its momentum inversion
            ct_loc = B * 0.5 * w2 * c * cn / (np.pi * rp * v0 ** 2)
            if ct_loc <= 0.96 * F:
                a_new = (1 - np.sqrt(max(1 - ct_loc / F, 0.0))) / 2
            else:   # Buhl (2005)
                a_new = (18 * F - 20 - 3 * np.sqrt(ct_loc * (50 - 36 * F) + 12 * F * (3 * F - 4))) \
                    / (36 * F - 50)
            ap_new = B * 0.5 * w2 * c * ct / (4 * np.pi * rho * rp ** 2 * F * v0 * (1 - a) * omega) * rho
            a, ap = a + 0.2 * (a_new - a), ap + 0.2 * (ap_new - ap)
        w2 = (v0 * (1 - a)) ** 2 + (omega * rp * (1 + ap)) ** 2
        torque += B * 0.5 * rho * w2 * c * ct * rp * dr
        thrust += B * 0.5 * rho * w2 * c * cn * np.cos(cone) * dr
    return torque, thrust


@pytest.mark.parametrize("pitch_deg,tsr", [(0.0, 7.5), (4.0, 6.0), (0.0, 10.0)])
def test_plant_bem_equals_classic_bem(rotor, pitch_deg, tsr):
    p = nrel5mw()
    om = tsr * 9.0 / p.tip_radius
    q, t = _classic_bem(p, 9.0, om, pitch_deg * DEG)
    r = rotor(9.0, om, pitch_deg * DEG)
    assert r["torque"] == pytest.approx(q, rel=2e-3)
    assert r["thrust"] == pytest.approx(t, rel=2e-3)


def test_ice_lowers_power_and_windpact_scaling():
    p = nrel5mw()
    s = SteadyRotor(p)
    clean = s(10.0, 7.5 * 10 / 63, 0.0)
    iced = s(10.0, 7.5 * 10 / 63, 0.0, ice=1.0)
    assert iced["cp"] < 0.8 * clean["cp"]
    # WindPACT: the 5-MW blade span-scaled onto 1.75..35 m -> nearly the same Cp at the same TSR
    # (no Re effects; the larger hub-radius ratio 0.05 vs 0.024 costs ~1.4 %)
    w = windpact15()
    sw = SteadyRotor(w)
    cw = sw(10.0, 7.5 * 10 / w.tip_radius, 0.0)
    assert cw["cp"] == pytest.approx(clean["cp"], rel=0.03)
    assert cw["cp"] < clean["cp"]
    with pytest.raises(ValueError, match="unknown turbine"):
        turbine_params("vestas")


def test_region3_pitch_and_region2_gain_vs_jonkman():
    """Jonkman et al. 2009 Table 7-1: rated-speed pitch 6.60 / 14.92 / 23.47 deg at 13 / 18 /
    25 m/s; sec. 7.3: region-2 gain K = 0.0255764 N m/rpm^2 (HSS)."""
    from cosim.models.turbine.operating import operating_point, optimal_mode

    for wind, pitch_deg in [(13.0, 6.60), (18.0, 14.92), (25.0, 23.47)]:
        op = operating_point("nrel5mw", wind)
        assert op["region"] == 3 and op["rotor_speed"] == pytest.approx(12.1 * RPM)
        assert op["pitch"] / DEG == pytest.approx(pitch_deg, abs=1.0)
    k_rpm = optimal_mode("nrel5mw")["k_opt"] * RPM ** 2
    assert k_rpm == pytest.approx(0.0255764, rel=0.06)
    op = operating_point("nrel5mw", 8.0)
    assert op["region"] == 2 and op["pitch"] == 0.0
    r = SteadyRotor(nrel5mw())(8.0, op["rotor_speed"], 0.0)
    assert r["torque"] == pytest.approx(97.0 * op["gen_torque"], rel=1e-6)


def test_committed_data_files_match_the_rosco_deck(tmp_path):
    """The compact data files are a faithful extraction of the OpenFAST deck in the rosco wheel."""
    import filecmp

    from cosim.models.turbine.deck import extract_nrel5mw, find_deck
    from cosim.models.turbine.params import DATA_DIR

    deck = find_deck()
    if deck is None:
        pytest.skip("rosco wheel's NREL-5MW deck not installed")
    extract_nrel5mw(deck, tmp_path)
    files = sorted(tmp_path.rglob("*.txt"))
    assert len(files) == 11
    for f in files:
        assert filecmp.cmp(f, DATA_DIR / f.relative_to(tmp_path), shallow=False), f.name
    for f in files:
        assert "NREL, Apache-2.0" in f.read_text()
