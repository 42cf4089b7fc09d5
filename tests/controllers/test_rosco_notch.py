"""``--rosco-notch`` of benchmarks/turbine_equal_information.py: the DISCON.IN copy it writes
gives the installed ROSCO a generator-speed notch.  Reference: the same notch discretised by
scipy.signal.bilinear (ROSCO 2.10.6 ``Filters.f90`` ``NotchFilter``: Tustin without
pre-warping); ROSCO's own filtered generator speed (``GenSpeedF`` in its .dbg file) is compared
with and without the notch, for the same measured generator speed."""
import numpy as np
import pytest
import scipy.signal as sg

from cosim.controllers.turbine.discon import RoscoController, rosco_paths

try:
    LIB, INFILE = rosco_paths()
except FileNotFoundError as exc:  # pragma: no cover - depends on the machine
    pytest.skip(f"ROSCO not available: {exc}", allow_module_level=True)

from tests.controllers.test_turbine_pi import RATED_GEN, OneDofRotor  # noqa: E402
from tests.helpers import load_benchmark  # noqa: E402

notched_infile = load_benchmark("turbine_equal_information").notched_infile

H = 0.05                       # s, the benchmark's controller step
W_NOTCH, BETA_DEN = 11.3, 0.25  # rad/s, the exudyn drive-train notch; ROSCO toolbox's width


def filtered_speed(tmp_path, name, w, infile=""):
    """ROSCO's GenSpeedF (rad/s, HSS) for 30 s of a measured generator speed of rated plus a
    1 % sinusoid at w rad/s, the other measurements held at a 15 m/s operating point."""
    out = tmp_path / name
    c = RoscoController("ctrl", output_dir=str(out), logging_level=1, outname="rosco",
                        infile=infile)
    meas = OneDofRotor(INFILE.parent / "Cp_Ct_Cq.NREL5MW.txt", RATED_GEN / 97,
                       0.18).measurements(15.0)
    t = np.arange(0.0, 30.0, H)
    c.setup(0.0)
    try:
        c.set_inputs({k: v for k, v in meas.items() if k in c.inputs})
        c.init_outputs(0.0)
        for tk in t:
            meas["gen_speed"] = RATED_GEN * (1.0 + 0.01 * np.sin(w * tk))
            c.set_inputs({k: v for k, v in meas.items() if k in c.inputs})
            c.step(tk, H)
    finally:
        c.terminate()
    lines = (out / "rosco.RO.dbg").read_text().splitlines()
    col = lines[1].split().index("GenSpeedF")
    rows = np.array([[float(x) for x in ln.split()] for ln in lines if ln.strip()[:1].isdigit()])
    return rows[:, 0], rows[:, col]


def amplitude(t, y, w, start=10.0):
    """Least-squares amplitude of the w-component of y over t >= start."""
    m = t >= start
    a = np.c_[np.sin(w * t[m]), np.cos(w * t[m]), np.ones(m.sum())]
    c = np.linalg.lstsq(a, y[m], rcond=None)[0]
    return float(np.hypot(c[0], c[1]))


@pytest.mark.parametrize("w", [W_NOTCH, 0.6 * W_NOTCH])
def test_rosco_notch_attenuates_as_the_bilinear_notch(tmp_path, w):
    infile = notched_infile(tmp_path / "DISCON_notch.IN", W_NOTCH, 0.0, BETA_DEN)
    plain = amplitude(*filtered_speed(tmp_path, "plain", w), w)
    notched = amplitude(*filtered_speed(tmp_path, "notch", w, str(infile)), w)
    b, a = sg.bilinear([1.0, 0.0, W_NOTCH ** 2], [1.0, 2.0 * BETA_DEN * W_NOTCH, W_NOTCH ** 2],
                       fs=1.0 / H)
    expected = abs(sg.freqz(b, a, worN=[w * H])[1][0])
    assert plain > 0.0
    assert notched / plain == pytest.approx(expected, abs=0.005)
