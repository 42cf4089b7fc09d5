"""The CTO planning/tracking/adaptation procedure end to end on the plant FMU (coarse grid), and
the full experiment (slow)."""
import csv
import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

from cosim.controllers.rotorcraft import procedure as cto_procedure
from cosim.models.rotorcraft import plant as rp
from cosim.models.rotorcraft.longitudinal import RotorcraftParams

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "helicopter_cto.toml"

COARSE = {
    "simulation": {"stop_time": 11.0, "step": 0.05},
    "procedure": {"name": "cto", "settings": {
        "max_iterations": 2, "tolerance_m": 0.0, "mass": 8600.0, "hover_height": 15.0,
        "defect_hidden": 6, "train_iterations": 60,
        "planner": {"horizon": 10.0, "intervals": 16},
        "tracking": {"control_every": 4, "horizon_steps": 5},
    }},
}


@pytest.fixture(scope="module")
def coarse_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("cto")
    metrics = cto_procedure.run(COARSE, SCENARIO.parent, out, seed=0)
    return out, metrics


def _read(out):
    with open(out / "results.csv") as fh:
        rows = list(csv.DictReader(fh))
    return rows


def test_files_and_metrics(coarse_run):
    out, m = coarse_run
    assert (out / "cto_trajectory.png").stat().st_size > 1000
    assert (out / "cto_airspeed.png").stat().st_size > 1000
    assert json.loads((out / "cto_metrics.json").read_text())["iterations"] == 2
    for key in ("iterations", "converged", "altitude_loss_m", "tracking_rms_error_m",
                "min_height_m", "final_speed_m_s", "final_climb_rate_m_s",
                "planning_solve_time_s"):
        assert key in m
    assert m["iterations"] == 2 and len(m["altitude_loss_m"]) == 2
    assert m["converged"] is False             # tolerance 0 cannot be met: the limit stops it
    assert all(s == "Solve_Succeeded" for s in m["planning_status"])
    # the first fit learned something: the plant/model defect error fell
    assert m["fits"][0]["loss_after"] < 0.7 * m["fits"][0]["loss_before"]


def test_results_csv_is_consistent_with_the_plant_and_metrics(coarse_run):
    out, m = coarse_run
    rows = _read(out)
    plans = {i: [r for r in rows if r["source"] == "plan" and int(r["iteration"]) == i]
             for i in (1, 2)}
    plant = [r for r in rows if r["source"] == "plant"]
    assert plans[1] and plans[2] and plant and {int(r["iteration"]) for r in plant} == {2}
    # every plan and the plant start from the plant's own trimmed hover
    pp = rp.PlantParams(base=RotorcraftParams(mass=8600.0))
    xp, u, info = rp.hover_trim(15.0, pp)
    for r in (plans[1][0], plans[2][0], plant[0]):
        assert float(r["h"]) == pytest.approx(15.0)
        assert float(r["collective"]) == pytest.approx(u[0], rel=1e-6)
        assert float(r["P_e"]) == pytest.approx(info["P_req"], rel=1e-6)
    # tracking RMS recomputed from the file (plant vs final plan, linear interpolation)
    t = np.array([float(r["time"]) for r in plant])
    P = np.array([[float(r["x"]), float(r["h"])] for r in plant])
    tp = np.array([float(r["time"]) for r in plans[2]])
    Xp = np.array([[float(r["x"]), float(r["h"])] for r in plans[2]])
    ref = np.column_stack([np.interp(t, tp, Xp[:, 0]), np.interp(t, tp, Xp[:, 1])])
    rms = np.sqrt(np.mean(np.sum((P - ref) ** 2, axis=1)))
    assert rms == pytest.approx(m["tracking_rms_error_m"], rel=1e-3)
    assert m["min_height_m"] == pytest.approx(P[:, 1].min(), abs=1e-6)
    assert rms < 3.0                            # the NMPC does follow the plan
    assert m["final_speed_m_s"] == pytest.approx(float(plant[-1]["vx"]), rel=1e-6)


def test_same_plans_with_one_and_two_omp_threads(coarse_run, tmp_path):
    """The coarse procedure again in a process started with OMP_NUM_THREADS=2 (the fixture's
    process: whatever the test run has): the same iteration count and every plan within 1e-6
    relative (the procedure runs every OpenBLAS at ``blas_threads`` = 1)."""
    import os
    import subprocess
    import sys

    from cosim.core.toml_writer import dumps

    out, m = coarse_run
    toml = tmp_path / "coarse.toml"
    toml.write_text(dumps({"name": "cto_coarse", **COARSE}))
    env = {**os.environ, "OMP_NUM_THREADS": "2", "OPENBLAS_NUM_THREADS": "2"}
    cosim = str(Path(sys.executable).parent / "cosim")
    subprocess.run([cosim, "run", str(toml), "--quiet", "--no-plots",
                    "--out", str(tmp_path / "run")], check=True, env=env, cwd=tmp_path)
    m2 = json.loads((tmp_path / "run" / "cto_metrics.json").read_text())
    assert m2["iterations"] == m["iterations"]
    a = [r for r in _read(out) if r["source"] == "plan"]
    b = [r for r in _read(tmp_path / "run") if r["source"] == "plan"]
    assert len(a) == len(b)
    keys = [k for k in a[0] if k not in ("source", "iteration")]
    A = np.array([[float(r[k]) for k in keys] for r in a])
    B = np.array([[float(r[k]) for k in keys] for r in b])
    assert np.allclose(B, A, rtol=1e-6, atol=1e-9 * np.max(np.abs(A)))


def test_unknown_setting_is_an_input_error_with_a_hint(tmp_path):
    from cosim.core.errors import InputError
    from cosim.scenario.scenario_file import ScenarioError

    bad = {"simulation": {"stop_time": 11.0, "step": 0.05},
           "procedure": {"name": "cto", "settings": {"planner": {"horizont": 3}}}}
    with pytest.raises(InputError, match=r"'procedure.settings.planner.horizont' \(did you mean 'horizon'"):
        cto_procedure.run(bad, tmp_path, tmp_path, seed=0)
    bad["procedure"]["settings"] = {"max_iteration": 3}
    with pytest.raises(InputError, match=r"'procedure.settings.max_iteration' \(did you mean 'max_iterations'"):
        cto_procedure.run({**bad, "simulation": {"stop_time": 11.0, "step": 0.05}}, tmp_path,
                          tmp_path, seed=0)
    bad = {"simulation": {"stop_time": 5.0, "step": 0.05},
           "procedure": {"name": "cto", "settings": {}}}
    with pytest.raises(ScenarioError, match="stop_time"):
        cto_procedure.run(bad, tmp_path, tmp_path, seed=0)


@pytest.mark.slow
def test_full_experiment_meets_the_floors(tmp_path):
    """scenarios/helicopter_cto.toml: converges within 8 iterations, final tracking RMS <= 1 m,
    the plant meets the terminal conditions and the clearance."""
    sc = tomllib.loads(SCENARIO.read_text())
    m = cto_procedure.run(sc, SCENARIO.parent, tmp_path, seed=0)
    assert m["converged"] and m["iterations"] <= 8
    assert m["tracking_rms_error_m"] <= 1.0
    assert all(m["plant_terminal_conditions"].values()), m["plant_terminal_conditions"]
    assert m["plant_clearance_met"]
