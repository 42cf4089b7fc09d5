"""Full-field turbulence and rotational sampling (issue 14), against independent references:
the generated field's point spectrum and two-point coherence against the IEC 61400-1 ed. 3
Kaimal and exponential-coherence formulas (our own numpy implementation,
``cosim.models.turbine.wind.kaimal_psd`` and ``iec_coherence`` below); bilinear sampling exact on
linear fields; a uniform field reproducing the hub-point plant; linear shear giving the blades'
1P loads of the linearised plant's amplitude; the coherence lowering the rotor-average wind's
std below the hub point's; and the 3P content that rotational sampling puts into the rotor
torque."""
import numpy as np
import pytest
from scipy import signal

from cosim.models.turbine.params import nrel5mw
from cosim.models.turbine.plant import PlantModel
from cosim.models.turbine.rotor_sampling import FieldSampler, RotorWind, element_positions
from cosim.models.turbine.turbulence_field import (
    TurbulenceField,
    field_from_function,
    generate_field,
    rotor_axes,
)
from cosim.models.turbine.wind import kaimal_length_scales, kaimal_psd, ntm_sigma

V = 15.0


def iec_coherence(f, r, v_hub, l_c=340.2):
    """IEC 61400-1 ed. 3 eq. B.4: exp(-12 sqrt((f r / V)^2 + (0.12 r / L_c)^2)), L_c = 8.1 x 42 m."""
    return np.exp(-12.0 * np.sqrt((f * r / v_hub) ** 2 + (0.12 * r / l_c) ** 2))


@pytest.fixture(scope="module")
def long_field():
    """One hour of u on a 3 x 3 grid, 15 m apart, 0.5 s (cheap: 9 points)."""
    return generate_field(V, "A", seed=3, duration=3600.0, dt=0.5, half_width=15.0, n_points=3)


def test_point_spectrum_matches_iec_kaimal(long_field):
    f, dt = long_field, long_field.dt
    sigma1 = ntm_sigma(V, "A")
    lu = kaimal_length_scales(90.0)[0]
    psd = []
    for iz in range(3):
        for iy in range(3):
            fr, p = signal.welch(f.u[:, iz, iy] - f.u[:, iz, iy].mean(), fs=1 / dt, nperseg=512)
            psd.append(p)
    psd = np.mean(psd, axis=0)
    ref = kaimal_psd(fr, sigma1, lu, V)
    for lo, hi in ((0.01, 0.03), (0.03, 0.1), (0.1, 0.3), (0.3, 0.9)):
        band = (fr >= lo) & (fr < hi)
        assert np.mean(psd[band]) == pytest.approx(np.mean(ref[band]), rel=0.2), (lo, hi)
    assert np.std(f.u[:, 1, 1]) == pytest.approx(sigma1, rel=0.15)
    # the mean profile is the power law with alpha = 0.2 (IEC 6.3.1.2)
    means = f.u.mean(axis=(0, 2))
    assert means == pytest.approx(V * (f.z / 90.0) ** 0.2, rel=0.03)


def test_two_point_coherence_matches_iec(long_field):
    f = long_field
    fs = 1 / f.dt
    for pairs, r in ((([1, 0], [1, 1]), 15.0), (([1, 0], [1, 2]), 30.0)):   # (iz, iy) lateral
        coh = []
        for iz in range(3):
            a, b = f.u[:, iz, pairs[0][1]], f.u[:, iz, pairs[1][1]]
            fr, c = signal.coherence(a, b, fs=fs, nperseg=128)
            coh.append(np.sqrt(c))
        coh = np.mean(coh, axis=0)
        for lo, hi in ((0.015, 0.05), (0.05, 0.12)):
            band = (fr >= lo) & (fr < hi)
            ref = np.mean(iec_coherence(fr[band], r, V))
            assert np.mean(coh[band]) == pytest.approx(ref, abs=0.08), (r, lo, hi)
    # vertical pairs follow the same law (isotropic in y-z)
    fr, c = signal.coherence(f.u[:, 0, 1], f.u[:, 1, 1], fs=fs, nperseg=128)
    band = (fr >= 0.015) & (fr < 0.05)
    assert np.mean(np.sqrt(c[band])) == pytest.approx(np.mean(iec_coherence(fr[band], 15.0, V)),
                                                      abs=0.1)


