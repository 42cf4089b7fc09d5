"""IEC wind inputs: ECG formula, NTM sigma, Kaimal spectrum of generated turbulence, seeds,
rotor grid, .bts and CSV readers, and the wind source components."""
import math
import struct
from importlib.metadata import entry_points

import numpy as np
import pytest
from scipy.signal import welch

from cosim.controllers.turbine.wind_inputs import WindFile, WindGust, WindSteady, WindTurbulence
from cosim.models.turbine import wind


# ---------------------------------------------------------------- ECG ---------------------------
@pytest.mark.parametrize("t, expected", [
    (-1.0, 10.6), (0.0, 10.6), (2.5, 10.6 + 7.2 * (1 - math.cos(math.pi / 4))),
    (5.0, 10.6 + 7.2), (7.5, 10.6 + 7.2 * (1 + math.cos(math.pi / 4))), (10.0, 25.0),
    (30.0, 25.0),
])
def test_ecg_formula_paper_gust(t, expected):
    # V(t) = V_hub + 0.5 V_cg (1 - cos(pi t / T)), 10.6 -> 25 m/s in 10 s (V_cg = 14.4 m/s)
    assert wind.ecg_speed(t, 10.6, 14.4, 10.0) == pytest.approx(expected, abs=1e-12)


def test_ecg_start_time_and_vectorised():
    t = np.array([0.0, 19.9, 20.0, 25.0, 30.0, 31.0])
    v = wind.ecg_speed(t, 12.0, 15.0, 10.0, start_time=20.0)
    assert v == pytest.approx([12.0, 12.0, 12.0, 19.5, 27.0, 27.0])
    with pytest.raises(ValueError, match="rise_time"):
        wind.ecg_speed(1.0, 12.0, 15.0, 0.0)


def test_wind_gust_component_presets_and_step_semantics():
    g = WindGust("wind", paper=True)
    assert (g.p("v_hub"), g.p("amplitude"), g.p("rise_time")) == (10.6, 14.4, 10.0)
    g.setup(0.0)
    assert g.outputs["wind_speed"] == pytest.approx(10.6)
    g.step(5.0, 0.05)  # the output after step(t, h) is the signal at t (held over the step)
    assert g.outputs["wind_speed"] == pytest.approx(17.8)
    g.step(10.0, 0.05)
    assert g.outputs["wind_speed"] == pytest.approx(25.0)
    moved = WindGust("wind", preset="paper", start_time=20.0)
    moved.setup(0.0)
    moved.step(25.0, 0.1)
    assert moved.outputs["wind_speed"] == pytest.approx(17.8)
    iec = WindGust("wind", preset="iec", v_hub=12.0)
    assert iec.p("amplitude") == 15.0 and iec.p("v_hub") == 12.0
    with pytest.raises(ValueError, match="preset' must be one of '', 'iec', 'paper', got 'storm'"):
        WindGust("wind", preset="storm")
    with pytest.raises(ValueError, match="unknown key 'components.wind.parameters.speed'"):
        WindGust("wind", speed=3.0)


def test_wind_steady():
    s = WindSteady("wind", speed=15.0)
    s.setup(0.0)
    s.step(0.0, 0.1)
    assert s.outputs == {"wind_speed": 15.0}


# ---------------------------------------------------------------- NTM / Kaimal ------------------
def test_ntm_sigma_values():
    # sigma_1 = I_ref (0.75 V_hub + 5.6); REFERENCES.md: category A at 13-22 m/s: 2.456-3.536
    assert wind.ntm_sigma(13.0, "A") == pytest.approx(2.456)
    assert wind.ntm_sigma(22.0, "a") == pytest.approx(3.536)
    assert wind.ntm_sigma(15.0, "B") == pytest.approx(0.14 * 16.85)
    assert wind.ntm_sigma(15.0, "C") == pytest.approx(0.12 * 16.85)
    assert wind.ntm_sigma(15.0, "A+") == pytest.approx(0.18 * 16.85)
    with pytest.raises(ValueError, match="unknown turbulence class 'D'"):
        wind.ntm_sigma(15.0, "D")


