"""One run of a scenario, end to end: load -> build -> master -> results directory.

Promise: ``run_scenario(path, out_dir, overrides)`` leaves a self-describing directory:
``results.csv`` (streamed during the run), ``scenario.toml`` (the resolved scenario),
``metrics.json`` (package version, seed, wall time, real-time factor, time in each component, the
scenario's own figures, each component's figures) and ``plots/*.png``.  It returns a ``RunResult``;
a failed simulation is a result with ``error`` set (its rows and metrics are still written), while a
mistake in the scenario raises ``ScenarioError`` before anything runs.
"""
from __future__ import annotations

import json
import math
import platform
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cosim.master import Master, SimulationError
from cosim.metrics import MetricSpecError, compute, validate
from cosim.observers import Progress, Recorder
from cosim.scenario import ScenarioError, build_system, load_scenario, scenario_from_dict
from cosim.tomlwrite import dumps


@dataclass
class RunResult:
    out_dir: Path
    metrics: dict[str, Any]
    error: str | None = None
    series: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.error is None


def package_version() -> str:
    try:
        from importlib.metadata import version

        return version("cosim-adaptive")
    except Exception:
        return "unknown"


def machine_description() -> str:
    """CPU model and core count, e.g. 'Intel(R) Xeon(R) ... (2 cores, x86_64)'."""
    import os

    model = platform.processor() or platform.machine()
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model} ({os.cpu_count()} cores, {platform.machine()})"


def default_out_dir(scenario: dict) -> Path:
    return Path("results") / scenario["name"]


def run_scenario(
    scenario: str | Path | dict,
    out_dir: str | Path | None = None,
    overrides: list[str] | dict[str, Any] = (),
    quiet: bool = True,
    plots: bool | None = None,
    base_dir: str | Path | None = None,
) -> RunResult:
    """Run a scenario file (or an already loaded dict) and write its results directory."""
    if isinstance(scenario, dict):
        if "base_dir" in scenario and not overrides:
            sc = scenario
        else:
            raw = {k: v for k, v in scenario.items() if k != "base_dir"}
            base = Path(base_dir or scenario.get("base_dir", "."))
            sc = scenario_from_dict(raw, base, overrides, default_name=scenario.get("name", "scenario"))
    else:
        sc = load_scenario(scenario, overrides)
    out = Path(out_dir) if out_dir is not None else default_out_dir(sc)
    out.mkdir(parents=True, exist_ok=True)
    _write_scenario(sc, out / "scenario.toml")

    if "procedure" in sc:
        return _run_procedure(sc, out, quiet)

    system = build_system(sc)
    for comp in system.components.values():
        comp.run_dir = out
    recorder = Recorder(out / "results.csv", system.recorded)
    try:
        validate(sc["metrics"], recorder.columns)
        for v in sc["output"].get("plot_variables", []):
            if v not in recorder.columns:
                raise MetricSpecError(f"output.plot_variables: '{v}' is not recorded (add it to output.variables)")
    except MetricSpecError as exc:
        for c in system.components.values():
            c.terminate()
        raise ScenarioError(str(exc)) from None
    observers: list[Any] = [recorder]
    if not quiet:
        observers.append(Progress(sc["name"]))
    sim = sc["simulation"]
    try:
        master = Master(
            system.components,
            system.connections,
            step=sim["step"],
            stop_time=sim["stop_time"],
            start_time=sim["start_time"],
            algorithm=sim["algorithm"],
            events=system.events,
            observers=observers,
        )
    except ValueError as exc:  # algebraic loop, bad times
        for c in system.components.values():
            c.terminate()
        raise ScenarioError(str(exc)) from None
    summary = master.run()
    if summary.error is not None and summary.error.phase == "setup" and summary.error.bad_input:
        # a component refused its settings while it was being set up: the user's mistake
        raise ScenarioError(f"components.{summary.error.component}: {summary.error.reason}")
    series = recorder.series()

    metrics: dict[str, Any] = {
        "scenario": sc["name"],
        "version": package_version(),
        "seed": sc["seed"],
        "python": platform.python_version(),
        "machine": machine_description(),
        "start_time": summary.start_time,
        "end_time": summary.end_time,
        "steps": summary.steps,
        "wall_time_s": summary.wall_time_s,
        "setup_time_s": summary.setup_time_s,
        "real_time_factor": summary.real_time_factor,
        "component_wall_time_s": summary.component_wall_time_s,
        "completed": summary.error is None,
    }
    if summary.error is not None:
        metrics["error"] = str(summary.error)
    if summary.terminated:  # an FMU ended the run on purpose: complete up to end_time
        metrics["terminated"] = summary.terminated
    metrics.update(compute(sc["metrics"], series) if series["time"].size else {})
    for name, comp in system.components.items():
        try:
            cm = comp.metrics()
        except Exception as exc:  # a component's own figures must not lose the run
            cm = {"metrics_error": str(exc)}
        if cm:
            metrics[name] = cm
            for k, v in cm.items():  # scalars also at top level, where sweeps and regressions look
                if isinstance(v, (int, float, bool, str)):
                    metrics.setdefault(k, v)
    write_metrics(out / "metrics.json", metrics)

    want_plots = sc["output"]["plots"] if plots is None else plots
    if want_plots and series["time"].size > 1:
        from cosim.plots import plot_series

        plot_series(series, out / "plots", sc["output"].get("plot_variables"), title=sc["name"])
    return RunResult(out, metrics, None if summary.error is None else str(summary.error), series)


def _run_procedure(sc: dict, out: Path, quiet: bool = True) -> RunResult:
    """A registered procedure drives the master itself; what it prints goes to the terminal, or
    with ``quiet`` to ``procedure.log`` in the results directory."""
    import contextlib

    from cosim import registry

    proc = sc["procedure"]
    try:
        fn = registry.lookup("procedure", proc["name"])
    except registry.UnknownNameError as exc:
        raise ScenarioError(f"procedure.name: {exc}") from None
    wall0 = _time.perf_counter()
    error = None
    with contextlib.ExitStack() as stack:
        if quiet:
            log = stack.enter_context(open(out / "procedure.log", "w"))
            stack.enter_context(contextlib.redirect_stdout(log))
        try:
            metrics = dict(fn(sc, Path(sc["base_dir"]), out, sc["seed"]))
        except ScenarioError:
            raise
        except SimulationError as exc:
            metrics, error = {}, str(exc)
    metrics.setdefault("scenario", sc["name"])
    metrics.setdefault("version", package_version())
    metrics.setdefault("seed", sc["seed"])
    metrics["wall_time_s"] = _time.perf_counter() - wall0
    metrics["completed"] = error is None
    if error:
        metrics["error"] = error
    write_metrics(out / "metrics.json", metrics)
    return RunResult(out, metrics, error)


def write_metrics(path: Path, metrics: dict) -> None:
    def clean(v):
        if isinstance(v, float) and not math.isfinite(v):
            return None if math.isnan(v) else ("inf" if v > 0 else "-inf")
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        if hasattr(v, "item") and callable(v.item):
            try:
                return clean(v.item())
            except (ValueError, TypeError):
                return clean(v.tolist())
        if hasattr(v, "tolist"):
            return clean(v.tolist())
        return v

    path.write_text(json.dumps(clean(metrics), indent=2, sort_keys=False) + "\n")


def _write_scenario(sc: dict, path: Path) -> None:
    data = {k: v for k, v in sc.items() if k != "base_dir"}
    text = f"# resolved scenario, written by cosim {package_version()}; paths are absolute\n"
    path.write_text(text + dumps(data))
