"""The ``cosim`` command: the pendulum closed loop end to end, bad input (exit 2, one line),
failing simulations (exit 1, rows kept), ``inspect`` and ``sweep``."""
from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from cosim.commands.cli import main
from tests.helpers import ROOT, run_cli

PENDULUM = ROOT / "scenarios" / "pendulum_lqr.toml"


def write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


SINE = """
[simulation]
stop_time = 1.0
step = 0.1
[components.src]
source = "sine"
parameters = { amplitude = 2.0, frequency_hz = 0.5 }
"""


def test_pendulum_lqr_scenario_stabilises_and_matches_riccati_cost(tmp_path):
    out = tmp_path / "out"
    r = run_cli("run", str(PENDULUM), "--out", str(out), "--quiet")
    assert r.returncode == 0, r.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["completed"] and m["final_state_norm"] < 5e-3
    # independent reference: the continuous LQR cost x0' S x0 of the linearised pendulum
    # (REFERENCES.md section 4 matrices), same Q and R as the scenario
    A = np.zeros((6, 6))
    A[:3, 3:] = np.eye(3)
    A[3:, :3] = [[0, -7.35, 0.7875], [0, 73.5, -33.075], [0, -58.8, 51.1]]
    B = np.array([0, 0, 0, 0.6071, -1.5, 0.2857]).reshape(6, 1)
    Q, R = np.diag([10.0, 100.0, 100.0, 1.0, 1.0, 1.0]), np.diag([0.1])
    S = scipy.linalg.solve_continuous_are(A, B, Q, R)
    x0 = np.array([0, 0.1, 0, 0, 0, 0])
    # at 0.1 rad the non-linear terms add a few per cent to the linear optimum
    assert x0 @ S @ x0 < m["regulation_cost"] < 1.12 * (x0 @ S @ x0)
    rows = list(csv.reader(open(out / "results.csv")))
    assert rows[0][:3] == ["time", "plant.x", "plant.theta1"]
    assert len(rows) == 502 and float(rows[-1][0]) == pytest.approx(5.0)
    assert float(rows[1][2]) == pytest.approx(0.1)
    assert (out / "scenario.toml").is_file() and list((out / "plots").glob("*.png"))
    assert m["real_time_factor"] > 0
    assert "component_wall_time_s" not in m  # only when asked: simulation.component_timing


def test_component_timing_when_asked_covers_the_steps(tmp_path):
    """simulation.component_timing = true: metrics.json has each component's wall time, and
    each positive, their sum below the run's wall time."""
    out = tmp_path / "out"
    r = run_cli("run", str(PENDULUM), "--out", str(out), "--quiet",
                "--set", "simulation.component_timing=true")
    assert r.returncode == 0, r.stderr
    m = json.loads((out / "metrics.json").read_text())
    times = m["component_wall_time_s"]
    assert set(times) == {"plant", "ctrl"} and all(v > 0 for v in times.values())
    assert sum(times.values()) < m["wall_time_s"]


def test_pendulum_small_perturbation_cost_equals_sampled_linear_loop(tmp_path):
    """In the linear range the recorded cost equals the exact cost of the sampled-data loop
    (zero-order hold, 10 ms) computed with matrix exponentials from REFERENCES.md matrices."""
    out = tmp_path / "small"
    code = main(["run", str(PENDULUM), "--out", str(out), "--quiet", "--no-plots",
                 "--set", "components.plant.parameters.theta1_0=0.001"])
    assert code == 0
    m = json.loads((out / "metrics.json").read_text())
    A = np.zeros((6, 6))
    A[:3, 3:] = np.eye(3)
    A[3:, :3] = [[0, -7.35, 0.7875], [0, 73.5, -33.075], [0, -58.8, 51.1]]
    B = np.array([0, 0, 0, 0.6071, -1.5, 0.2857]).reshape(6, 1)
    Q, R = np.diag([10.0, 100.0, 100.0, 1.0, 1.0, 1.0]), np.diag([0.1])
    K = np.array(m["ctrl"]["K"]).reshape(1, 6)
    h, sub = 0.01, 20
    M = np.zeros((7, 7))
    M[:6, :6], M[:6, 6:] = A, B
    E = scipy.linalg.expm(M * h / sub)
    x, J = np.array([0, 0.001, 0, 0, 0, 0]), 0.0
    for _ in range(500):
        u = -K @ x
        for _ in range(sub):  # fine quadrature inside each held interval
            J += (x @ Q @ x + u @ R @ u) * h / sub
            x = (E @ np.concatenate([x, u]))[:6]
    assert m["regulation_cost"] == pytest.approx(J, rel=0.01)


