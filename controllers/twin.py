"""The ``twin`` procedure: a scenario run beside its twin -- a second run from the same settings
and the same seed with a few keys changed (e.g. learning off) -- so that every adaptive figure
in ``metrics.json`` stands next to the figure it must beat.

Scenario use (``cosim.procedures`` entry point ``twin``)::

    [procedure]
    name = "twin"
    [procedure.settings]
    label = "learning_off"                                          # the twin's name
    set = { "components.ctrl.parameters.learning_rate" = 0.0 }      # what the twin changes

The rest of the scenario (components, connections, metrics, output) is run twice through
``cosim.run.run_scenario``: the main run writes its files into the results directory as a plain
run does (results.csv, plots, ...); the twin writes into ``<results>/<label>/``.  Returned
metrics: the main run's, plus ``<label>`` (the twin's whole metrics table) and, for every scalar
figure of both runs, ``<figure>_<label>`` beside it (wall-clock figures excepted).  A ``--set``
given on the command line applies to both runs (the twin's ``set`` is applied after it).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cosim.core.errors import SimulationError
from cosim.core.settings import parse, setting
from cosim.core.toml_writer import dumps

#: figures that measure the machine, not the experiment: not paired
WALL_CLOCK = {"wall_time_s", "setup_time_s", "real_time_factor", "update_time_median_ms",
              "update_time_p95_ms", "solve_time_median_ms", "solve_time_p95_ms"}
#: bookkeeping entries of metrics.json: not paired
BOOKKEEPING = {"scenario", "version", "seed", "python", "machine", "start_time", "end_time",
               "steps", "completed"}


@dataclass
class TwinSettings:
    """``[procedure.settings]`` of the ``twin`` procedure."""

    set: dict = setting(doc="scenario keys the twin changes, e.g. "
                            "{ \"components.ctrl.parameters.learning_rate\" = 0.0 }")
    label: str = setting("twin", doc="the twin's name: its folder and the suffix of its figures")

    #: settings that are scenario overrides (their paths are shipped: ``cosim.scenario.path_keys``)
    OVERRIDES = ("set",)

    def __post_init__(self):
        if not self.set:
            raise ValueError("'set' must change at least one key")
        if not self.label.isidentifier():
            raise ValueError(f"'label' must be an identifier, got {self.label!r}")


def paired(main: dict[str, Any], twin: dict[str, Any], label: str) -> dict[str, Any]:
    """``{figure}_{label}: twin value`` for every scalar figure both runs report."""
    out = {}
    for key, value in main.items():
        if key in WALL_CLOCK or key in BOOKKEEPING or key not in twin:
            continue
        if isinstance(value, (int, float)) and not isinstance(value, bool) or value is None:
            out[f"{key}_{label}"] = twin[key]
    return out


def run(scenario: dict, scenario_dir: Path, out_dir: Path, seed: int) -> dict:
    """``cosim.procedures`` entry point: the main run and its twin, metrics side by side.
    A failed main run or twin raises cosim.core.errors.SimulationError (the rows are kept)."""
    from cosim.run.scenario_runner import run_scenario  # lazy: pulls pyarrow, numpy

    s = parse(TwinSettings, scenario.get("procedure", {}).get("settings", {}),
              "procedure.settings")
    base = {k: v for k, v in scenario.items() if k != "procedure"}
    out_dir = Path(out_dir)
    main = run_scenario(base, out_dir)
    twin = run_scenario(base, out_dir / s.label, overrides=dict(s.set))
    # run_scenario wrote the procedure-less scenario: put the whole one back (self-describing)
    full = {k: v for k, v in scenario.items() if k != "base_dir"}
    (out_dir / "scenario.toml").write_text(
        "# resolved scenario (twin procedure); paths are absolute\n" + dumps(full))
    for name, result in (("main run", main), (f"twin '{s.label}'", twin)):
        if result.error is not None:
            raise SimulationError(name, float("nan"), str(result.error))
    metrics = dict(main.metrics)
    metrics.update(paired(main.metrics, twin.metrics, s.label))
    metrics[s.label] = {**twin.metrics, "set": dict(s.set)}
    return metrics


#: its settings table (no path-typed keys): ``cosim.scenario.path_keys``
run.Settings = TwinSettings  # type: ignore[attr-defined]
