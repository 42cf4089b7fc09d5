"""SSP export: ``cosim export-ssp`` writes a scenario's FMUs, connections (linear
transformations) and parameters as an SSP 1.0 archive that fmpy.ssp opens and libcosim runs to
the same numbers; with ``--with-controllers`` the closed loop (controller exported as an FMU)."""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from cosim.commands.cli import main
from cosim.run.scenario_runner import run_scenario
from tests.export.test_export_fmu import SETPOINT, cosim_rows
from tests.helpers.ssp_systems import DEG, PARAMS, STEP, STOP, lag_fmu, reference
from tests.ssp.test_ssp import _libcosim

ROOT = Path(__file__).resolve().parents[2]
N = round(STOP / STEP)


@pytest.fixture(scope="module")
def lag_scenario(tmp_path_factory):
    if shutil.which("gcc") is None:
        pytest.skip("gcc is needed to compile the C test FMUs")
    d = tmp_path_factory.mktemp("lags")
    a, b = lag_fmu(d / "a", "lag_a"), lag_fmu(d / "b", "lag_b")
    p = PARAMS
    toml = d / "two_lags.toml"
    toml.write_text(f'''name = "two_lags"
connections = [
  {{ from = "a.y", to = "b.u", factor = {DEG!r} }},
  {{ from = "b.y", to = "a.u", factor = -0.5, offset = 1.0 }},
]
[simulation]
stop_time = {STOP}
step = {STEP}
[components.a]
fmu = "{a}"
parameters = {{ k = {p["k_a"]}, tau = {p["tau_a"]}, x0 = {p["x0_a"]} }}
[components.b]
fmu = "{b}"
parameters = {{ k = {p["k_b"]}, tau = {p["tau_b"]}, x0 = {p["x0_b"]} }}
''')
    return toml