def test_set_override_changes_stop_time(tmp_path):
    p = write(tmp_path, SINE)
    assert main(["run", str(p), "--out", str(tmp_path / "o"), "--set", "simulation.stop_time=0.5", "--quiet"]) == 0
    rows = list(csv.reader(open(tmp_path / "o" / "results.csv")))
    assert float(rows[-1][0]) == pytest.approx(0.5)
    assert rows[0] == ["time", "src.value"]
    # a source's value at each communication point, the stop time included
    expected = 2 * np.sin(np.pi * np.arange(6) * 0.1)
    np.testing.assert_allclose([float(r[1]) for r in rows[1:]], expected, atol=1e-12)


BAD_CASES = {
    "unknown top-level key": ("foo = 1\n" + SINE, "unknown key 'foo'"),
    "unknown component key": (SINE + "\nfoo = 1\n", "unknown key 'components.src.foo'"),
    "unknown simulation key": (SINE.replace("step = 0.1", "step = 0.1\nstepp = 2"), "unknown key 'simulation.stepp' (did you mean 'step'?)"),
    "missing stop_time": (SINE.replace("stop_time = 1.0", ""), "simulation.stop_time is required"),
    "wrong type": (SINE.replace("step = 0.1", 'step = "fast"'), "'simulation.step' must be a number"),
    "negative step": (SINE.replace("step = 0.1", "step = -0.1"), "simulation.step must be a positive"),
    "bad algorithm": (SINE.replace("step = 0.1", 'step = 0.1\nalgorithm = "newton"'), "simulation.algorithm must be"),
    "component step not multiple": (SINE.replace('source = "sine"', 'source = "sine"\nstep = 0.15'), "integer multiple"),
    "unknown source": (SINE.replace('"sine"', '"sinus"'), "unknown source 'sinus'"),
    "unknown source parameter": (SINE.replace("amplitude", "amplitdue"), "unknown key 'components.src.parameters.amplitdue' (did you mean 'amplitude'?)"),
    "missing fmu": (SINE + '\n[components.p]\nfmu = "nowhere.fmu"\n', "FMU file not found"),
    "connection to missing variable": (SINE + '\nconnections = ["src.valu -> src.x"]\n'.replace("\nconnections", "\nconnections"), None),
    "bad connection syntax": ('connections = ["src.value => x"]\n' + SINE, "expected 'a.out -> b.in'"),
    "metric of unrecorded signal": (SINE + '\n[metrics]\npeak = { kind = "max", signal = "src.nothing" }\n', "'src.nothing' is not recorded"),
    "unknown metric kind": (SINE + '\n[metrics]\npeak = { kind = "maxx", signal = "src.value" }\n', "unknown kind 'maxx'"),
    "invalid toml": ("[simulation\n", "invalid TOML"),
    "stop time not a whole number of steps": (SINE.replace("stop_time = 1.0", "stop_time = 1.05"), "not a whole number of steps"),
    "infinite stop time": (SINE.replace("stop_time = 1.0", "stop_time = inf"), "must be finite"),
    "metric without signal": (SINE + '\n[metrics]\npeak = { kind = "max" }\n', "'signal' (a 'component.variable' string) is required"),
    "metric weights of wrong length": (SINE + '\n[metrics]\nregulation_cost = { states = ["src.value"], q = [1.0, 2.0] }\n', "metrics.regulation_cost.q must be a list of 1 numbers"),
    "plot variable not recorded": (SINE + '\n[output]\nplot_variables = ["src.nothing"]\n', "output.plot_variables: 'src.nothing' is not recorded"),
    "event on unknown component": (SINE + '\n[[events]]\ntime = 0.5\nset = { "plnt.x" = 1.0 }\n', "no component 'plnt'"),
}