def test_kaimal_psd_integrates_to_variance():
    # the one-sided Kaimal spectrum integrates to sigma^2 over 0..inf (analytic: 4 tau / (6 tau
    # * 2/3) = 1 times sigma^2)
    L = wind.kaimal_length_scales(90.0)[0]
    assert L == pytest.approx(8.1 * 42.0)
    f = np.concatenate([[0.0], np.logspace(-6, 5, 200001)])
    s = wind.kaimal_psd(f, 2.0, L, 15.0)
    assert np.trapezoid(s, f) == pytest.approx(4.0, rel=2e-3)


@pytest.fixture(scope="module")
def series_a15():
    return wind.generate_turbulence(15.0, "A", seed=7, duration=600.0, dt=0.1, hub_height=90.0)


def test_generated_std_matches_ntm(series_a15):
    u = series_a15.series("hub")
    sigma1 = wind.ntm_sigma(15.0, "A")
    assert len(u) == 6000
    assert abs(u.mean() - 15.0) < 0.05
    assert u.std() == pytest.approx(sigma1, rel=0.10)


def test_generated_spectrum_matches_kaimal(series_a15):
    u = series_a15.series("hub")
    fs, T, V = 10.0, 600.0, 15.0
    f, pxx = welch(u - u.mean(), fs=fs, nperseg=1024)
    L = wind.kaimal_length_scales(90.0)[0]
    # a 600 s series can only hold the band [1/T, fs/2]; its variance is sigma_1^2 (pyconturb
    # scales the discrete spectrum to it), so the reference is Kaimal renormalised to that
    # band with the analytic cumulative F(f) = 1 - (1 + 6 f L / V)^(-2/3)
    cdf = lambda x: 1.0 - (1.0 + 6.0 * x * L / V) ** (-2.0 / 3.0)  # noqa: E731
    ref = wind.kaimal_psd(f, wind.ntm_sigma(V, "A"), L, V) / (cdf(fs / 2) - cdf(1 / T))
    # band-averaged ratio in log-spaced bands (Welch over ~11 segments)
    edges = np.logspace(np.log10(0.02), np.log10(2.0), 7)
    for lo, hi in zip(edges[:-1], edges[1:]):
        band = (f >= lo) & (f < hi)
        ratio = pxx[band].sum() / ref[band].sum()
        assert 0.75 < ratio < 1.25, (lo, hi, ratio)
    # the -5/3 slope: Kaimal falls by a factor 34 from 0.1 to 1 Hz here
    drop = np.interp(0.1, f, pxx) / np.interp(1.0, f, pxx)
    assert drop == pytest.approx(float(wind.kaimal_psd(0.1, 1, L, V) / wind.kaimal_psd(1.0, 1, L, V)),
                                 rel=0.4)


def test_same_seed_same_series_other_seed_differs():
    a = wind.generate_turbulence(14.0, "B", seed=3, duration=60.0, dt=0.1).series()
    b = wind.generate_turbulence(14.0, "B", seed=3, duration=60.0, dt=0.1).series()
    c = wind.generate_turbulence(14.0, "B", seed=4, duration=60.0, dt=0.1).series()
    np.testing.assert_array_equal(a, b)
    assert np.max(np.abs(a - c)) > 0.5


