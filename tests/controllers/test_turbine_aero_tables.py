"""cosim.controllers.turbine.aero_tables: a table generated from the bundled plant FMU equals the plant's own steady
BEM; bad inputs give clear errors and exit code 2; the CLI writes a file the reduced model reads."""
import argparse

import numpy as np
import pytest

from cosim.controllers.turbine.aero_tables import AeroTableError, add_cli, generate_tables, run_cli
from cosim.fmus.turbine import build
from cosim.models.turbine.bem import SteadyRotor
from cosim.models.turbine.params import DEG, nrel5mw
from cosim.models.turbine.reduced import read_table, reduced_model

UNIFORM = {"shear_exp": 0.0, "tower_shadow": 0.0}


@pytest.fixture(scope="module")
def fmu_path():
    return build("nrel5mw")


def test_generated_table_matches_steady_bem(fmu_path, tmp_path):
    pitch, tsr = [0.0, 4.0, 12.0], [5.0, 7.5, 10.0]
    out = generate_tables(fmu_path, tmp_path / "t.txt", pitch, tsr, 9.0, settle_time=3.0,
                          average_time=2.0, start_values=UNIFORM)
    t = read_table(out)
    assert t["pitch_deg"] == pytest.approx(pitch) and t["tsr"] == pytest.approx(tsr)
    assert any("wind speed 9.0 m/s" in h for h in t["header"])
    rotor = SteadyRotor(nrel5mw())
    for i, lam in enumerate(tsr):
        for j, th in enumerate(pitch):
            r = rotor(9.0, lam * 9.0 / 63.0, th * DEG)
            assert t["cp"][i, j] == pytest.approx(r["cp"], abs=2e-4)
            assert t["ct"][i, j] == pytest.approx(r["ct"], abs=2e-4)
            assert t["cq"][i, j] == pytest.approx(r["cp"] / lam, abs=1e-4)
    # peak near Jonkman's 0.482 at TSR 7.5, pitch 0
    assert t["cp"][1, 0] == pytest.approx(0.482, abs=0.01)
    assert t["cp"][1, 0] > max(t["cp"][0, 0], t["cp"][2, 0])
    m = reduced_model("nrel5mw", out)
    assert float(m.params.cp(0.0, 7.5)) == pytest.approx(t["cp"][1, 0], abs=1e-9)


def test_shear_and_shadow_change_the_average(fmu_path, tmp_path):
    """With shear and tower shadow the azimuth-averaged loads differ from uniform inflow."""
    a = read_table(generate_tables(fmu_path, tmp_path / "a.txt", [0, 2], [7, 8], 10.0,
                                   settle_time=2.0, average_time=3.0, start_values=UNIFORM))
    b = read_table(generate_tables(fmu_path, tmp_path / "b.txt", [0, 2], [7, 8], 10.0,
                                   settle_time=2.0, average_time=3.0,
                                   start_values={"shear_exp": 0.3, "tower_shadow": 1.0}))
    assert np.max(np.abs(a["cp"] - b["cp"])) > 1e-3


def test_errors(fmu_path, tmp_path):
    with pytest.raises(AeroTableError, match="strictly increasing"):
        generate_tables(fmu_path, tmp_path / "x.txt", [0, 0], [5, 6], 10.0)
    with pytest.raises(AeroTableError, match="no variable 'RtAeroMxh'"):
        generate_tables(fmu_path, tmp_path / "x.txt", [0, 1], [5, 6], 10.0,
                        variable_map={"aero_torque": "RtAeroMxh"})
    with pytest.raises(AeroTableError, match="neither an FMU file nor a bundled plant"):
        generate_tables("no_such_plant", tmp_path / "x.txt", [0, 1], [5, 6], 10.0)
    with pytest.raises(AeroTableError, match="FMU file not found"):
        generate_tables(tmp_path / "missing.fmu", tmp_path / "x.txt", [0, 1], [5, 6], 10.0)


def _parser():
    ap = argparse.ArgumentParser(prog="cosim")
    add_cli(ap.add_subparsers(dest="command"))
    return ap


def test_cli(tmp_path, capsys):
    out = tmp_path / "cli.txt"
    args = _parser().parse_args(["aero-tables", "nrel5mw", "--out", str(out), "--pitch=-1:1:1",
                                 "--tsr", "6,8", "--wind", "8", "--settle", "1", "--average", "1",
                                 "--set", "shear_exp=0", "--set", "tower_shadow=0"])
    assert run_cli(args) == 0
    assert str(out) in capsys.readouterr().out
    t = read_table(out)
    assert t["cp"].shape == (2, 3) and t["pitch_deg"] == pytest.approx([-1, 0, 1])
    bad = _parser().parse_args(["aero-tables", "nrel5mw", "--out", str(out), "--tsr", "6:x:1"])
    assert run_cli(bad) == 2
    assert "bad grid" in capsys.readouterr().err
