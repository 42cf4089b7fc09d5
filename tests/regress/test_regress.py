"""cosim regress: suites of scenario runs compared with stored references (issue 6).

Most cases run Python signal sources only (no FMU build); one test runs the project's own
pendulum case against its committed reference."""
from __future__ import annotations

import csv
import json
import math
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from cosim.commands import cli
from cosim.regress import SuiteError, load_suite, run_suite
from cosim.regress.compare import Tolerance, compare_metric, compare_signal, read_csv, write_csv

ROOT = Path(__file__).resolve().parents[2]

TINY = """
name = "tiny"
[simulation]
stop_time = 2.0
step = 0.01
[components.src]
source = "sine"
parameters = { amplitude = 1.0, frequency_hz = 0.5 }
[components.ramp]
source = "ramp"
parameters = { slope = 2.0 }
[metrics]
peak = { kind = "max", signal = "src.value" }
rms = { kind = "rms", signal = "src.value" }
"""

SUITE = """
[defaults]
rtol = 1e-3
atol = 1e-6

[[case]]
name = "tiny"
scenario = "tiny.toml"
reference = "references/tiny"
metrics = { peak = { rtol = 0.02 }, rms = {} }
set = { "simulation.stop_time" = 1.5 }
"""


def make_suite(tmp_path: Path, suite: str = SUITE, scenario: str = TINY) -> Path:
    (tmp_path / "tiny.toml").write_text(scenario)
    path = tmp_path / "suite.toml"
    path.write_text(suite)
    return path


def update(suite: Path, out: Path, *extra: str) -> int:
    return cli.main(["regress", str(suite), "--out", str(out), "--update", "--jobs", "1", *extra])


def regress(suite: Path, out: Path, *extra: str) -> int:
    return cli.main(["regress", str(suite), "--out", str(out), "--jobs", "1", *extra])


def shift_reference(ref_csv: Path, column: str, t0: float, t1: float, delta: float) -> None:
    rows = list(csv.reader(open(ref_csv)))
    j = rows[0].index(column)
    for r in rows[1:]:
        if t0 <= float(r[0]) <= t1:
            r[j] = repr(float(r[j]) + delta)
    with open(ref_csv, "w", newline="") as fh:
        csv.writer(fh).writerows(rows)


@pytest.fixture
def tiny(tmp_path):
    """A suite with one sine/ramp case and its reference written by --update."""
    suite = make_suite(tmp_path)
    assert update(suite, tmp_path / "first") == 0
    return suite


# ------------------------------------------------------------------------------ maths
def test_interpolates_new_result_onto_reference_grid():
    t_ref = np.linspace(0.0, 2.0, 21)  # 0.1 s grid
    t_new = np.linspace(0.0, 2.0, 401)  # 0.005 s grid
    ref = 3.0 * t_ref
    c = compare_signal("x", t_ref, ref + 0.002, t_new, 3.0 * t_new, Tolerance(rtol=0.0, atol=0.0021))
    assert c.passed and c.deviation == pytest.approx(0.002, abs=1e-12) and c.n == 21
    # the new run only on a coarse grid: a parabola interpolated linearly between 0 and 2 is
    # off by t(2 - t) at t, worst (1.0) at t = 1
    t_coarse = np.array([0.0, 2.0])
    c = compare_signal("x", t_ref, t_ref ** 2, t_coarse, t_coarse ** 2, Tolerance(rtol=0.0, atol=0.5))
    assert not c.passed and c.t_worst == pytest.approx(1.0) and c.deviation == pytest.approx(1.0)
    assert c.n_out == int(np.sum(t_ref * (2 - t_ref) > 0.5))


def test_rtol_atol_rule_per_sample():
    t = np.array([0.0, 1.0, 2.0])
    ref = np.array([0.0, 100.0, -100.0])
    tol = Tolerance(rtol=1e-2, atol=1e-3)
    assert compare_signal("x", t, ref, t, ref + np.array([9e-4, 0.99, -0.99]), tol).passed
    c = compare_signal("x", t, ref, t, ref + np.array([2e-3, 0.5, 0.5]), tol)
    assert not c.passed and c.t_worst == 0.0 and c.n_out == 1
    c = compare_signal("x", t, ref, t, np.array([0.0, np.nan, -100.0]), tol)
    assert not c.passed and c.t_worst == 1.0 and "non-finite" in c.summary()