def test_rotor_grid_coherence_and_averaging():
    fld = wind.generate_turbulence(15.0, "A", seed=1, duration=300.0, dt=0.2, grid=3,
                                   rotor_diameter=126.0)
    assert fld.u.shape == (1500, 9)
    hub = fld.series("hub")
    assert fld.y[fld.hub_index] == 0.0 and fld.z[fld.hub_index] == 90.0
    assert hub.mean() == pytest.approx(15.0, abs=1e-6)
    # power-law shear: mean at z = 27 m is 15 (27/90)^0.2
    low = np.where(np.isclose(fld.z, 27.0))[0]
    assert fld.u[:, low].mean() == pytest.approx(15.0 * (27 / 90) ** 0.2, rel=1e-3)
    # neighbour 63 m away is partially coherent; the rotor average fluctuates less than a point
    right = np.where(np.isclose(fld.y, 63.0) & np.isclose(fld.z, 90.0))[0][0]
    rho = np.corrcoef(hub, fld.u[:, right])[0, 1]
    assert 0.1 < rho < 0.95
    avg = fld.series("rotor_average", hub_height=90.0, radius=63.0)
    assert fld.rotor_mask(90.0, 63.0).sum() == 5  # centre + 4 edge midpoints (corners outside)
    assert avg.std() < 0.95 * hub.std()


def test_grid_must_be_odd():
    with pytest.raises(ValueError, match="odd"):
        wind.rotor_grid(90.0, 126.0, 4)


# ---------------------------------------------------------------- files -------------------------
def _bts_bytes(ints, ny, nz, dt, slope, offset, zbot, zhub, uhub, ident=7, ntwr=0):
    """Build a .bts image by hand (independent of cosim.models.turbine.wind.write_bts)."""
    desc = b"hand-made"
    out = struct.pack("<h4i", ident, nz, ny, ntwr, len(ints))
    out += struct.pack("<6f", 10.0, 5.0, dt, uhub, zhub, zbot)
    out += struct.pack("<6f", slope, offset, slope, offset, slope, offset)
    out += struct.pack("<i", len(desc)) + desc
    for step in ints:
        out += struct.pack(f"<{len(step)}h", *step)
    return out


def test_read_bts_layout(tmp_path):
    # 2 y x 2 z points, 2 steps; values per step ordered (z, y, component) with component
    # fastest.  slope 100, offset 0: value = int / 100.
    step0 = [100 * (10 * iz + 2 * iy + ic + 1) for iz in range(2) for iy in range(2)
             for ic in range(3)]
    step1 = [v + 50 for v in step0]
    p = tmp_path / "tiny.bts"
    p.write_bytes(_bts_bytes([step0, step1], 2, 2, 0.5, 100.0, 0.0, 80.0, 85.0, 12.0))
    field, hdr = wind.read_bts(p)
    assert hdr["ny"] == 2 and hdr["nz"] == 2 and hdr["dt"] == 0.5 and hdr["description"] == "hand-made"
    np.testing.assert_allclose(field.t, [0.0, 0.5])
    # point (iy=1, iz=1): y = +2.5 m, z = 90 m, u = 10 + 2 + 1 = 13
    k = np.where(np.isclose(field.y, 2.5) & np.isclose(field.z, 90.0))[0][0]
    assert field.u[0, k] == pytest.approx(13.0)
    assert field.u[1, k] == pytest.approx(13.5)
    assert hdr["w"][0, k] == pytest.approx(15.0)
    kk = np.where(np.isclose(field.y, -2.5) & np.isclose(field.z, 80.0))[0][0]
    assert field.u[0, kk] == pytest.approx(1.0) and hdr["v"][0, kk] == pytest.approx(2.0)
    p.write_bytes(p.read_bytes()[:-4])
    with pytest.raises(ValueError, match="truncated"):
        wind.read_bts(p)


