"""Sweeps on a Dask cluster that shares no disk with the client (issue 15).

A real ``dask scheduler`` and ``dask worker`` run as separate processes; the worker's working
directory, file cache and FMU cache are its own, and the client's scenario folder (scenario and
FMU) is deleted after the sweep is planned and before any run starts.  The runs must still
compute the same figures as a local ``cosim run``, and the client must hold every run directory.
"""
from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from cosim.commands.cli import main
from cosim.run.scenario_runner import run_scenario
from cosim.sweep.parameter_sweep import plan_sweep, run_plan
from tests.helpers import ROOT
from tests.helpers.dask_processes import scheduler_address, stop

BASE = (ROOT / "scenarios" / "pendulum_lqr.toml").read_text()


def scenario_text() -> str:
    text = BASE.replace("stop_time = 5.0", "stop_time = 0.5").replace('plant = "pendulum"', 'fmu = "fmus/Plant.fmu"')
    return text + ('\n[sweep]\nrun_plots = true\nth = [0.05, 0.1]\nsource = ['
                   '{ label = "file", set = { "components.plant" = { fmu = "fmus/Plant.fmu", parameters = { theta1_0 = "${th}" } } } }, '
                   '{ label = "bundled", set = { "components.plant" = { plant = "pendulum", parameters = { theta1_0 = "${th}" } } } }]\n')


@pytest.fixture
def client_dir(tmp_path):
    from cosim.core import registry

    d = tmp_path / "client"
    (d / "fmus").mkdir(parents=True)
    shutil.copy(registry.lookup("plant", "pendulum")(), d / "fmus" / "Plant.fmu")
    (d / "sweep.toml").write_text(scenario_text())
    return d


@pytest.fixture
def cluster(tmp_path):
    """A scheduler and one worker in their own processes, working directories and caches."""
    dask = str(Path(sys.executable).parent / "dask")
    home = tmp_path / "worker_home"
    home.mkdir()
    env = {**os.environ, "COSIM_WORKER_CACHE": str(tmp_path / "worker_cache"),
           "COSIM_FMU_CACHE": str(tmp_path / "worker_fmu_cache"), "MPLBACKEND": "Agg"}
    sf = tmp_path / "scheduler.json"
    procs = [subprocess.Popen([dask, "scheduler", "--scheduler-file", str(sf), "--port", "0",
                               "--dashboard-address", ":0", "--no-show"], cwd=home, env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True)]
    try:
        address = scheduler_address(sf)
        procs.append(subprocess.Popen([dask, "worker", "--scheduler-file", str(sf), "--nworkers", "1",
                                       "--nthreads", "1", "--no-dashboard", "--local-directory", str(home)],
                                      cwd=home, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True))
        from dask.distributed import Client

        with Client(address, timeout="60s") as c:
            c.wait_for_workers(1, timeout=120)
        yield address, tmp_path / "worker_cache"
    finally:
        stop(procs)


def test_sweep_runs_on_a_worker_that_cannot_see_the_client_files(client_dir, cluster, tmp_path):
    address, worker_cache = cluster
    # the independent figure: a local cosim run of the same scenario at theta1_0 = 0.1
    local = run_scenario(client_dir / "sweep.toml", tmp_path / "local",
                         {"components.plant.parameters.theta1_0": 0.1}, plots=False)
    plan = plan_sweep(client_dir / "sweep.toml")
    shutil.rmtree(client_dir)  # the worker can only use what the client sends
    out = tmp_path / "sweep_out"
    summary = run_plan(plan, out, scheduler=address)
    assert summary.n_failed == 0, [r["error"] for r in summary.rows]
    rows = list(csv.DictReader(open(out / "sweep.csv")))
    assert len(rows) == 4
    for r in rows:
        run_dir = out / r["run_dir"]
        assert (run_dir / "results.csv").stat().st_size > 0 and (run_dir / "scenario.toml").is_file()
        assert json.loads((run_dir / "metrics.json").read_text())["completed"]
        assert list((run_dir / "plots").glob("*.png"))
    at_01 = [r for r in rows if float(r["th"]) == 0.1]
    assert sorted(r["source"] for r in at_01) == ["bundled", "file"]
    for r in at_01:  # the shipped FMU and the worker-built bundled plant give the local figure
        assert float(r["regulation_cost"]) == pytest.approx(local.metrics["regulation_cost"], rel=1e-9)
    # the FMU went into the worker's content-addressed cache, once
    cached = list(worker_cache.glob("*/Plant.fmu"))
    assert len(cached) == 1 and len(cached[0].parent.name) == 64
    # each run directory describes the run as the client wrote it (its FMU path on the client)
    by_source = {r["source"]: (out / r["run_dir"] / "scenario.toml").read_text() for r in at_01}
    assert str(client_dir / "fmus" / "Plant.fmu") in by_source["file"] and "cosim-worker-cache" not in by_source["file"]
    assert 'plant = "pendulum"' in by_source["bundled"]


def test_sweep_axis_naming_a_parameter_the_fmu_lacks_is_exit_2_up_front(client_dir, tmp_path, capsys):
    text = scenario_text().replace("{ theta1_0 = ", "{ theta_0 = ")
    (client_dir / "sweep.toml").write_text(text)
    capsys.readouterr()
    assert main(["sweep", str(client_dir / "sweep.toml"), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "components.plant.parameters.theta_0: the FMU of 'plant' (Plant.fmu) has no variable 'theta_0'" in err
    assert "(did you mean 'theta" in err and err.count("\n") == 1 and not (tmp_path / "o").exists()