def test_field_file_round_trip_and_header(tmp_path):
    box = generate_field(12.0, "B", seed=5, duration=20.0, dt=0.1, n_points=3, half_width=60.0,
                         components="uvw")
    path = box.save(tmp_path / "f.npz")
    back = TurbulenceField.load(path)
    assert back.header["seed"] == 5 and back.header["turbulence_class"] == "B"
    assert "Kaimal" in back.header["spectrum"] and "coherence" in back.header["coherence"]
    assert back.header["generator"].startswith("pyconturb")
    np.testing.assert_array_equal(back.u, box.u)
    assert back.v.shape == back.u.shape and np.std(back.w) < np.std(back.v) < np.std(back.u)
    (tmp_path / "bad.npz").write_bytes(b"nope")
    with pytest.raises(ValueError, match="not a wind field file"):
        TurbulenceField.load(tmp_path / "bad.npz")


def test_bilinear_linear_in_time_exact_on_linear_fields():
    y, z = rotor_axes(65.0, 5, 90.0)
    t = np.arange(0.0, 10.0, 0.5)
    box = field_from_function(lambda t, y, z: 10 + 0.3 * t + 0.05 * y - 0.02 * (z - 90), t, y, z)
    s = FieldSampler(box)
    yy, zz = np.array([-61.3, 0.0, 12.7, 40.0]), np.array([31.0, 90.0, 101.2, 140.0])
    np.testing.assert_allclose(s(3.7, yy, zz), 10 + 0.3 * 3.7 + 0.05 * yy - 0.02 * (zz - 90),
                               rtol=1e-12)
    # outside the grid: the edge value; beyond the last time (not periodic): the last slice
    assert s(3.7, 100.0, 90.0) == pytest.approx(10 + 0.3 * 3.7 + 0.05 * 65.0)
    assert s(50.0, 0.0, 90.0) == pytest.approx(10 + 0.3 * t[-1])


def test_element_positions_follow_the_blades():
    r = np.array([10.0, 60.0])
    y, z = element_positions(0.3, r, 0.0, 90.0, 3)
    psi = 0.3 + 2 * np.pi * np.array([0, 0, 1, 1, 2, 2]) / 3
    np.testing.assert_allclose(y, np.tile(r, 3) * np.sin(psi))
    np.testing.assert_allclose(z, 90.0 + np.tile(r, 3) * np.cos(psi))


# ------------------------------------------------------------------------------------------
# The plant with rotational sampling
# ------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def plant():
    return PlantModel(nrel5mw())


def _simulate(m, wind, stop, *, shear=0.0, shadow=0.0, hold=0.0, pitch=0.25):
    """Plant + a fixed pitch and rated torque, 0.05 s steps.  wind: a RotorWind (full field,
    sampled mid-step) or a function t -> hub-point speed.  Returns (t, outputs (n, ny))."""
    p, h = m.p, 0.05
    q = [0.0, hold, shear, shadow, p.air_density]
    field = isinstance(wind, RotorWind)

    def inputs(t, x):
        if field:
            psi = x[0] + 0.5 * h * x[1]
            return [wind.hub(t + 0.5 * h), pitch, p.rated_gen_torque], wind.elements(t + 0.5 * h, psi)
        return [wind(t), pitch, p.rated_gen_torque], None

    u, w = inputs(0.0, np.zeros(2))
    x = m.initial_state(u, q, p.rated_rotor_speed, pitch, p.rated_gen_torque, w=w)
    step = m.stepper(2, field=field)
    rows = []
    for k in range(int(round(stop / h))):
        u, w = inputs(k * h, x)
        x, y = step(x, u, q, w, h) if field else step(x, u, q, h)
        x = x.full().ravel()
        rows.append(np.array(y.nonzeros()))
    return np.arange(1, len(rows) + 1) * h, np.array(rows)


def _col(name):
    from cosim.models.turbine.plant import OUTPUT_NAMES
    return OUTPUT_NAMES.index(name)


def _grid_field(fn, stop=40.0):
    y, z = rotor_axes(65.0, 11, 90.0)
    return field_from_function(fn, np.arange(0.0, stop + 1.0, 0.05), y, z)


