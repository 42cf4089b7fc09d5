"""Scenario input checked before anything runs: finite numbers, encodings, event times, quotes,
path-valued settings declared by the component class, sweep plot kinds found by entry point."""
from __future__ import annotations

import csv
from pathlib import Path

import pytest

from cosim.cli import main
from cosim.errors import InputError
from cosim.metrics import MetricSpecError
from cosim.regress import SuiteError
from cosim.scenario import ScenarioError, component_path_keys, load_scenario

from test_cli import SINE  # noqa: E402  (a 1 s sine source, sampled every 0.1 s)


def run(tmp_path: Path, text: str | bytes, *extra: str, capsys) -> tuple[int, str]:
    p = tmp_path / "s.toml"
    p.write_bytes(text if isinstance(text, bytes) else text.encode())
    capsys.readouterr()
    code = main(["run", str(p), "--out", str(tmp_path / "o"), "--quiet", *extra])
    return code, capsys.readouterr().err


def test_error_classes_are_input_errors():
    assert issubclass(ScenarioError, InputError) and issubclass(SuiteError, ScenarioError)
    assert issubclass(MetricSpecError, InputError) and InputError.exit_code == 2


@pytest.mark.parametrize("text, extra, needle", [
    (SINE.replace("amplitude = 2.0", "amplitude = nan"), (), "'components.src.parameters.amplitude' must be finite"),
    (SINE, ("--set", "components.src.parameters.offset=inf"), "'components.src.parameters.offset' must be finite"),
    (SINE, ("--set", "simulation.step=-inf"), "'simulation.step' must be finite"),
    (SINE + '[[events]]\ntime = nan\nset = { "src.amplitude" = 1.0 }\n', (), "'events[0].time' must be finite"),
    (SINE + '[[events]]\ntime = 0.5\nset = { "src.amplitude" = inf }\n', (), "'events[0].set.src.amplitude' must be finite"),
    (SINE + '[[events]]\ntime = 1.5\nset = { "src.amplitude" = 1.0 }\n', (), "events[0].time = 1.5 s is outside the run"),
    (SINE + '[[events]]\ntime = 0.95\nset = { "src.amplitude" = 1.0 }\n', (), "it must lie in [0, 0.9] s"),
    (SINE + '[[events]]\ntime = -1\nset = { "src.amplitude" = 1.0 }\n', (), "events[0].time = -1 s is outside the run"),
    (SINE, ("--set", "simulation..step=1"), "--set expects key.path=value"),
])
def test_bad_values_are_one_line_exit_2(tmp_path, capsys, text, extra, needle):
    code, err = run(tmp_path, text, *extra, capsys=capsys)
    assert code == 2, err
    assert needle in err and err.count("\n") == 1 and "Traceback" not in err


def test_non_utf8_scenario_is_one_line_exit_2(tmp_path, capsys):
    code, err = run(tmp_path, SINE.encode() + b'description = "caf\xe9"\n', capsys=capsys)
    assert code == 2 and "not UTF-8" in err and err.count("\n") == 1