def test_bts_roundtrip_and_wind_file_component(tmp_path):
    rng = np.random.default_rng(0)
    nt, nz, ny = 40, 3, 3
    u = 15 + rng.normal(0, 2, (nt, nz, ny))
    v = rng.normal(0, 1, (nt, nz, ny)); w = rng.normal(0, 0.5, (nt, nz, ny))
    p = tmp_path / "box.bts"
    wind.write_bts(p, u, v, w, dt=0.25, dy=20.0, dz=20.0, z_bottom=70.0, z_hub=90.0, u_hub=15.0)
    field, hdr = wind.read_bts(p)
    quant = (u.max() - u.min()) / 65535
    np.testing.assert_allclose(field.u.reshape(nt, nz, ny), u, atol=quant)
    comp = WindFile("wind", path=str(p))
    comp.setup(0.0)
    assert comp.outputs["wind_speed"] == pytest.approx(u[0, 1, 1], abs=quant)
    comp.step(0.125, 0.125)  # halfway between samples 0 and 1 at the hub
    assert comp.outputs["wind_speed"] == pytest.approx(0.5 * (u[0, 1, 1] + u[1, 1, 1]), abs=quant)
    avg = WindFile("wind", path=str(p), output="rotor_average", rotor_diameter=40.0)
    avg.setup(0.0)
    # radius 20 m around (0, 90): the centre and its 4 neighbours
    expect = np.mean([u[0, 1, 1], u[0, 0, 1], u[0, 2, 1], u[0, 1, 0], u[0, 1, 2]])
    assert avg.outputs["wind_speed"] == pytest.approx(expect, abs=quant)


def test_csv_reader_and_component(tmp_path):
    p = tmp_path / "gust.csv"
    p.write_text("# measured\ntime,wind_speed\n0,10\n10,20\n20,20\n")
    t, v = wind.read_wind_csv(p)
    np.testing.assert_allclose(t, [0, 10, 20]); np.testing.assert_allclose(v, [10, 20, 20])
    c = WindFile("wind", path=str(p))
    c.setup(0.0)
    c.step(2.5, 0.5)
    assert c.outputs["wind_speed"] == pytest.approx(12.5)
    c.step(41.0, 1.0)
    assert c.outputs["wind_speed"] == pytest.approx(20.0)  # held after the end
    per = WindFile("wind", path=str(p), periodic=True)
    per.setup(0.0)
    per.step(25.0, 1.0)  # 25 s wraps to 5 s
    assert per.outputs["wind_speed"] == pytest.approx(15.0)
    bad = tmp_path / "bad.csv"
    bad.write_text("time,speed,dir\n0,1,2\n")
    with pytest.raises(ValueError, match="no column 'wind_speed'"):
        wind.read_wind_csv(bad)
    with pytest.raises(ValueError, match="cannot tell the wind file format"):
        WindFile("wind", path="wind.txt")
    with pytest.raises(FileNotFoundError, match="not found"):
        WindFile("wind", path=str(tmp_path / "none.csv")).setup(0.0)


def test_wind_turbulence_component():
    c = WindTurbulence("wind", mean_speed=18.0, turbulence_class="A", seed=5, duration=60.0,
                       dt=0.1)
    c.setup(0.0)
    ref = wind.generate_turbulence(18.0, "A", seed=5, duration=60.0, dt=0.1).series()
    assert c.outputs["wind_speed"] == pytest.approx(ref[0])
    c.step(1.3, 0.1)
    assert c.outputs["wind_speed"] == pytest.approx(ref[13])
    c.step(60.05, 0.05)  # 60.05 s wraps to 0.05 s: halfway between samples 0 and 1
    assert c.outputs["wind_speed"] == pytest.approx(0.5 * (ref[0] + ref[1]))
    m = c.metrics()
    assert m["ntm_sigma1_m_s"] == pytest.approx(wind.ntm_sigma(18.0, "A"))
    g = WindTurbulence("wind", grid=3, duration=20.0, dt=0.5)
    assert set(g.outputs) == {"wind_speed", "wind_speed_hub"}
    with pytest.raises(ValueError, match="unknown turbulence class"):
        WindTurbulence("wind", turbulence_class="E")


def test_entry_points_registered():
    eps = {e.name: e for e in entry_points(group="cosim.sources")}
    for name, cls in [("wind_steady", WindSteady), ("wind_ecg", WindGust),
                      ("wind_turbulence", WindTurbulence), ("wind_file", WindFile)]:
        assert name in eps, f"entry point {name} missing (pip install -e /work/main --no-deps)"
        assert eps[name].load() is cls
