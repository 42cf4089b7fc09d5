"""Per-run plots in a sweep: off by default (the workers return no PNG, the run's figures are
the same), on with ``[sweep] run_plots = true``; a non-boolean is one ScenarioError line."""
from __future__ import annotations

import json

import pytest

from cosim.scenario.scenario_file import ScenarioError
from cosim.sweep.parameter_sweep import plan_sweep
from cosim.sweep.shipping import run_job
from tests.helpers import TINY_SWEEP


def _worker_files(tmp_path, text: str) -> list[dict]:
    path = tmp_path / "tiny.toml"
    path.write_text(text)
    plan = plan_sweep(path)
    return [run_job(job, *[plan.blobs[d] for d in job.files], digests=tuple(job.files))
            for job in plan.jobs]


def test_sweep_runs_return_no_plots_unless_run_plots(tmp_path):
    off = _worker_files(tmp_path, TINY_SWEEP)
    on = _worker_files(tmp_path, TINY_SWEEP.replace("[sweep]\n", "[sweep]\nrun_plots = true\n"))
    assert len(off) == len(on) == 2
    for a, b in zip(off, on):
        assert a["error"] is None and b["error"] is None
        assert not [f for f in a["files"] if f.startswith("plots/")]
        assert [f for f in b["files"] if f.startswith("plots/") and f.endswith(".png")]
        assert a["files"]["results.csv"] == b["files"]["results.csv"]      # same run otherwise
        ma, mb = (json.loads(r["files"]["metrics.json"]) for r in (a, b))
        assert ma["end_time"] == mb["end_time"] and ma["steps"] == mb["steps"]


def test_sweep_run_plots_must_be_a_boolean(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(TINY_SWEEP.replace("[sweep]\n", '[sweep]\nrun_plots = "yes"\n'))
    with pytest.raises(ScenarioError, match="run_plots must be true or false"):
        plan_sweep(path)
