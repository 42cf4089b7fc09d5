"""Time-domain pluck test of the exudyn NREL 5-MW (cosim.models.turbine.flexible_pluck): the free
response of the parked, generator-locked turbine after an initial deflection gives natural
frequencies within 5 % of Jonkman et al. 2009 Table 9-1 and within 2 % of exudyn's own
eigen-analysis (flexible_modes), a different method on the same structure."""
import numpy as np
import pytest

from cosim.models.turbine.flexible_pluck import PLUCKS, peak_frequency


def test_peak_frequency_reads_a_damped_sinusoid_beside_another_mode():
    t = np.arange(0.0, 40.0, 0.01)
    y = 0.3 * np.exp(-0.02 * 2 * np.pi * 0.324 * t) * np.cos(2 * np.pi * 0.324 * t + 0.4)
    y += 0.1 * np.exp(-0.005 * 2 * np.pi * 0.7 * t) * np.sin(2 * np.pi * 0.7 * t)   # a 2nd mode
    y += 0.05                                                                           # offset
    assert peak_frequency(t, y, (0.2, 0.45)) == pytest.approx(0.324, rel=2e-3)
    assert peak_frequency(t, y, (0.55, 0.85)) == pytest.approx(0.7, rel=2e-3)


@pytest.mark.slow
def test_pluck_frequencies_against_table_9_1_and_the_eigen_analysis():
    pytest.importorskip("exudyn")
    from cosim.models.turbine.flexible_modes import parked_frequencies
    from cosim.models.turbine.flexible_pluck import pluck_frequencies

    measured = pluck_frequencies(duration=40.0)
    eigen = parked_frequencies()
    assert set(measured) == set(PLUCKS)
    for name, r in measured.items():
        assert abs(r["rel_diff"]) < 0.05, (name, r)
        near = min((float(eigen[m]) for m in PLUCKS[name].modes), key=lambda f: abs(f - r["hz"]))
        assert r["hz"] == pytest.approx(near, rel=0.02), (name, r, near)