def test_metric_rule():
    tol = Tolerance(rtol=0.02, atol=0.0)
    assert compare_metric("cost", {"cost": 1.0}, {"cost": 1.019}, tol).passed
    m = compare_metric("cost", {"cost": 1.0}, {"cost": 1.03}, tol)
    assert not m.passed and m.deviation == pytest.approx(0.03) and m.allowed == pytest.approx(0.02)
    assert compare_metric("ctrl.K", {"ctrl.K": [1.0, 2.0]}, {"ctrl": {"K": [1.0, 2.01]}}, tol).passed
    assert "missing" in compare_metric("x", {"x": 1.0}, {}, tol).summary()


def test_decimated_reference_keeps_first_and_last_rows(tmp_path):
    t = np.arange(0, 101) * 0.01
    n = write_csv(tmp_path / "r.csv", ["a"], {"time": t, "a": np.sin(t)}, every=7)
    table = read_csv(tmp_path / "r.csv")
    assert n == 16 and table.time[0] == 0.0 and table.time[-1] == pytest.approx(1.0)
    assert np.allclose(table.data["a"], np.sin(table.time), rtol=1e-9)


# ------------------------------------------------------------------------------ cases
def test_passing_case_and_reference_contents(tiny, tmp_path, capsys):
    ref = tmp_path / "references" / "tiny"
    table = read_csv(ref / "results.csv")
    assert table.columns == ["time", "src.value", "ramp.value"]  # every recorded column by default
    assert table.time[-1] == pytest.approx(1.5)  # the case's override
    stored = json.loads((ref / "metrics.json").read_text())
    assert stored["peak"] == pytest.approx(1.0, abs=1e-9)
    run = json.loads((tmp_path / "first" / "tiny" / "metrics.json").read_text())
    assert stored["rms"] == run["rms"] and stored["rms"] == pytest.approx(math.sqrt(0.5), rel=1e-4)
    assert set(stored) == {"peak", "rms", "_reference"}
    capsys.readouterr()
    assert regress(tiny, tmp_path / "out") == 0
    line = capsys.readouterr().out.splitlines()[0]
    assert line.startswith("PASS  tiny") and "worst" in line
    assert "| tiny | pass |" in (tmp_path / "out" / "report.md").read_text()


def test_shifted_reference_fails_naming_signal_and_time(tiny, tmp_path, capsys):
    ref_csv = tmp_path / "references" / "tiny" / "results.csv"
    shift_reference(ref_csv, "src.value", 0.795, 0.805, 0.01)  # one sample, 10x the tolerance
    shifted = ref_csv.read_text()
    capsys.readouterr()
    out = tmp_path / "out"
    assert regress(tiny, out) == 1
    assert ref_csv.read_text() == shifted  # only --update writes a reference
    line = capsys.readouterr().out.splitlines()[0]
    assert line.startswith("FAIL  tiny")
    assert "src.value at t = 0.8 s" in line and "1 of 151 samples out" in line
    assert "ramp.value" not in line
    report = (out / "report.md").read_text()
    assert "![tiny: src.value](diffs/tiny/src.value.png)" in report
    png = out / "diffs" / "tiny" / "src.value.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (out / "diffs" / "tiny" / "ramp.value.png").exists()  # only failing signals


def test_missing_signal_fails_and_says_so(tiny, tmp_path, capsys):
    s = SUITE.replace('set = { "simulation.stop_time" = 1.5 }',
                      'set = { "simulation.stop_time" = 1.5, "output.variables" = ["src.value"] }')
    (tmp_path / "suite.toml").write_text(s)
    capsys.readouterr()
    assert regress(tiny, tmp_path / "out") == 1
    line = capsys.readouterr().out.splitlines()[0]
    assert "ramp.value: missing from the new results" in line and "1 of 2 signals fail" in line


def test_shorter_run_fails_and_says_so(tiny, tmp_path, capsys):
    (tmp_path / "suite.toml").write_text(SUITE.replace("stop_time\" = 1.5", "stop_time\" = 1.0"))
    capsys.readouterr()
    assert regress(tiny, tmp_path / "out") == 1
    line = capsys.readouterr().out.splitlines()[0]
    assert "run ends at t = 1 s, reference at 1.5 s (shorter run)" in line
    (tmp_path / "suite.toml").write_text(SUITE.replace("stop_time\" = 1.5", "stop_time\" = 2.0"))
    assert regress(tiny, tmp_path / "out") == 1
    assert "run ends at t = 2 s, reference at 1.5 s (longer run)" in capsys.readouterr().out


