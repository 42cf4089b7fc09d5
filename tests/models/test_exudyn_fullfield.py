"""The exudyn plant under a full field (issue 12): Øye's time constants, the tip-speed ratio and
``wind_speed_out`` take the rotor-effective wind of the field the plant samples (its disk
average, ``RotorWind.rotor_effective``), not the ``wind_speed`` input.  Checked against
independent figures: the disk average of a linear field is its hub-height value (analytic), and
a uniform field reproduces the hub-point run at that speed whatever the wind_speed input."""
import numpy as np
import pytest

from cosim.models.turbine.params import nrel5mw
from cosim.models.turbine.rotor_sampling import RotorWind
from cosim.models.turbine.turbulence_field import field_from_function, rotor_axes


def _grid_field(fn, stop=5.0):
    y, z = rotor_axes(65.0, 11, 90.0)
    return field_from_function(fn, np.arange(0.0, stop + 1.0, 0.05), y, z)


def test_rotor_effective_wind_of_a_linear_field_is_its_hub_value():
    """u = 12 + 0.4 t + 0.03 (z - 90) - 0.02 y: the disk is symmetric about the hub, so the
    area-weighted mean is 12 + 0.4 t exactly (bilinear sampling is exact on linear fields)."""
    p = nrel5mw()
    rw = RotorWind(_grid_field(lambda t, y, z: 12.0 + 0.4 * t + 0.03 * (z - 90.0) - 0.02 * y), p)
    for t in (0.0, 0.013, 1.37, 4.9):
        assert rw.rotor_effective(t) == pytest.approx(12.0 + 0.4 * t, abs=1e-9)
        assert rw.rotor_effective(t) == pytest.approx(
            rw.sampler.rotor_average(t, p.hub_height, p.tip_radius), abs=1e-12)


def test_uniform_field_reproduces_the_hub_point_run_whatever_the_input():
    pytest.importorskip("exudyn")
    from cosim.models.turbine.exudyn_nrel5mw import FlexibleTurbine, FlexSettings, default_params

    p = nrel5mw()
    ft = FlexibleTurbine(p, FlexSettings())
    q = {**default_params(p), "shear_exp": 0.0}
    ft.initialise(16.0, p.rated_rotor_speed, 0.25, p.rated_gen_torque, 0.4, steady=False, q=q)
    s0 = ft.get_state()

    def run(wind_input):
        ft.set_state(s0)
        rows = []
        for _ in range(8):
            ft.advance(0.05, wind_input, 0.25, p.rated_gen_torque)
            y = ft.outputs(wind_input)
            rows.append([y[k] for k in ("rotor_speed", "aero_torque", "thrust", "tip_flap_disp_1",
                                        "tip_speed_ratio", "wind_speed_out")])
        return np.array(rows)

    hub = run(16.0)
    off = run(9.0)                  # the hub-point plant at another input: it does differ
    assert np.max(np.abs(off[:, 1] / hub[:, 1] - 1)) > 1e-3
    ft.wind_field = RotorWind(_grid_field(lambda t, y, z: 16.0 + 0 * y), p)
    full = run(9.0)                 # the field's 16 m/s, the input ignored
    np.testing.assert_allclose(full, hub, rtol=1e-10, atol=1e-12)