def test_uniform_field_reproduces_hub_point(plant):
    gust = lambda t: 16.0 + 2.0 * np.sin(0.3 * t)
    box = _grid_field(lambda t, y, z: gust(t) + 0 * y)
    _, y_hub = _simulate(plant, gust, 10.0)
    # the hub-point run holds wind(t) over a step; the field run samples the middle of it
    _, y_ff = _simulate(plant, RotorWind(box, plant.p), 10.0)
    series = box.u[:, 0, 0].astype(float)   # the field's own samples, linear in time
    _, y_mid = _simulate(plant, lambda t: np.interp(t + 0.025, box.t, series), 10.0)
    np.testing.assert_allclose(y_ff, y_mid, rtol=1e-9, atol=1e-6)
    assert np.max(np.abs(y_ff[:, 0] - y_hub[:, 0])) > 1e-6   # the two samplings do differ


def _linear_1p_amplitude(m, v, s, pitch=0.25):
    """Analytic 1P amplitude of blade 1's root flap moment under u = v + s (z - z_hub), rotor
    held: the plant linearised at the uniform-wind equilibrium (tower shadow off, so it is time
    invariant in the element winds) and its frequency response at Omega to the element-wind
    phasors s r_e cos(cone) exp(i 2 pi k / 3): |(C (i Omega I - A)^-1 B_w + D_w) d|."""
    import casadi as ca

    p, om = m.p, m.p.rated_rotor_speed
    q, u, w0 = [0.0, 1.0, 0.0, 0.0, p.air_density], [v, pitch, p.rated_gen_torque], \
        v * np.ones(m.N)
    x0 = m.initial_state(u, q, om, pitch, p.rated_gen_torque, w=w0)
    fns, X, W = m.field_functions(), ca.MX.sym("x", m.nx), ca.MX.sym("w", m.N)
    f = fns["rhs"](X, u, q, W)
    y = fns["outputs"](X, u, q, W)[_col("root_flap_moment_1")]
    jac = ca.Function("linear_1p", [X, W], [ca.jacobian(f, X), ca.jacobian(f, W), ca.jacobian(y, X),
                                      ca.jacobian(y, W)])
    A, Bw, C, Dw = (np.array(j) for j in jac(x0, w0))
    d = s * np.tile(p.blade.r, 3) * np.cos(p.precone) * \
        np.exp(2j * np.pi * np.repeat(np.arange(3), p.blade.r.size) / 3)
    G = C @ np.linalg.solve(1j * om * np.eye(m.nx) - A, Bw) + Dw
    return float(abs((G @ d)[0]))


def test_linear_shear_gives_1p_blade_loads(plant):
    """u = V + s (z - z_hub): each element sees V + s r cos(cone) cos(psi_k), a 1P oscillation;
    with the rotor held, blade 1's root flap moment oscillates at 1P with the amplitude of the
    linearised plant's frequency response (measured 0.7 % apart at s = 0.01), linearly in s, the
    three blades 120 deg apart, and the rotor torque (sum over blades) carries no 1P."""
    p = plant.p
    f1p = p.rated_rotor_speed / (2 * np.pi)
    amp = {}
    for s in (0.01, 0.02):
        box = _grid_field(lambda t, y, z, s=s: 16.0 + s * (z - 90.0) + 0 * y)
        rw = RotorWind(box, p)
        yy, zz = rw.positions(0.7)
        np.testing.assert_allclose(rw.elements(1.0, 0.7), 16.0 + s * (zz - 90.0), rtol=1e-12)
        t, y = _simulate(plant, rw, 40.0, hold=1.0)
        keep = t >= 20.0
        tt = t[keep]
        basis = np.c_[np.ones(tt.size), np.cos(2 * np.pi * f1p * tt), np.sin(2 * np.pi * f1p * tt)]
        coef = {}
        for k in (1, 2, 3):
            c, *_ = np.linalg.lstsq(basis, y[keep, _col(f"root_flap_moment_{k}")], rcond=None)
            coef[k] = c
        a1 = np.hypot(*coef[1][1:])
        amp[s] = a1
        ph = [np.arctan2(-coef[k][2], coef[k][1]) for k in (1, 2, 3)]
        lag = np.mod(np.diff(ph), 2 * np.pi)
        np.testing.assert_allclose(lag, 2 * np.pi / 3 * np.ones(2), atol=0.05)
        ct, *_ = np.linalg.lstsq(basis, y[keep, _col("aero_torque")], rcond=None)
        assert np.hypot(*ct[1:]) < 1e-3 * abs(ct[0])
        # fitted 1P explains the blade moment's oscillation (no other content)
        resid = y[keep, _col("root_flap_moment_1")] - basis @ coef[1]
        assert np.std(resid) < 0.05 * a1
    assert amp[0.02] / amp[0.01] == pytest.approx(2.0, rel=0.02)
    assert amp[0.01] == pytest.approx(_linear_1p_amplitude(plant, 16.0, 0.01), rel=0.03)