def test_exported_ssp_opens_in_fmpy_and_runs_in_libcosim(lag_scenario, tmp_path):
    from fmpy.ssp.ssd import read_ssd

    ssp = tmp_path / "two_lags.ssp"
    assert main(["export-ssp", str(lag_scenario), "--out", str(ssp)]) == 0
    ssd = read_ssd(str(ssp))  # fmpy validates it against its SSP 1.0 schema
    assert sorted(c.name for c in ssd.system.elements) == ["a", "b"]
    assert len(ssd.system.connections) == 2
    toml_run = run_scenario(lag_scenario, tmp_path / "toml", plots=False)
    ours = np.column_stack([toml_run.series[k] for k in ("time", "a.y", "b.y")])
    np.testing.assert_allclose(ours, reference(), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(_libcosim(ssp), ours[1:], rtol=1e-13, atol=1e-13)
    again = run_scenario(ssp, tmp_path / "ssp", plots=False)  # and back through our reader
    np.testing.assert_allclose(again.series["b.y"], ours[:, 2], rtol=0, atol=0)


def test_closed_loop_with_exported_controller_runs_in_libcosim(tmp_path, capsys):
    """The pendulum and its LQR (set-point move from rest) as one SSP; libcosim's own SSP loader
    runs it to the numbers of ``cosim run`` with algorithm jacobi."""
    lc = pytest.importorskip("libcosimpy.CosimExecution")
    from libcosimpy.CosimObserver import CosimObserver

    from cosim.models.pendulum import STATE_NAMES

    start = "components.plant.parameters.theta1_0=0.0"
    ssp = tmp_path / "pendulum_lqr.ssp"
    assert main(["export-ssp", str(ROOT / "scenarios/pendulum_lqr.toml"), "--out", str(ssp),
                 "--with-controllers", "--set", SETPOINT, "--set", start]) == 0
    assert "2 FMU(s): plant, ctrl; 7 connection(s)" in capsys.readouterr().out
    ours = cosim_rows(ROOT / "scenarios/pendulum_lqr.toml", tmp_path, "jacobi", ["force"],
                      [SETPOINT, start])
    ex = lc.CosimExecution.from_ssp_file(str(ssp))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    index = {s.name.decode(): s.index for s in ex.slave_infos()}
    refs = {n: {v.name.decode(): v.reference for v in ex.slave_variables(i)} for n, i in index.items()}
    states = []
    for _ in range(len(ours) - 1):
        assert ex.step()
        states.append(obs.last_real_values(index["plant"], [refs["plant"][s] for s in STATE_NAMES]))
    np.testing.assert_allclose(np.array(states), ours[1:, 1:7], rtol=1e-12, atol=1e-12)


def test_export_without_controllers_lists_what_is_left_out(tmp_path, capsys):
    ssp = tmp_path / "plant.ssp"
    assert main(["export-ssp", str(ROOT / "scenarios/pendulum_lqr.toml"), "--out", str(ssp)]) == 0
    err = capsys.readouterr().err
    assert "left out: component ctrl (controller)" in err and "ctrl.force -> plant.force" in err
    assert main(["export-ssp", str(ROOT / "scenarios/pendulum_lqr.toml"), "--out", str(tmp_path / "x.zip")]) == 2


REST = ["components.plant.parameters.theta1_0=0.0", "components.plant.parameters.theta2_0=0.0",
        "components.ctrl.parameters.x_ref=[0.2, 0, 0, 0, 0, 0]"]


def _without_procedure(path: Path, folder: Path) -> Path:
    """A copy of a scenario without its [procedure] (e.g. the learning-off twin run), which
    makes it one system that export-ssp can write."""
    import tomllib

    from cosim.core import toml_writer as tomlwrite

    data = tomllib.loads(path.read_text())
    data.pop("procedure", None)
    out = folder / path.name
    out.write_text(tomlwrite.dumps(data))
    return out


@pytest.mark.parametrize("scenario, stop", [("pendulum_neural.toml", 0.5),
                                            ("pendulum_nmpc_adaptive.toml", 0.4)])
def test_adaptive_controllers_run_in_libcosim_as_in_cosim(scenario, stop, tmp_path):
    """Neural control (Eqs. 9-16, learning online) and the adaptive NMPC (transcription + defect
    network), each exported as an FMU inside the SSP, closed around the pendulum in libcosim:
    plant states and every controller output but wall-clock timings as in ``cosim run``."""
    lc = pytest.importorskip("libcosimpy.CosimExecution")
    from libcosimpy.CosimObserver import CosimObserver

    over = REST + [f"simulation.stop_time={stop}", "simulation.algorithm='jacobi'"]
    ssp = tmp_path / "loop.ssp"
    single = _without_procedure(ROOT / "scenarios" / scenario, tmp_path)
    assert main(["export-ssp", str(single), "--out", str(ssp),
                 "--with-controllers", *sum((["--set", o] for o in over), [])]) == 0
    res = run_scenario(single, tmp_path / "run", over, plots=False)
    assert res.ok, res.error
    ex = lc.CosimExecution.from_ssp_file(str(ssp))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    index = {s.name.decode(): s.index for s in ex.slave_infos()}
    outs = {n: {v.name.decode(): v.reference for v in ex.slave_variables(i) if v.causality == 2}
            for n, i in index.items()}
    rows = []
    for _ in range(len(res.series["time"]) - 1):
        assert ex.step()
        rows.append({f"{c}.{v}": obs.last_real_values(index[c], [r])[0]
                     for c, vs in outs.items() for v, r in vs.items()})
    compared = 0
    for key in rows[0]:
        if key not in res.series or key.endswith("_ms"):
            continue
        theirs, ours = np.array([r[key] for r in rows]), res.series[key]
        # an FMU's outputs after the step from t are ours at t + h; a controller's, its command at t
        expected = ours[1:] if key.startswith("plant.") else ours[:-1]
        np.testing.assert_allclose(theirs, expected, rtol=1e-10, atol=1e-10 * max(1.0, np.max(np.abs(ours))), err_msg=key)
        compared += 1
    assert compared >= 7


def fmpy_jacobi(ssp, n):
    """Run an exported SSP in a plain fmpy loop (Jacobi, the step of its DefaultExperiment).

    The plant FMUs leave initialisation mode first; the exported controllers and sources get
    the plants' initial outputs as inputs before they leave it.  Returns (rows, exported): rows
    of {component.output: value} after each step, and the names of the exported components."""
    from cosim.ssp.reader import read_ssp
    from cosim.ssp.to_scenario import scenario_data
    from tests.export.test_export_fmu import Slave

    data = scenario_data(read_ssp(ssp))
    h = data["simulation"]["step"]
    conns = [c if isinstance(c, dict) else dict(zip(("from", "to"), map(str.strip, c.split("->"))))
             for c in data["connections"]]
    specs = data["components"]
    exported = {n for n, s in specs.items()
                if "export-fmu" in (read_model_description(s["fmu"]).description or "")}
    slaves, outputs = {}, {}

    def outs(name):
        md = slaves[name].md
        return {f"{name}.{v.name}": v for v in md.modelVariables if v.causality == "output"}

    def routed(name, values):
        """Inputs of ``name`` from the outputs ``values`` ({component.output: value})."""
        return {c["to"].split(".", 1)[1]: c.get("factor", 1.0) * values[c["from"]] + c.get("offset", 0.0)
                for c in conns if c["to"].split(".")[0] == name and c["from"] in values}

    def read(name):
        keys = outs(name)
        outputs.update(zip(keys, slaves[name].get([k.split(".", 1)[1] for k in keys])))

    for group in ([n for n in specs if n not in exported], [n for n in specs if n in exported]):
        for name in group:
            slaves[name] = Slave(specs[name]["fmu"], name, specs[name]["parameters"],
                                 routed(name, outputs))
            read(name)
    # signal sources (exported components nothing drives) are evaluated at t before the others
    # read, as cosim's jacobi does (README, "Master algorithm")
    sources = [n for n in slaves if n in exported and not any(c["to"].split(".")[0] == n for c in conns)]
    rows = []
    try:
        for k in range(n):
            for name in sources:
                slaves[name].s.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
                read(name)
            snapshot = dict(outputs)  # Jacobi: everyone reads the outputs at t
            others = [name for name in slaves if name not in sources]
            for name in others:
                slaves[name].set(routed(name, snapshot))
            for name in others:
                slaves[name].s.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
            for name in others:
                read(name)
            rows.append(dict(outputs))
    finally:
        for s in slaves.values():
            s.close()
    return rows, exported


def pi_on_plant_signals(src: Path, dest: Path) -> Path:
    """``src`` (scenarios/wind_ecg.toml) with the PI reading the plant's own generator speed and
    pitch, without the sensors and the sweep: the PI + wind loop this test exports (the sensor
    component's inputs and outputs share their names, which an FMU cannot)."""
    text = src.read_text()
    i, j = text.index("connections = ["), text.index("]\n", text.index("connections = ["))
    direct = ('connections = ["wind.wind_speed -> plant.wind_speed", "plant.gen_speed -> '
              'ctrl.gen_speed", "plant.pitch -> ctrl.pitch", "ctrl.pitch_command -> '
              'plant.pitch_command", "ctrl.gen_torque_command -> plant.gen_torque_command"')
    text = text[:i] + direct + text[j:]
    k = text.index("[components.sens]")
    text = text[:k] + text[text.index("\n[", k) + 1:]
    dest.write_text(text[:text.index("\n[sweep]")] + "\n")
    return dest


def test_turbine_pi_and_wind_source_closed_loop_in_fmpy(tmp_path):
    """The NREL 5-MW plant FMU, the ECG wind source and the baseline turbine PI, the last two
    exported as FMUs, in a plain fmpy Jacobi loop: every output as in ``cosim run``."""
    over = ["simulation.stop_time=3.0", "simulation.algorithm='jacobi'",
            "components.wind.parameters.start_time=0.5"]
    sc = pi_on_plant_signals(ROOT / "scenarios/wind_ecg.toml", tmp_path / "wind_ecg.toml")
    ssp = tmp_path / "wind_ecg.ssp"
    assert main(["export-ssp", str(sc), "--out", str(ssp), "--with-controllers",
                 *sum((["--set", o] for o in over), [])]) == 0
    res = run_scenario(sc, tmp_path / "run", over, plots=False)
    assert res.ok, res.error
    rows, exported = fmpy_jacobi(ssp, len(res.series["time"]) - 1)
    assert exported == {"wind", "ctrl"}
    compared = 0
    for key in rows[0]:
        if key not in res.series or key.endswith("_ms"):
            continue
        theirs, ours = np.array([r[key] for r in rows]), res.series[key]
        expected = ours[:-1] if key.split(".")[0] in exported else ours[1:]
        np.testing.assert_allclose(theirs, expected, rtol=1e-10,
                                   atol=1e-10 * max(1.0, np.max(np.abs(ours))), err_msg=key)
        compared += 1
    assert compared >= 5
    assert np.ptp(res.series["wind.wind_speed"]) > 1.0  # the gust arrived (m/s)
