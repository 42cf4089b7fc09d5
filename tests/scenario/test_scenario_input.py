"""Scenario input checked before anything runs: finite numbers, encodings, event times, quotes,
path-valued settings declared by the component class, sweep plot kinds found by entry point."""
from __future__ import annotations

import csv
from pathlib import Path

import pytest

from cosim.commands.cli import main
from cosim.core.errors import InputError
from cosim.regress import SuiteError
from cosim.run.metrics import MetricSpecError
from cosim.scenario.scenario_file import ScenarioError, component_path_keys, load_scenario
from tests.commands.test_cli import SINE  # noqa: E402  (a 1 s sine source, sampled every 0.1 s)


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


def test_events_after_an_overridden_stop_time_are_dropped(tmp_path, caplog):
    p = tmp_path / "s.toml"
    p.write_text(SINE + '[[events]]\ntime = 0.5\nset = { "src.amplitude" = 1.0 }\n'
                 '[[events]]\ntime = 0.8\nset = { "src.amplitude" = 3.0 }\n'
                 '[[events]]\ntime = 0.9\nset = { "src.amplitude" = 4.0 }\n')
    with caplog.at_level("INFO", logger="cosim"):
        sc = load_scenario(p, ["simulation.stop_time=0.6"])
    assert [e["time"] for e in sc["events"]] == [0.5]
    lines = [r.getMessage() for r in caplog.records if "dropped" in r.getMessage()]
    assert lines == ["2 event(s) after the run dropped (stop_time 0.6 s was overridden; "
                     "times 0.8 to 0.9 s)"]                  # one summary line, not one per event
    with pytest.raises(ScenarioError, match="outside the run"):  # written in the file itself: refused
        load_scenario(p, {"simulation.start_time": 0.6})


def test_fmu_messages_keep_their_quotes(tmp_path, capsys):
    text = ('[simulation]\nstop_time = 0.1\nstep = 0.01\n[components.plant]\nplant = "pendulum"\n'
            'parameters = { no_such_param = 1.0 }\n')
    code, err = run(tmp_path, text, capsys=capsys)
    assert code == 2 and "has no variable 'no_such_param'" in err


def test_path_settings_are_declared_by_the_component_class(tmp_path):
    """DISCON declares ``library`` and ``infile`` and the ``table`` source ``file`` as path
    settings (``path=True`` fields of their Settings); a plain string stays a string."""
    assert component_path_keys({"controller": "discon"}) == ("library", "infile")
    assert component_path_keys({"source": "table"}) == ("file",)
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
    from cosim.scenario.build_system import run_size
    from cosim.scenario.scenario_file import load_scenario as load
    p = tmp_path / "s.toml"
    sc = load(p, ["output.allow_large=true", "simulation.stop_time=2.0"])
    assert run_size(sc, 1, 1)["steps"] == 20 and run_size(sc, 1, 1)["values"] == 21 * 2


def test_non_utf8_suite_is_one_line_exit_2(tmp_path, capsys):
    (tmp_path / "suite.toml").write_bytes(b'description = "\xff"\n[[case]]\nname = "a"\nscenario = "s.toml"\n')
    capsys.readouterr()
    assert main(["regress", str(tmp_path / "suite.toml"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "not UTF-8 text (byte 15)" in err and err.count("\n") == 1


def test_shipped_files_are_content_addressed_and_placed_beside_the_scenario(tmp_path, monkeypatch):
    """pack -> unpack on a 'worker' whose cache and folders are elsewhere: absolute paths become
    cache paths named by SHA-256, relative names are placed into the new scenario folder."""
    import hashlib

    from cosim.sweep.shipping import collect, pack, unpack, write_back

    client = tmp_path / "client"
    (client / "data").mkdir(parents=True)
    (client / "data" / "t.csv").write_text("time,value\n0,1\n")
    (client / "lib.so").write_bytes(b"\x7fELF-not-really")
    sc = {"base_dir": str(client), "components": {"c": {"controller": "discon", "parameters": {
        "library": str(client / "lib.so"), "infile": "data/t.csv", "label": "data"}}}}
    blobs: dict[str, bytes] = {}
    job = pack(sc, blobs)
    d_lib = hashlib.sha256(b"\x7fELF-not-really").hexdigest()
    assert set(blobs) == {d_lib, hashlib.sha256(b"time,value\n0,1\n").hexdigest()}
    assert job.scenario["components"]["c"]["parameters"]["library"] == f"cosim-file:{d_lib}/lib.so"
    monkeypatch.setenv("COSIM_WORKER_CACHE", str(tmp_path / "cache"))
    worker = tmp_path / "worker" / "scenario"
    local = unpack(job, blobs, worker)
    params = local["components"]["c"]["parameters"]
    assert params["library"] == str(tmp_path / "cache" / d_lib / "lib.so")
    assert (worker / "data" / "t.csv").read_text() == "time,value\n0,1\n" and params["label"] == "data"
    monkeypatch.setenv("COSIM_WORKER_CACHE", str(tmp_path / "fresh_cache"))
    with pytest.raises(ValueError, match="does not match its digest"):
        unpack(job, {k: b"tampered" for k in blobs}, tmp_path / "w2")
    files = collect(worker)
    write_back(files, tmp_path / "back")
    assert (tmp_path / "back" / "data" / "t.csv").is_file()
    with pytest.raises(ValueError, match="outside its run directory"):
        write_back({"../escape.txt": b"x"}, tmp_path / "back2")
