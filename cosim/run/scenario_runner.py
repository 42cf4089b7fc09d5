"""One run of a scenario, end to end: load -> build -> execution -> results directory.

Promise: ``run_scenario(path, out_dir, overrides)`` leaves a self-describing directory:
``results.csv`` (streamed during the run), ``scenario.toml`` (the resolved scenario),
``metrics.json`` (package version, seed, wall time, real-time factor, time in each component, the
scenario's own figures, each component's figures) and ``plots/*.png``.  It returns a ``RunResult``;
a failed simulation is a result with ``error`` set (its rows and metrics are still written), while a
mistake in the scenario raises an ``InputError`` before anything runs.
"""
from __future__ import annotations

import contextlib
import functools
import json
import logging
import math
import os
import platform
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, Sequence

if TYPE_CHECKING:
    import pandas as pd

from cosim.core import registry
from cosim.core.errors import CosimError, DiskFull, InputError, Interrupted, SimulationError
from cosim.core.extras import missing_extra
from cosim.core.toml_writer import dumps
from cosim.core.units import column_units
from cosim.master.execution import Execution, RunSummary
from cosim.master.isolation import isolate
from cosim.master.observers import Progress, Recorder, Timing
from cosim.master.result_files import write_formats
from cosim.master.step_control import StepControl
from cosim.run.metrics import MetricSpecError, compute, validate
from cosim.run.outdir import SCENARIO_MARK, claim
from cosim.run.plots import plot_series
from cosim.scenario.scenario_file import load_scenario, scenario_from_dict

log = logging.getLogger("cosim")


@dataclass
class RunResult:
    """What one run left: its directory, its figures, and why it failed (None when it did not)."""

    out_dir: Path
    metrics: dict[str, Any]
    #: the failure as one line (component, time, reason), None for a completed run
    error: str | None = None
    #: recorded columns ("time", "component.variable") -> 1-D arrays of the rows
    series: dict = field(default_factory=dict)
    #: exit code of ``cosim run`` for this result (0, 1 a failed simulation, 130/143 interrupted)
    exit_code: int = 0

    @property
    def ok(self) -> bool:
        """True for a run that completed (``error`` is None)."""
        return self.error is None

    @property
    def paths(self) -> dict[str, Path]:
        """The files of the results directory that exist: results, metrics, scenario, plots,
        parquet, mat."""
        names = {"results": "results.csv", "metrics": "metrics.json", "scenario": "scenario.toml",
                 "plots": "plots", "parquet": "results.parquet", "mat": "results.mat"}
        return {k: self.out_dir / v for k, v in names.items() if (self.out_dir / v).exists()}

    def to_pandas(self) -> pd.DataFrame:
        """The recorded rows as a pandas DataFrame indexed by "time" (s), one column per
        recorded variable ("component.variable")."""
        import pandas as pd

        frame = pd.DataFrame({k: v for k, v in self.series.items()})
        return frame.set_index("time") if "time" in frame else frame


@functools.cache
def package_version() -> str:
    """This package's installed version (read once: the metadata file is parsed on each call)."""
    try:
        from importlib.metadata import version

        return version("cosim-adaptive")
    except Exception:
        return "unknown"


@functools.cache
def machine_description() -> str:
    """CPU model and core count, e.g. 'Intel(R) Xeon(R) ... (2 cores, x86_64)' (read once)."""
    import os

    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{model} ({os.cpu_count()} cores, {platform.machine()})"


def default_out_dir(scenario: dict) -> Path:
    return Path("results") / scenario["name"]


def load(scenario: str | Path | dict, overrides=(), base_dir: str | Path | None = None) -> dict:
    """A validated scenario dict from a file or from a dict (paths relative to ``base_dir``)."""
    if not isinstance(scenario, dict):
        return load_scenario(scenario, overrides)
    if "base_dir" in scenario and not overrides:
        return scenario
    raw = {k: v for k, v in scenario.items() if k != "base_dir"}
    base = Path(base_dir or scenario.get("base_dir", "."))
    return scenario_from_dict(raw, base, overrides, default_name=scenario.get("name", "scenario"))


