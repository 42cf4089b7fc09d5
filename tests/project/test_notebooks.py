"""The example notebooks of docs/notebooks, executed cell by cell as a reader would run them
(nbformat reads them; the code cells run in order in one namespace, in a fresh folder), with
their figures checked against the independent references the notebooks themselves name."""
from __future__ import annotations

import contextlib
import io
import os
from pathlib import Path

import nbformat
import numpy as np
import pytest

from tests.helpers import ROOT

NOTEBOOKS = ROOT / "docs" / "notebooks"


def execute(name: str, folder: Path) -> tuple[dict, str]:
    """Run the code cells of ``name`` in ``folder``; (the namespace, what the cells printed)."""
    nb = nbformat.read(NOTEBOOKS / name, as_version=4)
    nbformat.validate(nb)
    namespace: dict = {"__name__": "__notebook__"}
    printed = io.StringIO()
    here = os.getcwd()
    os.chdir(folder)
    try:
        with contextlib.redirect_stdout(printed):
            for i, cell in enumerate(c for c in nb.cells if c.cell_type == "code"):
                exec(compile(cell.source, f"{name} cell {i + 1}", "exec"), namespace)
    finally:
        os.chdir(here)
    import matplotlib.pyplot as plt

    plt.close("all")
    return namespace, printed.getvalue()


def test_the_run_notebook(tmp_path):
    ns, printed = execute("run.ipynb", tmp_path)
    result, frame = ns["result"], ns["frame"]
    assert result.ok and "completed: True" in printed
    assert frame.index[0] == 0.0 and frame.index[-1] == pytest.approx(3.0)
    assert frame["plant.theta1"].iloc[0] == pytest.approx(0.1)
    assert result.metrics["final_state_norm"] < 0.05            # from 0.1 rad: on its way up
    assert ns["mismatch"] < 1e-3                                  # force = -K x at every row
    assert (tmp_path / ns["page"]).is_file() and len(ns["again"].to_pandas()) == len(frame) == 301
    assert ns["table"].schema.field("plant.theta1").metadata == {b"unit": b"rad"}


def test_the_sweep_notebook(tmp_path):
    ns, printed = execute("sweep.ipynb", tmp_path)
    table = ns["table"]
    assert "3 runs, 0 failed" in printed
    np.testing.assert_allclose(table.theta1_0, [0.02, 0.05, 0.1])
    # the first force is K x0: max_force / theta1_0 is the gain's theta1 entry for every run
    np.testing.assert_allclose(ns["ratio"], ns["k_theta1"], rtol=1e-4)
    assert (tmp_path / "results" / "pendulum_sweep" / "report.html").is_file()


def test_the_own_plant_notebook(tmp_path):
    pytest.importorskip("mujoco")
    ns, printed = execute("own_plant.ipynb", tmp_path)
    result = ns["result"]
    assert result.ok and ns["variables"]["push"] == ("input", "N")
    np.testing.assert_allclose(ns["K_plant"], ns["K_textbook"], rtol=1e-5)  # python-control
    assert result.metrics["max_push"] <= 20.0 + 1e-9                         # the ctrlrange
    assert result.metrics["final_state_norm"] < 0.05