def test_metric_outside_tolerance(tiny, tmp_path, capsys):
    path = tmp_path / "references" / "tiny" / "metrics.json"
    stored = json.loads(path.read_text())
    stored["peak"] = 1.03  # the run gives 1.0; rtol 0.02 of 1.03 = 0.0206 < 0.03
    path.write_text(json.dumps(stored))
    capsys.readouterr()
    assert regress(tiny, tmp_path / "out") == 1
    line = capsys.readouterr().out.splitlines()[0]
    assert "metric peak = 1, reference 1.03" in line and "1 of 2 metrics fail" in line
    assert "0 of 2 signals fail" in line


NOISY = """
name = "noisy"
[simulation]
stop_time = 2.0
step = 0.01
[components.src]
source = "table"
parameters = { file = "noisy.csv" }
"""


def _noisy_case(tmp_path, noise_fraction, rule):
    """The run replays sine + uniform noise (fraction of the sine's range 2); the reference is the
    clean sine on the same grid."""
    t = np.round(np.arange(201) * 0.01, 10)
    clean = np.sin(np.pi * t)
    rng = np.random.default_rng(7)
    noisy = clean + noise_fraction * 2.0 * rng.uniform(-1, 1, t.size)
    write_csv(tmp_path / "noisy.csv", ["value"], {"time": t, "value": noisy}, digits=17)
    write_csv(tmp_path / "references" / "noisy" / "results.csv", ["src.value"], {"time": t, "src.value": clean}, digits=17)
    (tmp_path / "noisy.toml").write_text(NOISY)
    (tmp_path / "suite.toml").write_text(f'[[case]]\nname = "noisy"\nscenario = "noisy.toml"\n{rule}\n')
    return t, clean, noisy


def test_band_rule_on_noisy_signal(tmp_path, capsys):
    _noisy_case(tmp_path, 0.05, "rtol = 1e-3")  # noise within 5 % of range: fails rtol ...
    assert regress(tmp_path / "suite.toml", tmp_path / "o1") == 1
    _noisy_case(tmp_path, 0.05, "band = 0.1")  # ... and passes the +-10 % band
    assert regress(tmp_path / "suite.toml", tmp_path / "o2") == 0

    # noise up to 15 %: the samples out of the band are those FMPy's validate_signal finds
    from fmpy.util import validate_signal

    t, clean, noisy = _noisy_case(tmp_path, 0.15, "band = 0.1\natol = 0.0")
    result = run_suite(tmp_path / "suite.toml", tmp_path / "o3", jobs=1)
    assert result.exit_code == 1
    sig = result.cases[0].signals[0]
    _, _, _, i_out = validate_signal(t, noisy, t.copy(), clean, num=t.size, dx=1, dy=0.1)
    ours = np.abs(noisy - clean) > 0.1 * 2.0
    assert np.array_equal(ours[1:-1], i_out[1:-1])  # FMPy ignores the end points
    assert sig.n_out == int(ours.sum()) > 0
    assert sig.allowed == pytest.approx(0.2)


def test_failed_run_is_a_failed_case_with_the_runs_error(tmp_path, capsys):
    t = np.arange(101) * 0.01
    v = np.where(t > 0.5, np.nan, t)
    write_csv(tmp_path / "noisy.csv", ["value"], {"time": t, "value": v})
    (tmp_path / "noisy.toml").write_text(NOISY.replace("stop_time = 2.0", "stop_time = 1.0"))
    write_csv(tmp_path / "references" / "noisy" / "results.csv", ["src.value"], {"time": t, "src.value": t})
    (tmp_path / "suite.toml").write_text('[[case]]\nname = "noisy"\nscenario = "noisy.toml"\n')
    junit = tmp_path / "j.xml"
    assert regress(tmp_path / "suite.toml", tmp_path / "out", "--junit", str(junit)) == 1
    line = capsys.readouterr().out.splitlines()[0]
    assert line.startswith("FAIL  noisy") and "run failed: component 'src' failed at t = 0.5" in line
    err = ET.parse(junit).getroot().find("testsuite/testcase/error")
    assert err is not None and "component 'src' failed" in err.get("message")