def run_scenario(
    scenario: str | Path | dict,
    out_dir: str | Path | None = None,
    overrides: Sequence[str] | Mapping[str, Any] = (),
    quiet: bool = True,
    plots: bool | None = None,
    base_dir: str | Path | None = None,
    force: bool | None = None,
    force_option: str = "--force",
) -> RunResult:
    """Run a scenario file (or an already loaded dict) and write its results directory.

    The directory is locked for the run; ``force`` says what to do with one that is not empty
    (``cosim.run.outdir.claim``: None takes it as it is, False refuses an earlier run or other files,
    True replaces an earlier run; ``force_option``: how messages name the choice)."""
    wall0 = _time.perf_counter()
    sc = load(scenario, overrides, base_dir)
    out = Path(out_dir) if out_dir is not None else default_out_dir(sc)
    if "procedure" in sc:
        with claim(out, force, force_option):
            _write_scenario(sc, out / "scenario.toml")
            return _run_procedure(sc, out)
    try:
        execution, recorder, timing = _prepare(sc, out, quiet)  # bad input never touches ``out``
    except ModuleNotFoundError as exc:
        if missing_extra(exc) is None:
            raise
        raise InputError(missing_extra(exc)) from None
    timing.build_time_s = _time.perf_counter() - wall0
    try:
        with claim(out, force, force_option):
            _write_scenario(sc, out / "scenario.toml")
            summary = execution.run()
            return _report(sc, out, summary, execution, recorder, timing, plots)
    finally:
        for c in execution.components.values():  # also when the directory was refused
            c.terminate()


def _report(sc: dict, out: Path, summary: RunSummary, execution: Execution, recorder: Recorder,
            timing: Timing, plots: bool | None) -> RunResult:
    """metrics.json, the other result formats and the plots of a finished (or failed) run; its
    RunResult.  On a full disk the metrics go into the bytes reserved for them and the rest is
    skipped with a note."""
    series = recorder.series()
    t_out = _time.perf_counter()
    metrics = _run_metrics(sc, summary, timing)
    _add_figures(metrics, sc, series, execution.components)
    want_plots = sc["output"]["plots"] if plots is None else plots
    _write_units(out, execution, series)
    err: Any = summary.error
    if not isinstance(err, DiskFull):
        err = _formats(sc, out, series, execution, summary) or err
    if isinstance(err, DiskFull) and want_plots:
        metrics["plots_skipped"] = "the results directory is full"
    metrics["output_time_s"] = _time.perf_counter() - t_out
    try:
        write_metrics(out / "metrics.json", metrics)
    except OSError as exc:  # a full disk: the short record fits in the file's reserved bytes
        err = err or (DiskFull(out / "metrics.json", summary.end_time, exc) if DiskFull.is_full(exc)
                      else SimulationError("results", summary.end_time, f"cannot write metrics.json: {exc}"))
        if want_plots:
            metrics["plots_skipped"] = "the results directory is full"
        metrics.update(completed=False, error=str(err))
        write_short_metrics(out / "metrics.json", metrics)
    if "plots_skipped" in metrics:
        err = f"{err}; plots skipped"
    elif want_plots and series["time"].size > 1:
        failed = _plots(sc, out, series, execution, summary)
        if failed:
            err = failed
        else:
            metrics["output_time_s"] = _time.perf_counter() - t_out    # the plots included
            with contextlib.suppress(OSError):  # the earlier metrics.json stays whole
                write_metrics(out / "metrics.json", metrics)
    code = 0 if err is None else getattr(summary.error, "exit_code", DiskFull.exit_code)
    return RunResult(out, metrics, None if err is None else str(err), series, code)


def _formats(sc: dict, out: Path, series: dict, execution: Execution,
             summary: RunSummary) -> DiskFull | None:
    """Write the result formats besides CSV (``output.format``); a DiskFull when no room."""
    formats = sc["output"].get("format", ["csv"])
    if not set(formats) - {"csv"}:
        return None

    try:
        write_formats(formats, series, out, column_units(execution.components, series))
    except OSError as exc:
        if not DiskFull.is_full(exc):
            raise
        return DiskFull(out / "results.*", summary.end_time, exc)
    return None


