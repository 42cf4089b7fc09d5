"""The exudyn NREL 5-MW against all 13 rows of Jonkman et al. 2009 (NREL/TP-500-38060) Table 9-1
(FAST column, models/turbine/data/nrel5mw_table9_1.txt), modes classified by shape; the shape
classifier against analytic blade patterns; the geared generator's inertia against a tree whose
generator needs no gearing."""
import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("exudyn")

from cosim.models.turbine.exudyn_nrel5mw import FlexSettings  # noqa: E402
from cosim.models.turbine.flexible_modes import (  # noqa: E402
    CONVERGED_SEGMENTS,
    TABLE_SEGMENTS,
    parked_modes,
    table_9_1,
    table_rows,
)
from cosim.models.turbine.mode_shapes import node_count, symmetry  # noqa: E402
from cosim.models.turbine.params import nrel5mw  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def test_table_has_the_13_rows_of_the_report():
    rows = table_rows()
    assert len(rows) == 13
    assert rows[8]["mode"] == "2nd Blade Asymmetric Flapwise Yaw"
    assert rows[12] == {"key": "tower_ss_2", "mode": "2nd Tower Side-to-Side",
                        "fast_hz": 2.9361, "adams_hz": 2.9408}


@pytest.fixture(scope="module")
def table():
    return table_9_1(*TABLE_SEGMENTS, torsion=True)


@pytest.fixture(scope="module")
def plant_table():
    """The plant as it runs by default: its mesh, blade torsion off."""
    return table_9_1(*TABLE_SEGMENTS, torsion=False)


def test_table_is_computed_on_the_plant_mesh():
    s = FlexSettings()
    assert TABLE_SEGMENTS == (s.n_blade, s.n_tower)


@pytest.mark.parametrize("torsion", [False, True], ids=["torsion_off", "torsion_on"])
def test_every_row_within_5_percent_of_table_9_1(table, plant_table, torsion):
    """At the plant's own mesh, blade torsion off (the plant's default) and on."""
    rows = [r for r in (table if torsion else plant_table) if r["key"] != "torsion_1"]
    assert len(rows) == 13
    for r in rows:
        assert r["computed_hz"] == pytest.approx(r["reference_hz"], rel=0.05), r
        assert r["shape"].startswith({"tower": "tower", "drive": "drivetrain", "flap": "blade flap",
                                      "edge": "blade edge"}[r["key"].split("_")[0][:5]]), r


def test_rows_matched_by_shape_not_by_order(table):
    by = {r["key"]: r for r in table}
    # the 2nd asymmetric flap pitch mode couples with the tower's tilt and sits below the yaw one
    # (as in the report's ADAMS column), the 1st edgewise pitch above the yaw one
    assert by["flap_asym_pitch_2"]["computed_hz"] < by["flap_asym_yaw_2"]["computed_hz"]
    assert "asymmetric pitch" in by["flap_asym_pitch_2"]["shape"]
    assert "collective" in by["flap_coll_2"]["shape"]
    assert "order 2" in by["tower_ss_2"]["shape"] and "order 2" in by["tower_fa_2"]["shape"]


def test_first_torsion_row_against_the_clamped_blade(table):
    t = table[-1]
    assert t["key"] == "torsion_1" and t["shape"].startswith("blade torsion")
    assert t["computed_hz"] == pytest.approx(t["reference_hz"], rel=0.02)


def test_plant_discretisation_within_1_5_percent_of_the_converged_table(plant_table):
    fine = {r["key"]: r["computed_hz"] for r in table_9_1(*CONVERGED_SEGMENTS, torsion=False)}
    for r in plant_table:
        assert r["computed_hz"] == pytest.approx(fine[r["key"]], rel=0.015), r["key"]


def test_symmetry_of_analytic_blade_patterns():
    shape = np.array([1.0, 2.0, 3.0])
    psi = 2 * np.pi * np.arange(3) / 3
    assert symmetry(np.outer(np.ones(3), shape))[0] == "collective"
    assert symmetry(np.outer(np.cos(psi + 0.1), shape))[0] == "asymmetric_pitch"
    assert symmetry(np.outer(np.sin(psi + 0.1), shape))[0] == "asymmetric_yaw"
    assert node_count(np.array([1.0, 0.5, 0.01, -0.3])) == 1
    assert node_count(np.array([1.0, 0.5, -0.01, 0.3])) == 0       # below 5 %: ignored


def test_locked_geared_generator_equals_an_ungeared_one():
    """Generator locked: the geared generator (N = 97, J_g on the HSS) is a rigid part of the
    nacelle with inertia J_g, the same as an ungeared one (N = 1) with J_g; the frequencies of
    the two trees must agree (without the mass correction the first adds N^2 J_g = 5.0e6 kg m^2
    of nacelle roll inertia and its 2nd tower side-side mode falls by about 5 %)."""
    p = nrel5mw()
    f_geared, _, _ = parked_modes(p)
    f_plain, _, _ = parked_modes(dataclasses.replace(p, gear_ratio=1.0))
    assert f_geared[:20] == pytest.approx(f_plain[:20], rel=1e-9)


def test_benchmark_prints_one_json_list_of_the_plant(table):
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "exudyn_table9_1.py"),
                          "--json"], capture_output=True, text=True, check=True).stdout
    rows = json.loads(out.strip().splitlines()[-1])
    assert [r["mode"] for r in rows[:13]] == [r["mode"] for r in table_rows()]
    assert all({"mode", "reference_hz", "computed_hz", "shape"} <= set(r) for r in rows)
    assert [r["computed_hz"] for r in rows] == [r["computed_hz"] for r in table]   # plant mesh
