"""``cosim list`` and ``cosim describe NAME``: the registries and one entry's ports and settings,
checked against the components themselves (their ports and Settings dataclasses); port errors
list the valid ports."""
from __future__ import annotations

import dataclasses

from cosim.commands.cli import main
from cosim.controllers.pid import PIDController
from cosim.core import registry
from cosim.models.pendulum import STATE_NAMES, UNITS


def test_list_names_every_registered_entry_with_its_summary(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for heading in ("plants", "controllers", "signal sources", "reduced models", "procedures"):
        assert any(line.startswith(heading) for line in out.splitlines()), heading
    lines = {line.split()[0]: line for line in out.splitlines() if line.startswith("  ")}
    for kind in ("plant", "controller", "source", "reduced_model", "procedure"):
        for name in registry.names(kind):
            assert name in lines, name
    assert "PID: inputs ``measurement``, ``setpoint``; output ``command``." in lines["pid"]
    assert "A sine" in lines["sine"]              # its own docstring, not its base class's


def test_describe_a_controller_lists_its_ports_and_every_setting(capsys):
    assert main(["describe", "pid"]) == 0
    out = capsys.readouterr().out
    comp = PIDController("pid")
    ports = out.split("settings (")[0]
    for name in [*comp.inputs, *comp.outputs]:
        assert f"\n  {name}" in ports, name
    assert "inputs (2):" in ports and "outputs (1):" in ports
    fields = [f.name for f in dataclasses.fields(PIDController.Settings)]
    assert f"settings ({len(fields)};" in out
    for name in fields:
        assert f"\n  {name} " in out, name
    assert "ki                 a number [1/s] = 0.0" in out   # type, unit and default


def test_describe_a_model_based_controller_shows_its_model_ports_with_units(capsys):
    assert main(["describe", "lqr", "--set", "q=[1, 1, 1, 1, 1, 1]", "--set", "r=[1]"]) == 0
    out = capsys.readouterr().out
    for s in STATE_NAMES:
        assert f"\n  {s}  [{UNITS[s]}]" in out, s
    assert "\n  force  [N]" in out
    # without q and r the controller cannot be built: the reason and its model's ports instead
    assert main(["describe", "lqr"]) == 0
    out = capsys.readouterr().out
    assert "parameters q and r are required" in out and "\n    theta1  [rad]" in out


def test_describe_a_reduced_model_gives_states_controls_and_bounds(capsys):
    assert main(["describe", "rotorcraft"]) == 0
    out = capsys.readouterr().out
    from cosim.models import reduced_model

    m = reduced_model("rotorcraft")
    for k, name in enumerate(m.control_names):
        assert f"bounds [{m.u_lb[k]:g}, {m.u_ub[k]:g}]" in out.split(name, 1)[1].splitlines()[0]
    assert f"states ({m.nx}):" in out


def test_describe_an_unknown_name_is_one_line_and_exit_2(capsys):
    assert main(["describe", "pdi"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nothing is registered as 'pdi' (did you mean 'pid'?)" in err


def test_a_port_error_lists_the_valid_ports(tmp_path, capsys):
    p = tmp_path / "s.toml"
    p.write_text('connections = ["src.value -> ctrl.angle"]\n[simulation]\nstop_time = 1.0\n'
                 'step = 0.1\n[components.src]\nsource = "sine"\n[components.ctrl]\n'
                 'controller = "pid"\n')
    assert main(["run", str(p), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "'ctrl' has no input 'angle'; inputs: measurement, setpoint" in err