def _write_units(out: Path, execution: Execution, series: dict) -> None:
    """``units.json``: the unit of each recorded column whose unit is declared (read by
    ``cosim report``); skipped on a full disk (the run's own writes report it)."""
    with contextlib.suppress(OSError):
        (out / "units.json").write_text(json.dumps(
            {"time": "s", **column_units(execution.components, series)}, indent=1) + "\n")


def _plots(sc: dict, out: Path, series: dict, execution: Execution, summary: RunSummary) -> str | None:
    """Draw the plots; the failure as one line when the disk is full (None when drawn)."""
    try:
        plot_series(series, out / "plots", sc["output"].get("plot_variables"), title=sc["name"],
                    units=column_units(execution.components, series))
    except OSError as exc:
        if not DiskFull.is_full(exc):
            raise
        return f"{DiskFull(out / 'plots', summary.end_time, exc)}; plots skipped"
    return None


def _prepare(sc: dict, out: Path, quiet: bool) -> tuple[Execution, Recorder, Timing]:
    """Build the system and its execution with a recorder (and a progress bar unless quiet)."""
    from cosim.scenario.build_system import build_system  # lazy: pulls fmpy

    system = build_system(sc)
    for comp in system.components.values():
        comp.run_dir = out
    try:
        isolate(system.components, sc)
    except InputError:
        for c in system.components.values():
            c.terminate()
        raise
    recorder, timing = Recorder(out / "results.csv", system.recorded), Timing()
    observers: list[Any] = [recorder, timing] + ([] if quiet else [Progress(sc["name"])])
    sim = sc["simulation"]
    try:
        validate(sc["metrics"], recorder.columns)
        for v in sc["output"].get("plot_variables", []):
            if v not in recorder.columns:
                raise MetricSpecError(f"output.plot_variables: '{v}' is not recorded (add it to output.variables)")
        execution = Execution(system.components, system.connections, step=sim["step"],
                              stop_time=sim["stop_time"], start_time=sim["start_time"],
                              algorithm=sim["algorithm"], events=system.events, observers=observers,
                              rollback=sim.get("rollback", False),
                              component_timing=sim.get("component_timing", False),
                              step_control=StepControl.parse(sim["step_control"]) if "step_control" in sim else None,
                              extrapolation=sim.get("extrapolation", 0))
    except (MetricSpecError, InputError) as exc:  # algebraic loop, bad times, bad metric
        for c in system.components.values():
            c.terminate()
        raise InputError(str(exc)) from None
    return execution, recorder, timing


def _run_metrics(sc: dict, summary: RunSummary, timing: Timing) -> dict[str, Any]:
    """The figures every run reports about itself."""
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
        "build_time_s": timing.build_time_s,
        "setup_time_s": summary.setup_time_s,
        "stepping_time_s": summary.stepping_time_s,
        "teardown_time_s": summary.teardown_time_s,
        "real_time_factor": summary.real_time_factor,
        "completed": summary.error is None,
    }
    if summary.component_wall_time_s:  # simulation.component_timing = true
        metrics["component_wall_time_s"] = summary.component_wall_time_s
    if summary.step_control:  # simulation.step_control
        metrics["step_control"] = summary.step_control
    metrics.update(timing.figures())
    if summary.error is not None:
        metrics["error"] = str(summary.error)
    if summary.terminated:  # an FMU ended the run on purpose: complete up to end_time
        metrics["terminated"] = summary.terminated
    if isinstance(summary.error, Interrupted):
        metrics["interrupted"] = True
    return metrics


def _add_figures(metrics: dict, sc: dict, series: dict, components: dict) -> None:
    """Add the scenario's own metrics and each component's figures (scalars also at top level,
    where sweeps and regressions look, unless the name is taken)."""
    metrics.update(compute(sc["metrics"], series) if series["time"].size else {})
    for name, comp in components.items():
        try:
            cm = comp.metrics()
        except Exception as exc:  # a component's own figures must not lose the run
            cm = {"metrics_error": str(exc)}
        if cm:
            metrics[name] = cm
            for k, v in cm.items():
                if isinstance(v, (int, float, bool, str)):
                    metrics.setdefault(k, v)