def test_junit_xml_parses(tiny, tmp_path):
    s = SUITE + '\n[[case]]\nname = "tiny_full"\nscenario = "tiny.toml"\nsignals = ["src.value"]\n'
    (tmp_path / "suite.toml").write_text(s)
    assert update(tiny, tmp_path / "u") == 0  # creates tiny_full, keeps tiny
    shift_reference(tmp_path / "references" / "tiny_full" / "results.csv", "src.value", 1.0, 1.2, 0.5)
    junit = tmp_path / "ci" / "junit.xml"
    assert regress(tiny, tmp_path / "out", "--junit", str(junit)) == 1
    root = ET.parse(junit).getroot()
    suite = root.find("testsuite")
    assert suite.get("tests") == "2" and suite.get("failures") == "1" and suite.get("errors") == "0"
    cases = {tc.get("name"): tc for tc in suite.findall("testcase")}
    assert set(cases) == {"tiny", "tiny_full"}
    assert cases["tiny"].find("failure") is None
    fail = cases["tiny_full"].find("failure")
    assert "src.value at t = 1" in fail.get("message")


def test_update_shows_changes_then_writes_and_keeps_passing_references(tiny, tmp_path, capsys):
    ref_csv = tmp_path / "references" / "tiny" / "results.csv"
    shift_reference(ref_csv, "src.value", 0.0, 2.0, 0.1)
    s = SUITE + '\n[[case]]\nname = "other"\nscenario = "tiny.toml"\nsignals = ["ramp.value"]\n'
    (tmp_path / "suite.toml").write_text(s)
    assert update(tiny, tmp_path / "u", "--case", "other") == 0  # only the named case
    assert not (tmp_path / "references" / "tiny" / "metrics.json").read_text() == ""
    other = (tmp_path / "references" / "other" / "results.csv").read_text()
    capsys.readouterr()
    assert regress(tiny, tmp_path / "out") == 1  # tiny still shifted
    capsys.readouterr()
    assert update(tiny, tmp_path / "u") == 0
    out = capsys.readouterr().out
    changes = out.index("tiny: reference changes:")
    assert "src.value at t =" in out[changes:] and out.index("wrote", changes) > changes
    assert "other: passes; reference kept" in out
    assert (tmp_path / "references" / "other" / "results.csv").read_text() == other
    assert regress(tiny, tmp_path / "out") == 0


def test_parallel_cases_in_a_process_pool(tmp_path, capsys):
    s = "".join(f'[[case]]\nname = "c{i}"\nscenario = "tiny.toml"\nset = {{ "components.src.parameters.amplitude" = {i + 1}.0 }}\n'
                for i in range(3))
    suite = make_suite(tmp_path, s)
    assert cli.main(["regress", str(suite), "--out", str(tmp_path / "u"), "--update", "--jobs", "2"]) == 0
    assert read_csv(tmp_path / "references" / "c2" / "results.csv").data["src.value"].max() == pytest.approx(3.0)
    assert cli.main(["regress", str(suite), "--out", str(tmp_path / "o"), "--jobs", "2"]) == 0
    lines = [l for l in capsys.readouterr().out.splitlines() if l.startswith("PASS")]
    assert sorted(l.split()[1] for l in lines) == ["c0", "c1", "c2"]


# ------------------------------------------------------------------------------ bad suites
@pytest.mark.parametrize("suite, needle", [
    (SUITE.replace("atol = 1e-6", "atl = 1e-6"), "unknown key 'defaults.atl' (did you mean 'atol'?)"),
    (SUITE.replace("metrics =", "metric ="), "unknown key 'case[0].metric' (did you mean 'metrics'?)"),
    (SUITE.replace("tiny.toml", "nowhere.toml"), "case 'tiny': scenario not found:"),
    (SUITE.replace("references/tiny", "references/none"), "case 'tiny': reference not found:"),
    (SUITE.replace("simulation.stop_time", "simulation.stop_tme"), "case 'tiny': unknown key 'simulation.stop_tme'"),
    (SUITE.replace("rtol = 0.02", "rtol = -1"), "must be a number >= 0"),
    (SUITE + SUITE.split("\n\n", 1)[1], "two cases are named 'tiny'"),
])
def test_bad_suite_is_exit_2_with_one_line(tiny, tmp_path, capsys, suite, needle):
    (tmp_path / "suite.toml").write_text(suite)
    capsys.readouterr()
    assert regress(tiny, tmp_path / "out") == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1 and "Traceback" not in err


