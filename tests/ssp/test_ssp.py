"""SSP import: a hand-written SSP with two C FMUs (FMI 2.0 CS lags) and a parameter set runs
through ``cosim run`` and matches the exact sampled-data solution and libcosim's own SSP loader
on the same archive; unit conversions, parameter mappings, schema and unit errors."""
from __future__ import annotations

import re
import shutil

import numpy as np
import pytest

from cosim.commands.cli import main
from cosim.run.scenario_runner import run_scenario
from tests.helpers.ssp_systems import PARAMS, STEP, STOP, reference, two_lag_ssp

N = round(STOP / STEP)


@pytest.fixture(scope="module")
def systems(tmp_path_factory):
    if shutil.which("gcc") is None:
        pytest.skip("gcc is needed to compile the C test FMUs")
    d = tmp_path_factory.mktemp("ssp")
    plain = two_lag_ssp(d, units=False)
    with_units = two_lag_ssp(d, units=True)
    return {"plain": plain, "units": with_units, "dir": d}


def _ours(path, tmp_path, overrides=()):
    result = run_scenario(path, tmp_path / "run", list(overrides), plots=False)
    assert result.ok, result.error
    s = result.series
    return np.column_stack([s["time"], s["a.y"], s["b.y"]])


def _libcosim(path):
    lc = pytest.importorskip("libcosimpy.CosimExecution")
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.WARNING)
    ex = lc.CosimExecution.from_ssp_file(str(path))  # step from the osp:FixedStepAlgorithm
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    index = {s.name.decode(): s.index for s in ex.slave_infos()}
    refs = {n: {v.name.decode(): v.reference for v in ex.slave_variables(i)} for n, i in index.items()}
    rows = []
    for k in range(N):
        assert ex.step(), "libcosim step failed"
        rows.append([(k + 1) * STEP] + [obs.last_real_values(index[c], [refs[c]["y"]])[0] for c in "ab"])
    return np.array(rows)


def test_archive_matches_exact_solution_and_libcosim(systems, tmp_path):
    folder, archive = systems["plain"]
    ours = _ours(archive, tmp_path)
    ref = reference()
    assert ours.shape == ref.shape == (N + 1, 3)
    np.testing.assert_allclose(ours, ref, rtol=1e-13, atol=1e-13)
    theirs = _libcosim(archive)
    np.testing.assert_allclose(ours[1:], theirs, rtol=1e-13, atol=1e-13)
    # the loop is really coupled: without the feedback b would relax to 0 from 0.1
    assert abs(ours[-1, 2] - PARAMS["x0_b"]) > 0.02


def test_folder_with_units_and_mapping_gives_the_same_run(systems, tmp_path):
    """deg -> rad converted from the unit definitions, tau given in ms, k mapped from 'gain_half'
    by an .ssm with a LinearTransformation: the same numbers as the explicit system."""
    folder, _ = systems["units"]
    np.testing.assert_allclose(_ours(folder, tmp_path), reference(), rtol=1e-13, atol=1e-13)


def test_overrides_and_toml_including_the_ssp(systems, tmp_path):
    _, archive = systems["plain"]
    p = {**PARAMS, "k_b": 3.0}
    ours = _ours(archive, tmp_path, ["components.b.parameters.k=3.0"])
    np.testing.assert_allclose(ours, reference(p=p), rtol=1e-13, atol=1e-13)
    toml = tmp_path / "with_ssp.toml"
    toml.write_text(f'name = "inc"\nsystem = "{archive}"\n[simulation]\nstop_time = 1.0\n'
                    "[components.b.parameters]\nk = 3.0\n[components.probe]\nsource = \"constant\"\n"
                    "parameters = { value = 1.0 }\n")
    result = run_scenario(toml, tmp_path / "inc", plots=False)
    assert result.ok, result.error
    s = result.series
    np.testing.assert_allclose(s["b.y"], reference(n=20, p=p)[:, 2], rtol=1e-13, atol=1e-13)
    assert s["time"][-1] == pytest.approx(1.0)


def _edit(systems, tmp_path, pattern, repl):
    src, _ = systems["units"]
    dst = tmp_path / "edited"
    shutil.copytree(src, dst)
    ssd = dst / "SystemStructure.ssd"
    text, n = re.subn(pattern, repl, ssd.read_text(), count=1)
    assert n == 1
    ssd.write_text(text)
    return dst


@pytest.mark.parametrize("pattern, repl, message", [
    (r'<ssc:Real unit="rad"/>', '<ssc:Real unit="m"/>', "unit 'deg' (rad) cannot be converted to 'm' (m)"),
    (r'<ssc:Real unit="rad"/>', '<ssc:Real unit="furlong"/>', "unit 'furlong' has no definition"),
    (r'kind="input"', 'kind="sideways"', "does not conform to the SSP 1.0 schema"),
    (r'endConnector="u"', 'endConnector="w"', "has no connector 'w'"),
])
def test_bad_ssp_is_one_line_and_exit_2(systems, tmp_path, capsys, pattern, repl, message):
    edited = _edit(systems, tmp_path, pattern, repl)
    assert main(["run", str(edited), "--out", str(tmp_path / "r"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err


def test_ssp_2_0_is_validated_with_the_2_0_schema(systems, tmp_path):
    edited = _edit(systems, tmp_path, r'SystemStructureDescription version="1.0"',
                   'SystemStructureDescription version="2.0"')
    np.testing.assert_allclose(_ours(edited, tmp_path), reference(), rtol=1e-13, atol=1e-13)
    from cosim.ssp.schema import schema_dir

    assert schema_dir("2.0").parent.name == "resources"  # pyssp-standard's SSP 2.0 XSDs