@pytest.mark.parametrize("case", sorted(BAD_CASES))
def test_bad_scenario_gives_one_line_and_exit_2(tmp_path, capsys, case):
    text, expected = BAD_CASES[case]
    if case == "connection to missing variable":
        text = 'connections = ["src.valu -> src.value"]\n' + SINE
        expected = "'src' has no output 'valu' (did you mean 'value'?)"
    p = write(tmp_path, text)
    code = main(["run", str(p), "--out", str(tmp_path / "o"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and "Traceback" not in err
    assert expected in err


def test_missing_scenario_file_and_bad_set(tmp_path, capsys):
    assert main(["run", str(tmp_path / "none.toml")]) == 2
    assert "scenario file not found" in capsys.readouterr().err
    p = write(tmp_path, SINE)
    assert main(["run", str(p), "--set", "nonsense"]) == 2
    assert "--set expects key.path=value" in capsys.readouterr().err


def test_corrupt_fmu_and_wrong_causality_are_named(tmp_path, capsys, pendulum_fmu):
    bad = tmp_path / "broken.fmu"
    bad.write_bytes(b"this is not a zip")
    p = write(tmp_path, SINE + f'\n[components.p]\nfmu = "{bad.name}"\n')
    assert main(["run", str(p), "--quiet"]) == 2
    assert "not an FMU (not a zip archive)" in capsys.readouterr().err
    shutil.copy(pendulum_fmu, tmp_path / "pendulum.fmu")
    text = 'connections = ["p.x -> p.theta1"]\n' + SINE + '\n[components.p]\nfmu = "pendulum.fmu"\n'
    p = write(tmp_path, text)
    assert main(["run", str(p), "--quiet"]) == 2
    assert "'p.theta1' is an output, not an input" in capsys.readouterr().err
    text = SINE + '\n[components.p]\nfmu = "pendulum.fmu"\nparameters = { m0 = true }\n'
    assert main(["run", str(write(tmp_path, text)), "--quiet"]) == 2
    assert "'m0' expects a number" in capsys.readouterr().err


def test_settings_refused_during_setup_are_bad_input(tmp_path, capsys):
    """An NMPC whose window is not a multiple of its grid is refused when its NLP is built."""
    text = """
connections = ["plant.x -> ctrl.x", "plant.theta1 -> ctrl.theta1", "plant.theta2 -> ctrl.theta2",
               "plant.v -> ctrl.v", "plant.omega1 -> ctrl.omega1", "plant.omega2 -> ctrl.omega2",
               "ctrl.force -> plant.force"]
[simulation]
stop_time = 0.1
step = 0.02
[components.plant]
plant = "pendulum"
[components.ctrl]
controller = "nmpc"
parameters = { prediction_window = 0.5, grid_step = 0.03, steering_window = 0.02 }
"""
    code = main(["run", str(write(tmp_path, text)), "--out", str(tmp_path / "o"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("cosim: error: components.ctrl:") and err.count("\n") == 1


def test_aero_tables_command_writes_a_table(tmp_path):
    out = tmp_path / "cp.txt"
    r = run_cli("aero-tables", "nrel5mw", "--out", str(out), "--pitch=0,2", "--tsr", "7,8",
                "--settle", "2", "--average", "1")
    assert r.returncode == 0, r.stderr
    text = out.read_text()
    assert "Power coefficient" in text or "Cp" in text
    r = run_cli("aero-tables", str(tmp_path / "missing.fmu"), "--out", str(out))
    assert r.returncode == 2 and "Traceback" not in r.stderr


def test_algebraic_loop_is_bad_input(tmp_path, capsys):
    text = """
connections = ["a.command -> b.measurement", "b.command -> a.measurement"]
[simulation]
stop_time = 1.0
step = 0.1
algorithm = "gauss-seidel"
[components.a]
controller = "pid"
parameters = { kp = 1.0 }
[components.b]
controller = "pid"
parameters = { kp = 1.0 }
"""
    assert main(["run", str(write(tmp_path, text)), "--quiet"]) == 2
    assert "algebraic loop" in capsys.readouterr().err


def test_failing_fmu_stops_with_component_time_reason_and_keeps_rows(tmp_path, failing_fmu):
    shutil.copy(failing_fmu, tmp_path / "failing.fmu")
    text = """
[simulation]
stop_time = 2.0
step = 0.1
[components.tank]
fmu = "failing.fmu"
parameters = { fail_time = 0.5 }
"""
    p = write(tmp_path, text)
    out = tmp_path / "o"
    r = run_cli("run", str(p), "--out", str(out))
    assert r.returncode == 1
    assert "component 'tank' failed at t = 0.5 s" in r.stderr
    assert "pressure exceeded its design limit" in r.stderr
    assert "Traceback" not in r.stderr
    rows = list(csv.reader(open(out / "results.csv")))
    assert [float(x[0]) for x in rows[1:]] == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4])
    assert [float(x[1]) for x in rows[1:]] == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4])
    m = json.loads((out / "metrics.json").read_text())
    assert m["completed"] is False and "tank" in m["error"]


def test_inspect_lists_variables(pendulum_fmu, capsys):
    assert main(["inspect", str(pendulum_fmu)]) == 0
    out = capsys.readouterr().out
    assert "FMI 2.0; Co-Simulation" in out
    lines = {l.split()[0]: l.split()[1] for l in out.splitlines()[2:] if l.strip()}
    assert lines["force"] == "input" and lines["theta1"] == "output" and lines["m0"] == "parameter"


def test_sweep_rows_include_failed_run(tmp_path):
    text = SINE + """
[metrics]
peak = { kind = "max", signal = "src.value" }
[sweep]
"components.src.parameters.amplitude" = [1.0, 3.0]
shape = [{ label = "sine", set = { "components.src.parameters.frequency_hz" = "${f}" } },
         { label = "broken", set = { "components.src.parameters.nope" = 1.0 } }]
f = [0.25, 0.5]
plot = { x = "f", y = "peak", group = "shape" }
"""
    p = write(tmp_path, text)
    out = tmp_path / "sw"
    code = main(["sweep", str(p), "--out", str(out), "--workers", "2", "--quiet"])
    assert code == 1  # some runs failed, the sweep itself completed
    rows = list(csv.DictReader(open(out / "sweep.csv")))
    assert len(rows) == 8
    ok = [r for r in rows if r["shape"] == "sine"]
    bad = [r for r in rows if r["shape"] == "broken"]
    assert all(r["completed"] == "True" for r in ok) and all(r["completed"] == "False" for r in bad)
    assert all("unknown key" in r["error"] and "nope" in r["error"] for r in bad)
    for r in ok:  # peak of A sin(2 pi f t) sampled every 0.1 s over 1 s
        t = np.arange(11) * 0.1
        expected = (float(r["components.src.parameters.amplitude"]) * np.sin(2 * np.pi * float(r["f"]) * t)).max()
        assert float(r["peak"]) == pytest.approx(expected)
    assert (out / "peak_vs_f.png").is_file()
    # identical broken runs (their f does not matter) were computed once per amplitude
    assert len({r["run_dir"] for r in bad}) == 2


def test_scenario_seed_reaches_random_components(tmp_path):
    """The scenario's seed is the default seed of every component that has one: the same seed
    gives the same turbulence, another seed another one."""
    text = """
[simulation]
stop_time = 20.0
step = 0.1
[components.wind]
source = "wind_turbulence"
parameters = { mean_speed = 15.0, duration = 20.0, dt = 0.1 }
"""
    p = write(tmp_path, text)

    def series(seed, name):
        assert main(["run", str(p), "--out", str(tmp_path / name), "--quiet", "--no-plots",
                     "--set", f"seed={seed}"]) == 0
        return np.loadtxt(tmp_path / name / "results.csv", delimiter=",", skiprows=1)[:, 1]

    a, b, c = series(3, "a"), series(3, "b"), series(4, "c")
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).max() > 0.1


def test_python_api_run_of_a_dict_with_set_matches_the_command_line(tmp_path):
    """cosim.run on the pendulum scenario given as a dict, with a --set-like override, writes the
    same rows and figures as `cosim run FILE --set ...` in another process."""
    import tomllib

    import cosim

    data = tomllib.loads(PENDULUM.read_text())
    assert callable(cosim.run)
    r = cosim.run(data, out=tmp_path / "api", set={"simulation.stop_time": 1.5}, plots=False,
                  base_dir=PENDULUM.parent)
    assert r.ok and r.exit_code == 0 and r.error is None
    assert set(r.paths) == {"results", "metrics", "scenario"}
    cli = run_cli("run", str(PENDULUM), "--out", str(tmp_path / "cli"), "--set",
                  "simulation.stop_time=1.5", "--quiet", "--no-plots")
    assert cli.returncode == 0, cli.stderr
    assert r.paths["results"].read_text() == (tmp_path / "cli" / "results.csv").read_text()
    m_cli = json.loads((tmp_path / "cli" / "metrics.json").read_text())
    for k in ("regulation_cost", "final_state_norm", "max_force", "steps", "end_time"):
        assert r.metrics[k] == pytest.approx(m_cli[k], rel=1e-12), k
    assert r.metrics["end_time"] == 1.5 and r.series["time"][-1] == pytest.approx(1.5)
    assert r.series["plant.theta1"][0] == pytest.approx(0.1)
    assert callable(cosim.run)  # importing the toolchain's modules does not shadow the function


def test_import_cosim_is_cheap():
    import subprocess
    import sys

    code = "import sys, cosim; print(sorted(m for m in ('numpy', 'fmpy', 'dask', 'matplotlib') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.stdout.strip() == "[]", out.stderr


def test_simulation_error_and_input_error_carry_their_exit_codes():
    from cosim.core.errors import AlgebraicLoopError, InputError, SimulationError
    from cosim.core.registry import UnknownNameError
    from cosim.fmi import FMUInputError
    from cosim.scenario.scenario_file import ScenarioError

    for cls in (ScenarioError, FMUInputError, UnknownNameError, AlgebraicLoopError):
        assert issubclass(cls, InputError) and cls.exit_code == 2
    assert SimulationError("p", 1.0, "x").exit_code == 1
