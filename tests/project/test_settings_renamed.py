"""Renamed settings (``setting(..., renamed_from=...)``, cosim.core.settings): the old name still
gives the same settings, with one warning line; both names at once are refused; the committed
scenarios use the current names only."""
from __future__ import annotations

import logging
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest

from cosim.controllers.mpc.settings import NMPCSettings
from cosim.controllers.rotorcraft.procedure import ProcedureSettings
from cosim.controllers.rotorcraft.tracking import TrackingSettings
from cosim.core import settings as cs
from cosim.core.errors import InputError

ROOT = Path(__file__).resolve().parents[2]


@dataclass
class _Renamed:
    step: float = cs.setting(0.1, min=0.0, renamed_from=("eta", "rate"), doc="step size")
    n: int = cs.setting(3, doc="count")


def _warnings(caplog) -> list[str]:
    return [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]


def test_an_old_name_gives_the_same_settings_with_one_warning_line(caplog, monkeypatch):
    monkeypatch.setattr(cs, "_WARNED", set())
    with caplog.at_level(logging.WARNING, logger="cosim"):
        old = cs.parse(_Renamed, {"eta": 0.5, "n": 4}, "components.c.parameters")
        again = cs.parse(_Renamed, {"eta": 0.25}, "components.c.parameters")
    assert old == _Renamed(step=0.5, n=4) and again.step == 0.25
    assert _warnings(caplog) == ["'components.c.parameters.eta' is deprecated: it is now called "
                                 "'step'"]
    assert cs.parse(_Renamed, {"rate": 0.5}) == _Renamed(step=0.5)
    with pytest.raises(InputError, match=r"must be >= 0"):      # checked under its new name
        cs.parse(_Renamed, {"eta": -1.0})


def test_both_names_at_once_are_refused_in_one_line():
    with pytest.raises(InputError) as err:
        cs.parse(_Renamed, {"eta": 0.5, "step": 0.5}, "components.c.parameters")
    assert str(err.value) == ("'components.c.parameters.eta' is the old name of "
                              "'components.c.parameters.step': give only 'step'")


def test_the_settings_table_names_the_old_keys():
    table = cs.markdown_table(_Renamed, "renamed")
    assert "(formerly `eta`, `rate`, still accepted)" in table
    assert cs.table_keys(table, "renamed") == ["step", "n"]


def test_nmpc_defect_network_keys_by_their_old_names(caplog):
    """The NMPC's defect-network keys carry the defect_ prefix of neural control's (one name per
    meaning: neural's learning_rate and hidden are its control network's)."""
    old = {"learning_rate": 0.2, "hidden": 5, "train_iterations": 3,
           "input_scale": [1.0], "output_scale": [2.0]}
    new = {"defect_learning_rate": 0.2, "defect_hidden": 5, "defect_iterations": 3,
           "defect_input_scale": [1.0], "defect_output_scale": [2.0]}
    assert cs.parse(NMPCSettings, old) == cs.parse(NMPCSettings, new)
    assert cs.renamed_keys(ProcedureSettings) == {
        "hidden": "defect_hidden", "learning_rate": "defect_learning_rate",
        "training_window": "defect_window", "window_iterations": "defect_iterations"}
    assert cs.parse(TrackingSettings, {"Q": [1.0] * 8, "R": [2.0, 2.0]}) == \
        TrackingSettings(q=[1.0] * 8, r=[2.0, 2.0])


def test_a_component_takes_an_old_name_in_its_parameters_and_events():
    from cosim.controllers.mpc.controller import NMPCController

    c = NMPCController("ctrl", model="pendulum", learning_rate=0.3, adaptive=True)
    assert c.settings.defect_learning_rate == 0.3 and "learning_rate" not in c.parameters
    c.set_parameter("learning_rate", 0.1)          # an event naming the old key
    assert c.settings.defect_learning_rate == 0.1
    c.set_parameter("defect_learning_rate", 0.05)
    assert c.settings.defect_learning_rate == 0.05


def _renamed_in(settings_cls, table: dict) -> list[str]:
    return sorted(set(cs.renamed_keys(settings_cls)) & set(table))


def test_the_committed_scenarios_use_the_current_names():
    from cosim.core import registry

    found = []
    for path in sorted((ROOT / "scenarios").rglob("*.toml")):
        sc = tomllib.loads(path.read_text(encoding="utf-8"))
        for name, comp in sc.get("components", {}).items():
            if "controller" not in comp:
                continue
            cls = getattr(registry.lookup("controller", comp["controller"]), "Settings", None)
            if cls is not None:
                found += [f"{path.name}: {name}.{k}" for k in _renamed_in(cls, comp.get("parameters", {}))]
        st = sc.get("procedure", {}).get("settings", {})
        if sc.get("procedure", {}).get("name") == "cto":
            found += [f"{path.name}: procedure.{k}" for k in _renamed_in(ProcedureSettings, st)]
            found += [f"{path.name}: tracking.{k}"
                      for k in _renamed_in(TrackingSettings, st.get("tracking", {}))]
    assert not found, found
