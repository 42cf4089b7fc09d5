"""Cp/Ct tables identified from the flexible exudyn plant (``nrel5mw_exudyn``) and the reduced
model that uses them: the committed table is what ``cosim aero-tables nrel5mw_exudyn`` gives
(two points regenerated from the FMU), its optimum agrees with the rigid ``nrel5mw`` plant's
table (a different plant, the same aerodynamics), and ``table_differences`` finds the largest
difference of two tables where it is."""
import numpy as np
import pytest

from cosim.controllers.turbine.aero_tables import table_differences, write_table
from cosim.models.turbine.reduced import default_table_file, read_table

EXUDYN_TABLE = default_table_file("nrel5mw_exudyn")


def test_table_differences_finds_the_largest_change(tmp_path):
    pitch, tsr = np.arange(0.0, 5.0), np.arange(2.0, 9.0)
    cp = np.outer(np.linspace(0.1, 0.4, tsr.size), np.ones(pitch.size))
    ct = cp + 0.3
    a = write_table(tmp_path / "a.txt", pitch, tsr, cp, ct)
    cp2, ct2 = cp.copy(), ct.copy()
    cp2[3, 2] += 0.05           # TSR 5, pitch 2
    ct2[6, 0] -= 0.08           # TSR 8, pitch 0
    b = write_table(tmp_path / "b.txt", pitch[1:], tsr, cp2[:, 1:], ct2[:, 1:])  # fewer pitches
    d = table_differences(a, b)
    assert d["points"] == 4 * 7
    assert d["cp"]["max_diff"] == pytest.approx(0.05, abs=1e-6)
    assert (d["cp"]["pitch_deg"], d["cp"]["tsr"]) == (2.0, 5.0)
    assert d["ct"]["max_diff"] == pytest.approx(0.0, abs=1e-6)   # its change sits at pitch 0
    d0 = table_differences(a, write_table(tmp_path / "c.txt", pitch, tsr, cp2, ct2))
    assert d0["ct"]["max_diff"] == pytest.approx(-0.08, abs=1e-6)
    assert (d0["ct"]["pitch_deg"], d0["ct"]["tsr"]) == (0.0, 8.0)


def test_reduced_model_uses_the_exudyn_tables():
    from cosim import models

    m = models.reduced_model("nrel5mw_exudyn")
    assert m.params.table_file == str(EXUDYN_TABLE)
    assert any("nrel5mw_exudyn" in h or "exudyn" in h for h in m.params.table["header"])
    # same aerodynamics, flexible structure: the peak Cp and where it sits agree with the
    # rigid plant's table (Jonkman 2009 sec. 7.3 gives Cp_max 0.482 at TSR 7.55, pitch 0)
    flex, rigid = read_table(EXUDYN_TABLE), read_table(default_table_file("nrel5mw"))
    for t in (flex, rigid):
        assert 0.45 < t["cp"].max() < 0.51
    assert flex["cp"].max() == pytest.approx(rigid["cp"].max(), rel=0.02)
    rigid_model = models.reduced_model("nrel5mw")
    # at the 15 m/s and 20 m/s region-3 operating points (pitch 10.4 / 17.4 deg) the flexible
    # and the rigid rotor give the same loads within 2 %
    for pitch_deg, tsr in ((10.4, 5.32), (17.4, 4.0)):
        for key in ("cp", "ct"):
            f = getattr(m.params, key)(np.radians(pitch_deg), tsr)
            r = getattr(rigid_model.params, key)(np.radians(pitch_deg), tsr)
            assert float(f) == pytest.approx(float(r), rel=0.02), (key, pitch_deg)


def test_committed_table_is_what_the_exudyn_plant_gives(tmp_path):
    pytest.importorskip("exudyn")
    from cosim.controllers.turbine.aero_tables import generate_tables

    ref = read_table(EXUDYN_TABLE)
    out = generate_tables("nrel5mw_exudyn", tmp_path / "t.txt", [0.0, 10.0], [7.0, 7.5], 10.0,
                          settle_time=2.0, average_time=3.0,
                          start_values={"shear_exp": 0.0, "tower_shadow": 0.0,
                                        "settle_time": 3.0})
    new = read_table(out)
    for i, tsr in enumerate((7.0, 7.5)):
        for j, pitch in enumerate((0.0, 10.0)):
            ii = list(ref["tsr"]).index(tsr)
            k = list(ref["pitch_deg"]).index(pitch)
            assert new["cp"][i, j] == pytest.approx(ref["cp"][ii, k], abs=2e-3)
            assert new["ct"][i, j] == pytest.approx(ref["ct"][ii, k], abs=2e-3)
