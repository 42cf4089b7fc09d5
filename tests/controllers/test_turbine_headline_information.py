"""The headline turbine scenarios (scenarios/wind_ecg.toml, wind_turbulence.toml) give every
controller of their sweep the same noisy measurements (issue 24, item 6): each controller input
comes from ``turbine_sensors`` (ROSCO's azimuth, used only by its individual pitch control, off
in the NREL-5MW deck, excepted), the sensors add noise, and the NMPC reads no plant state, no
plant derivative and no wind (information = "measured")."""
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
#: what the NMPC with information = "measured" reads (controllers/turbine/nmpc.py docstring)
NMPC_MEASURED = {"gen_speed", "pitch", "gen_torque", "tower_top_acc"}


def built(name: str):
    """(label, system) for every controller entry of the scenario's sweep (first speed / seed)."""
    from cosim.scenario.build_system import build_system
    from cosim.scenario.scenario_file import load_scenario
    from cosim.sweep.parameter_sweep import combinations, parse_axes

    path = ROOT / "scenarios" / f"{name}.toml"
    seen = {}
    for labels, ov in combinations(parse_axes(load_scenario(path)["sweep"])):
        if labels["controller"] not in seen:
            seen[labels["controller"]] = build_system(load_scenario(path, ov))
    return seen


@pytest.mark.parametrize("name", ["wind_ecg", "wind_turbulence"])
def test_every_controller_reads_only_the_sensors(name):
    systems = built(name)
    assert set(systems) == {"pi", "rosco", "nmpc"}
    try:
        for label, system in systems.items():
            into = {(c.src, c.src_var, c.dst_var) for c in system.connections if c.dst == "ctrl"}
            exact = {c for c in into if c[0] != "sens" and c[:2] != ("plant", "azimuth")}
            assert not exact, (label, exact)
            sens = system.components["sens"]
            assert all(float(sens.p(f"{var}_noise")) > 0 for src, var, _ in into
                       if src == "sens"), label
            ctrl = system.components["ctrl"]
            if label == "nmpc":
                assert ctrl.settings.information == "measured"
                assert {c[2] for c in into} == NMPC_MEASURED
                assert not any(k.startswith("der_") or k == "wind_speed" for k in ctrl.inputs)
                assert ctrl.settings.adaptive is True
    finally:
        for system in systems.values():
            for c in system.components.values():
                c.terminate()