def test_rotor_average_below_hub_and_3p_in_torque(plant):
    """Turbulence without mean shear, rotor held: rotational sampling puts a 3P peak into the rotor
    torque that the hub-point series (same hub wind, applied uniformly) does not have, and the
    field's rotor-disk average varies less than its hub point (IEC coherence)."""
    p = plant.p
    box = generate_field(16.0, "A", seed=7, duration=120.0, dt=0.05, n_points=9, alpha=0.0)
    rw = RotorWind(box, p)
    hub = np.array([rw.hub(t) for t in box.t])
    avg = np.array([rw.sampler.rotor_average(t, 90.0, 63.0) for t in box.t])
    assert np.std(avg) < 0.8 * np.std(hub)
    t, y_ff = _simulate(plant, rw, 120.0, hold=1.0)
    _, y_hp = _simulate(plant, lambda tt: rw.hub(tt + 0.025), 120.0, hold=1.0)
    f3p = 3 * p.rated_rotor_speed / (2 * np.pi)

    def peak_ratio(x):
        fr, psd = signal.welch(x[t >= 10.0] - x[t >= 10.0].mean(), fs=20.0, nperseg=1024)
        at = np.abs(fr - f3p) < 0.03
        near = (np.abs(fr - f3p) > 0.08) & (np.abs(fr - f3p) < 0.2)
        return np.mean(psd[at]) / np.mean(psd[near])

    q_ff, q_hp = y_ff[:, _col("aero_torque")], y_hp[:, _col("aero_torque")]
    assert peak_ratio(q_ff) > 3.0
    assert peak_ratio(q_hp) < 2.0
    # the rotor-effective torque varies less in the full field (coherence) than at the hub
    assert np.std(q_ff[t >= 10]) < np.std(q_hp[t >= 10])


def test_exudyn_plant_samples_the_field_at_its_nodes():
    """The flexible plant's BEM sees the field at its deflected node positions: a uniform field
    gives its hub-point loads without shear, a linear vertical shear field V + s (z - z_hub)
    exactly at the nodes' heights."""
    pytest.importorskip("exudyn")
    from cosim.models.turbine.exudyn_nrel5mw import FlexibleTurbine, FlexSettings, default_params

    p = nrel5mw()
    ft = FlexibleTurbine(p, FlexSettings())
    q = {**default_params(p), "shear_exp": 0.0}
    ft.initialise(16.0, p.rated_rotor_speed, 0.25, p.rated_gen_torque, 0.4, steady=False, q=q)
    hub = ft.aero_loads(16.0, q)
    ft.wind_field = RotorWind(_grid_field(lambda t, y, z: 16.0 + 0 * y), p)
    full = ft.aero_loads(16.0, {**q, "shear_exp": 0.3})
    np.testing.assert_allclose(full["p_n"], hub["p_n"], rtol=1e-12)
    s = 0.02
    ft.wind_field = RotorWind(_grid_field(lambda t, y, z: 16.0 + s * (z - 90.0) + 0 * y), p)
    pos = hub["positions"]
    free = ft._wind_at(pos, 16.0, {**q, "tower_shadow": 0.0})
    np.testing.assert_allclose(free, 16.0 + s * (pos[:, 2] - 90.0), rtol=1e-12)


def test_wind_field_command(tmp_path):
    from tests.helpers import run_cli

    out = tmp_path / "f.npz"
    res = run_cli("wind-field", str(out), "--mean-speed", "12", "--seed", "4", "--points", "3",
                  "--duration", "10", "--dt", "0.5", "--half-width", "20", "--class", "B")
    assert res.returncode == 0, res.stderr
    box = TurbulenceField.load(out)
    assert box.u.shape == (20, 3, 3) and box.header["seed"] == 4
    assert box.header["sigma"][0] == pytest.approx(ntm_sigma(12.0, "B"))
    bad = run_cli("wind-field", str(out), "--mean-speed", "12", "--points", "4")
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