def _run_procedure(sc: dict, out: Path) -> RunResult:
    """A registered procedure drives the execution itself (its messages go to the "cosim" log)."""
    proc = sc["procedure"]
    try:
        fn = registry.lookup("procedure", proc["name"])
    except registry.UnknownNameError as exc:
        raise InputError(f"procedure.name: {exc}") from None
    wall0 = _time.perf_counter()
    error: CosimError | None = None
    try:
        metrics = dict(fn(sc, Path(sc["base_dir"]), out, sc["seed"]))
    except SimulationError as exc:  # also an interrupt (Interrupted: exit 130/143)
        metrics, error = {}, exc
        if isinstance(exc, Interrupted):
            metrics["interrupted"] = True
    metrics.setdefault("scenario", sc["name"])
    metrics.setdefault("version", package_version())
    metrics.setdefault("seed", sc["seed"])
    metrics["wall_time_s"] = _time.perf_counter() - wall0
    metrics["completed"] = error is None
    if error:
        metrics["error"] = str(error)
    write_metrics(out / "metrics.json", metrics)
    return RunResult(out, metrics, None if error is None else str(error), {},
                     0 if error is None else error.exit_code)


def _clean(v):
    """A JSON-safe copy: NaN -> null, inf -> "inf", numpy scalars and arrays -> Python."""
    if isinstance(v, float) and not math.isfinite(v):
        return None if math.isnan(v) else ("inf" if v > 0 else "-inf")
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    if hasattr(v, "item") and callable(v.item):
        try:
            return _clean(v.item())
        except (ValueError, TypeError):
            return _clean(v.tolist())
    if hasattr(v, "tolist"):
        return _clean(v.tolist())
    return v


#: bytes of metrics.json reserved when a run starts: room for ``write_short_metrics`` on a
#: full disk (a file rewritten in place, within its size, needs no new blocks)
RESERVED_METRICS_BYTES = 4096


def write_metrics(path: Path, metrics: dict) -> None:
    """metrics.json, whole: written beside it and renamed over it (an OSError leaves the
    earlier file as it was)."""
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        tmp.write_text(json.dumps(_clean(metrics), indent=2, sort_keys=False) + "\n")
        os.replace(tmp, path)
    except OSError:
        tmp.unlink(missing_ok=True)
        raise


def write_short_metrics(path: Path, metrics: dict) -> None:
    """The figures that say how a run ended, written in place into the bytes ``reserve_metrics``
    kept (padded with spaces, which JSON allows), so that they fit on a full disk."""
    keys = ("scenario", "version", "seed", "start_time", "end_time", "steps", "completed",
            "error", "interrupted", "plots_skipped")
    short = {k: (v[:1000] if isinstance(v, str) else v) for k, v in metrics.items() if k in keys}
    text = json.dumps(_clean(short), indent=1).encode() + b"\n"
    try:
        with open(path, "r+b") as fh:
            size = fh.seek(0, os.SEEK_END)
            fh.seek(0)
            fh.write(text.ljust(size, b" "))
    except OSError:
        pass


def reserve_metrics(path: Path, name: str) -> None:
    """metrics.json of a run that has not finished (``"completed": false``), padded to
    ``RESERVED_METRICS_BYTES``: what a run killed at any moment leaves, and the room its
    ending is written into on a full disk."""
    text = json.dumps({"scenario": name, "completed": False,
                       "error": "the run did not finish"}, indent=1).encode()
    try:
        path.write_bytes(text + b"\n" + b" " * (RESERVED_METRICS_BYTES - len(text) - 2) + b"\n")
    except OSError as exc:
        if DiskFull.is_full(exc):
            raise DiskFull(path, float("nan"), exc) from None
        raise InputError(f"cannot write the results directory {path.parent}: {exc}") from None


def _write_scenario(sc: dict, path: Path) -> None:
    data = {k: v for k, v in sc.items() if k != "base_dir"}
    text = f"{SCENARIO_MARK} {package_version()}; paths are absolute\n"
    try:
        path.write_text(text + dumps(data))
    except OSError as exc:
        if DiskFull.is_full(exc):
            raise DiskFull(path, float(sc.get("simulation", {}).get("start_time", 0.0)), exc) from None
        raise InputError(f"cannot write the results directory {path.parent}: {exc}") from None
    reserve_metrics(path.parent / "metrics.json", sc["name"])