def test_events_after_an_overridden_stop_time_are_dropped(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(SINE + '[[events]]\ntime = 0.5\nset = { "src.amplitude" = 1.0 }\n'
                 '[[events]]\ntime = 0.8\nset = { "src.amplitude" = 3.0 }\n')
    sc = load_scenario(p, ["simulation.stop_time=0.6"])
    assert [e["time"] for e in sc["events"]] == [0.5]
    with pytest.raises(ScenarioError, match="outside the run"):  # written in the file itself: refused
        load_scenario(p, {"simulation.start_time": 0.6})


def test_fmu_messages_keep_their_quotes(tmp_path, capsys):
    text = ('[simulation]\nstop_time = 0.1\nstep = 0.01\n[components.plant]\nplant = "pendulum"\n'
            'parameters = { no_such_param = 1.0 }\n')
    code, err = run(tmp_path, text, capsys=capsys)
    assert code == 2 and "has no variable 'no_such_param'" in err


def test_path_settings_are_declared_by_the_component_class(tmp_path):
    """DISCON declares ``library`` and ``infile`` (PATH_PARAMETERS); the ``table`` source declares
    nothing, so its ``file`` follows the naming convention; a plain string stays a string."""
    assert component_path_keys({"controller": "discon"}) == ("library", "infile")
    assert component_path_keys({"source": "table"}) is None
    p = tmp_path / "s.toml"
    p.write_text(SINE + '[components.ctrl]\ncontroller = "discon"\n'
                 'parameters = { library = "lib/libdiscon.so", infile = "DISCON.IN", outname = "run" }\n'
                 '[components.tab]\nsource = "table"\nparameters = { file = "data/t.csv" }\n')
    sc = load_scenario(p)
    params = sc["components"]["ctrl"]["parameters"]
    assert params["library"] == str(tmp_path / "lib" / "libdiscon.so")
    assert params["infile"] == str(tmp_path / "DISCON.IN") and params["outname"] == "run"
    assert sc["components"]["tab"]["parameters"]["file"] == str(tmp_path / "data" / "t.csv")


SWEEP = SINE + "\n[sweep]\n\"components.src.parameters.amplitude\" = [1.0, 3.0]\n"


def test_sweep_plot_kinds_come_from_the_registry(tmp_path, capsys):
    p = tmp_path / "s.toml"
    p.write_text(SWEEP + 'plot = [{ kind = "lines", x = "components.src.parameters.amplitude", y = "amp_max" },'
                 ' { signal = "src.value", file = "v.png" }]\n[metrics]\namp_max = { kind = "max", signal = "src.value" }\n')
    out = tmp_path / "sw"
    assert main(["sweep", str(p), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    rows = list(csv.DictReader(open(out / "sweep.csv")))
    # the sine's peak over [0, 1] s at 0.5 Hz is its amplitude (t = 0.5 s is a sample)
    assert [float(r["amp_max"]) for r in rows] == pytest.approx([1.0, 3.0])
    assert (out / "amp_max_vs_components.src.parameters.amplitude.png").stat().st_size > 1000
    assert (out / "v.png").stat().st_size > 1000


@pytest.mark.parametrize("plot, needle", [
    ('{ kind = "histogram", x = "a" }', "sweep.plot.kind: unknown plot 'histogram'; known: lines, series"),
    ('{ x = "nope", y = "m" }', "sweep.plot.x = 'nope' is not a sweep axis"),
    ('{ signal = "src.value", colour = "red" }', "unknown key 'sweep.plot.colour'"),
])
def test_bad_sweep_plot_is_exit_2_before_any_run(tmp_path, capsys, plot, needle):
    p = tmp_path / "s.toml"
    p.write_text(SWEEP + f"plot = {plot}\n")
    capsys.readouterr()
    assert main(["sweep", str(p), "--out", str(tmp_path / "sw"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1
    assert not (tmp_path / "sw").exists()


def test_a_very_large_run_prints_an_estimate_and_needs_yes(tmp_path, capsys):
    """1e9 steps of one source: 2e9 values (~40 GB at 20 bytes each) and at least 5e3 s."""
    big = SINE.replace("stop_time = 1.0", "stop_time = 1e8")
    code, err = run(tmp_path, big, capsys=capsys)
    assert code == 2 and err.count("\n") == 1
    assert "1e+09 steps x 2 columns = about 40 GB of results.csv and at least 1.39 h" in err
    assert "--yes" in err and not (tmp_path / "o" / "results.csv").exists()
    from cosim.build import run_size
    from cosim.scenario import load_scenario as load
    p = tmp_path / "s.toml"
    sc = load(p, ["output.allow_large=true", "simulation.stop_time=2.0"])
    assert run_size(sc, 1, 1)["steps"] == 20 and run_size(sc, 1, 1)["values"] == 21 * 2