def test_unknown_case_name_is_bad_input(tiny, tmp_path, capsys):
    assert regress(tiny, tmp_path / "out", "--case", "nope") == 2
    assert "no case named 'nope'; cases: tiny" in capsys.readouterr().err
    with pytest.raises(SuiteError):
        load_suite(tmp_path / "missing.toml")


def test_subprocess_exit_codes(tiny, tmp_path):
    cmd = [sys.executable, "-m", "cosim.commands.cli", "regress", str(tiny), "--out", str(tmp_path / "o"), "--jobs", "1"]
    ok = subprocess.run(cmd, capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    assert ok.stdout.startswith("PASS  tiny")
    exe = shutil.which("cosim")
    if exe:  # the installed console script
        cmd[:3] = [exe]
    shift_reference(tmp_path / "references" / "tiny" / "results.csv", "ramp.value", 1.0, 1.5, 1.0)
    bad = subprocess.run(cmd, capture_output=True, text=True)
    assert bad.returncode == 1 and "ramp.value at t = 1" in bad.stdout
    (tmp_path / "suite.toml").write_text(SUITE.replace("[defaults]", "[defaults]\nspeed = 1"))
    bad = subprocess.run(cmd, capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "unknown key 'defaults.speed'" in bad.stderr


# ------------------------------------------------------------------------------ the project suite
def test_project_suite_pendulum_matches_its_committed_reference(tmp_path, capsys):
    suite = ROOT / "scenarios" / "regression" / "suite.toml"
    result = run_suite(suite, tmp_path, only=["pendulum_lqr"], jobs=1)
    case = result.cases[0]
    assert case.passed, case.message
    names = {s.name for s in case.signals}
    assert {"plant.theta1", "plant.theta2", "ctrl.force"} <= names
    assert {m.name for m in case.metrics} >= {"regulation_cost"}
    # and the comparison is sharp enough to see a 1 % change of the force
    ref = read_csv(ROOT / "scenarios" / "regression" / "references" / "pendulum_lqr" / "results.csv")
    new = read_csv(tmp_path / "pendulum_lqr" / "results.csv")
    tol = load_suite(suite).select(["pendulum_lqr"])[0].tolerance_for("ctrl.force")
    assert not compare_signal("ctrl.force", ref.time, ref.data["ctrl.force"] * 1.01, new.time,
                              new.data["ctrl.force"], tol).passed


def test_metrics_only_case_needs_no_results_csv(tmp_path, capsys):
    s = '[[case]]\nname = "m"\nscenario = "tiny.toml"\nsignals = []\nmetrics = ["peak"]\n'
    suite = make_suite(tmp_path, s)
    assert update(suite, tmp_path / "u") == 0
    ref = tmp_path / "references" / "m"
    assert not (ref / "results.csv").exists() and "peak" in json.loads((ref / "metrics.json").read_text())
    assert regress(suite, tmp_path / "o") == 0
    stored = json.loads((ref / "metrics.json").read_text())
    stored["peak"] = 2.0
    (ref / "metrics.json").write_text(json.dumps(stored))
    capsys.readouterr()
    assert regress(suite, tmp_path / "o") == 1
    assert "metric peak = 1, reference 2" in capsys.readouterr().out


def test_unknown_plant_is_bad_input_naming_the_case(tmp_path, capsys):
    scenario = TINY.replace('[components.ramp]\nsource = "ramp"', '[components.ramp]\nplant = "pendulm"')
    suite = make_suite(tmp_path, '[[case]]\nname = "typo"\nscenario = "tiny.toml"\n', scenario)
    assert update(suite, tmp_path / "u") == 2
    err = capsys.readouterr().err
    assert "case 'typo': unknown plant 'pendulm'; known:" in err and "pendulum" in err


def test_failure_notes_a_scenario_changed_since_the_reference(tiny, tmp_path, capsys):
    scenario = tmp_path / "tiny.toml"
    scenario.write_text(scenario.read_text().replace("frequency_hz = 0.5", "frequency_hz = 0.6"))
    capsys.readouterr()
    assert regress(tiny, tmp_path / "out") == 1
    assert "note: tiny.toml changed since the reference was written" in capsys.readouterr().out
