"""Results where people analyse them: Parquet read back by pyarrow, the Dymola/OpenModelica MAT
result format read by scipy.io and by DyMat (an independent reader of Modelica result files),
``RunResult.to_pandas()``, ``cosim.load`` of a run and of a sweep."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.io

import cosim
from cosim.commands.cli import main
from cosim.core.errors import InputError
from tests.helpers import ROOT, TINY_SWEEP

PENDULUM = ROOT / "scenarios" / "pendulum_lqr.toml"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("formats") / "run"
    return cosim.run(PENDULUM, out=out, plots=False,
                     set={"simulation.stop_time": 1.0, "output.format": ["csv", "parquet", "mat"]})


def test_parquet_holds_the_recorded_rows_with_units(run):
    import pyarrow.parquet as pq

    table = pq.read_table(run.paths["parquet"])
    assert table.column_names == list(run.series)
    for name, values in run.series.items():
        np.testing.assert_array_equal(table.column(name).to_numpy(), values)
    assert table.schema.field("plant.theta1").metadata == {b"unit": b"rad"}


def test_mat_is_a_modelica_result_file(run):
    DyMat = pytest.importorskip("DyMat")
    d = DyMat.DyMatFile(str(run.paths["mat"]))
    assert set(d.names()) == set(run.series) - {"time"}
    for name in d.names():
        np.testing.assert_allclose(d.data(name), run.series[name], rtol=0, atol=0)
        np.testing.assert_allclose(d.abscissa(name, valuesOnly=True), run.series["time"])
    assert d.description("plant.theta1") == "[rad]" and d.description("ctrl.force") == "[N]"
    m = scipy.io.loadmat(run.paths["mat"])               # and plain scipy.io
    assert [s.rstrip() for s in m["Aclass"]] == ["Atrajectory", "1.1", "", "binTrans"]
    assert m["data_2"].shape == (len(run.series), run.series["time"].size)


def test_to_pandas_and_load_give_the_same_frame(run):
    frame = run.to_pandas()
    assert frame.index.name == "time" and list(frame.columns) == [c for c in run.series if c != "time"]
    back = cosim.load(run.out_dir)
    assert back.ok and back.metrics["regulation_cost"] == run.metrics["regulation_cost"]
    np.testing.assert_allclose(back.to_pandas().to_numpy(), frame.to_numpy(), rtol=1e-12, atol=0)


def test_load_reads_a_sweep_back(tmp_path):
    (tmp_path / "s.toml").write_text(TINY_SWEEP)
    from cosim.sweep.parameter_sweep import run_sweep

    summary = run_sweep(tmp_path / "s.toml", tmp_path / "sw", [], workers=1)
    back = cosim.load(tmp_path / "sw")
    assert (back.n_runs, back.n_failed) == (summary.n_runs, summary.n_failed) == (2, 0)
    frame = back.to_pandas()
    assert sorted(frame["components.src.parameters.amplitude"]) == [1.0, 2.0]
    assert list(frame.columns) == list(summary.to_pandas().columns)


def test_load_of_another_folder_and_a_bad_format_are_one_line(tmp_path, capsys):
    with pytest.raises(InputError, match="not a run's or a sweep's results directory"):
        cosim.load(tmp_path)
    code = main(["run", str(PENDULUM), "--out", str(tmp_path / "o"), "--quiet",
                 "--set", 'output.format=["csv", "hdf5"]'])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert "output.format[1] = 'hdf5': choose from csv, parquet, mat" in err
