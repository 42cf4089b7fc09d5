"""Parameter sweeps: the Cartesian product of a scenario's ``[sweep]`` axes, run on dask.distributed.

``[sweep]`` maps axis names to lists:
- a dotted key (``"components.ctrl.parameters.window" = [0.2, 0.4]``) sets that key of the scenario;
- a plain name whose values are tables ``{ label = "pid", set = { "components.ctrl.controller" = "pid", ... } }``
  is a *variant* axis: each value sets several keys at once (a different controller with its own
  parameters and connections) and appears in the table under its label;
- a plain name whose values are scalars is a *variable*: it is a column of the table and is
  substituted where a variant's ``set`` has the string ``"${name}"`` (so a window length reaches
  only the controllers that have a window).
Runs whose resolved overrides are identical are computed once and share their row's figures.
``plot = { kind = "lines", x = "window", y = "regulation_cost", group = "controller" }`` (or a
list of such tables) draws into the sweep directory; the kinds are found through the ``cosim.plots``
entry-point group (``cosim.run.plots`` documents the bundled ``lines`` and ``series``), so a package
adds its own exactly as a bundled one is added.

``plan_sweep`` checks everything on the client first (every combination, every FMU parameter
against its FMU's variables, every plot) and packs each distinct run with the files it names
(``cosim.sweep.shipping``), so the workers need no shared disk; ``run_plan`` runs the jobs and the client
writes each run's directory under the sweep directory from what its worker returns.  ``sweep.csv``
has one row per combination: the axis values, the run directory, whether it completed, its error, then every
scalar of its ``metrics.json``.  A failed run is a row with its error, never a lost sweep.
"""
from __future__ import annotations

import csv
import itertools
import json
import logging
import os
import re
import time as _time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

from cosim.core import registry
from cosim.core.errors import InputError, did_you_mean
from cosim.core.extras import missing_extra
from cosim.core.progress import Bar, phase
from cosim.core.settings import check_table
from cosim.core.toml_writer import dumps
from cosim.run.plots import plot_kind
from cosim.scenario.scenario_file import ScenarioError, load_scenario, parse_override
from cosim.sweep.main_guard import unguarded_call
from cosim.sweep.scheduler_address import LOCAL_DASHBOARD, TLS_OPTIONS, plain_remote, tls_security
from cosim.sweep.shipping import pack, run_job, write_back

if TYPE_CHECKING:
    import pandas as pd

RESERVED = {"plot", "tls", "run_plots"}
_VAR = re.compile(r"^\$\{(\w+)\}$")

_log = logging.getLogger("cosim.sweep")


@dataclass
class SweepSummary:
    """What ``cosim.sweep`` returns: the sweep directory, its ``sweep.csv`` (``table``), the
    number of runs and of failed runs, the wall time (s) and one dict per run (``rows``: the
    swept values, the run's scalar metrics, ``error`` for a failed run)."""

    out_dir: Path
    table: Path
    n_runs: int
    n_failed: int
    wall_time_s: float
    rows: list[dict[str, Any]]

    def to_pandas(self) -> pd.DataFrame:
        """One row per run (the swept values, the run's scalar metrics, its error if any) as a
        pandas DataFrame."""
        import pandas as pd

        return pd.DataFrame(self.rows)


@dataclass
class Axis:
    name: str
    kind: str  # "key", "variant" or "variable"
    values: list[Any]

    def label(self, value) -> Any:
        return value["label"] if self.kind == "variant" else value


def parse_axes(sweep: dict) -> list[Axis]:
    axes = []
    for name, values in sweep.items():
        if name in RESERVED:
            continue
        where = f"sweep.{name}"
        if not isinstance(values, list) or not values:
            raise ScenarioError(f"{where} must be a non-empty list of values")
        if all(isinstance(v, dict) for v in values):
            if "." in name:
                raise ScenarioError(f"{where}: a variant axis (values are tables) needs a plain name, not a dotted key")
            for i, v in enumerate(values):
                unknown = set(v) - {"label", "set"}
                if unknown or "label" not in v or not isinstance(v.get("set", {}), dict):
                    raise ScenarioError(f"{where}[{i}] must be a table with 'label' and 'set'")
            labels = [v["label"] for v in values]
            if len(set(map(str, labels))) != len(labels):
                raise ScenarioError(f"{where}: labels must be unique")
            axes.append(Axis(name, "variant", values))
        elif any(isinstance(v, dict) for v in values):
            raise ScenarioError(f"{where}: mix of tables and scalars")
        else:
            axes.append(Axis(name, "key" if "." in name else "variable", values))
    if not axes:
        raise ScenarioError("[sweep] has no axes")
    return axes


def combinations(axes: list[Axis]) -> list[tuple[dict[str, Any], dict[str, Any]]]:
    """(labels, overrides) per combination of the axes' values."""
    out = []
    for combo in itertools.product(*[a.values for a in axes]):
        labels = {a.name: a.label(v) for a, v in zip(axes, combo)}
        variables = {a.name: v for a, v in zip(axes, combo) if a.kind == "variable"}
        overrides: dict[str, Any] = {}
        for a, v in zip(axes, combo):
            if a.kind == "key":
                overrides[a.name] = v
            elif a.kind == "variant":
                for key, val in v.get("set", {}).items():
                    overrides[key] = _substitute(val, variables, f"sweep.{a.name}")
        out.append((labels, overrides))
    return out


def _substitute(val, variables, where):
    if isinstance(val, str):
        m = _VAR.match(val)
        if m:
            if m.group(1) not in variables:
                raise ScenarioError(f"{where}: '${{{m.group(1)}}}' is not a sweep variable")
            return variables[m.group(1)]
        return val
    if isinstance(val, dict):
        return {k: _substitute(v, variables, where) for k, v in val.items()}
    if isinstance(val, list):
        return [_substitute(v, variables, where) for v in val]
    return val


def _plants_used(scenarios: list[dict]) -> set[str]:
    return {spec["plant"] for sc in scenarios for spec in sc.get("components", {}).values() if "plant" in spec}


def check_fmu_parameters(sc: dict, descriptions: dict[str, set[str]]) -> None:
    """ScenarioError for a parameter an FMU component sets that its FMU does not have (read with
    fmpy from the file, or from the bundled plant's build); ``descriptions`` caches the variable
    names per FMU path for the caller."""
    from fmpy import read_model_description

    from cosim.scenario.build_system import plant_fmu  # lazy: pulls fmpy

    for name, spec in sc.get("components", {}).items():
        if not spec.get("parameters") or not ("fmu" in spec or "plant" in spec):
            continue
        path = spec["fmu"] if "fmu" in spec else str(plant_fmu(spec))
        if path not in descriptions:
            try:
                md = read_model_description(path, validate=False)
            except Exception:  # not an FMU: build_system reports it in the run
                descriptions[path] = set()
                continue
            descriptions[path] = {v.name for v in md.modelVariables}
        known = descriptions[path]
        for key in spec["parameters"]:
            if known and key not in known:
                raise ScenarioError(f"components.{name}.parameters.{key}: the FMU of '{name}' "
                                    f"({Path(path).name}) has no variable '{key}'{did_you_mean(key, known)}")


@dataclass
class SweepPlan:
    """Everything a sweep needs, in memory: the scenario files are not read again after this."""

    name: str
    axes: list[Axis]
    plots: list[tuple[Any, dict]]
    #: per combination: (labels, index of its unique run)
    rows: list[tuple[dict[str, Any], int]]
    #: per unique run: the packed job (resolved scenario with content-addressed files)
    jobs: list[Any]
    #: digest -> bytes of every file the jobs name
    blobs: dict[str, bytes]
    #: per unique run: its resolved scenario as the client sees it (client paths)
    scenarios: list[dict]
    #: ``[sweep] tls``: certificate files of a tls:// scheduler (absolute paths)
    tls: dict[str, str] | None = None


def plan_sweep(path: str | Path, overrides: Sequence[str] = ()) -> SweepPlan:
    """Check a sweep and every combination of it (FMU parameters against the FMUs' variables),
    build the bundled plants once, and pack one job per distinct run."""
    path = Path(path).resolve()
    sc = load_scenario(path, list(overrides))
    if "sweep" not in sc:
        raise ScenarioError(f"{path.name} has no [sweep] table")
    axes = parse_axes(sc["sweep"])
    plots = check_plots(sc["sweep"].get("plot"), [a.name for a in axes])
    base_overrides = dict(parse_override(o) for o in overrides)
    unique: dict[str, int] = {}
    resolved: list[dict] = []
    rows = []
    for labels, ov in combinations(axes):
        merged = {**base_overrides, **ov}
        k = json.dumps(merged, sort_keys=True, default=str)
        if k not in unique:
            unique[k] = len(resolved)
            resolved.append(load_scenario(path, merged))  # every combination checked before any run
        rows.append((labels, unique[k]))
    run_plots = sc["sweep"].get("run_plots", False)
    if not isinstance(run_plots, bool):
        raise ScenarioError(f"sweep.run_plots must be true or false, got {run_plots!r}")
    if not run_plots:  # per-run PNGs off the workers' critical path (seconds a run); the sweep's own plots stay
        for r in resolved:
            r["output"]["plots"] = False
    for name in _plants_used(resolved):  # build FMUs once here: the client checks their variables
        with phase(f"building FMU {name} (or finding it in the cache)"):
            registry.lookup("plant", name)()
    descriptions: dict[str, set[str]] = {}
    for r in resolved:
        check_fmu_parameters(r, descriptions)
    blobs: dict[str, bytes] = {}
    jobs = [pack(r, blobs) for r in resolved]
    return SweepPlan(sc["name"], axes, plots, rows, jobs, blobs, resolved,
                     tls_table(sc["sweep"].get("tls"), path.parent))


def tls_table(tls: Any, base: Path) -> dict[str, str] | None:
    """``[sweep] tls = { ca_file, cert, key }`` checked, its paths resolved against ``base``."""
    if tls is None:
        return None
    if not isinstance(tls, dict):
        raise ScenarioError("sweep.tls must be a table { ca_file, cert, key }")
    check_table(tls, dict.fromkeys(TLS_OPTIONS, str), "sweep.tls")
    return {k: str(base / v) for k, v in tls.items()}


def run_sweep(
    path: str | Path,
    out_dir: str | Path | None = None,
    overrides: Sequence[str] = (),
    scheduler: str | None = None,
    workers: int | None = None,
    quiet: bool = True,
    tls: dict[str, str] | None = None,
) -> SweepSummary:
    """Run every combination of ``path``'s [sweep] and write ``sweep.csv`` (+ plots)."""
    return run_plan(plan_sweep(path, overrides), out_dir, scheduler, workers, quiet, tls)


def run_plan(plan: SweepPlan, out_dir: str | Path | None = None, scheduler: str | None = None,
             workers: int | None = None, quiet: bool = True,
             tls: dict[str, str] | None = None) -> SweepSummary:
    """Run a planned sweep on Dask (a local cluster, or ``scheduler``'s) and write the sweep
    directory: one run directory per distinct run (written by the client from what the worker
    returns), ``sweep.csv``, ``sweep.json`` and the plots.  ``tls``: the certificate files of a
    ``tls://`` scheduler (``ca_file``, ``cert``, ``key``; each given one replaces the plan's
    ``[sweep] tls`` entry)."""
    given = {k: v for k, v in (tls or {}).items() if v}
    security = tls_security(scheduler, {**(plan.tls or {}), **given})  # before anything is written

    out = Path(out_dir) if out_dir else Path("results") / f"{plan.name}_sweep"
    out.mkdir(parents=True, exist_ok=True)
    run_dirs = [out / f"run_{i:03d}" for i in range(len(plan.jobs))]
    wall0 = _time.perf_counter()

    def done(i: int, res: dict) -> None:
        write_back(res.pop("files", {}), run_dirs[i])
        if (run_dirs[i] / "scenario.toml").is_file():  # the worker's copy names its own cache paths
            write_scenario(plan.scenarios[i], run_dirs[i] / "scenario.toml")

    results = _execute(plan, scheduler, workers, quiet, done, security)
    rows = []
    for labels, i in plan.rows:
        res = results[i]
        row = {**labels, "run_dir": os.path.relpath(run_dirs[i], out), "completed": res["error"] is None,
               "error": res["error"] or ""}
        for mk, mv in res["metrics"].items():
            if isinstance(mv, (int, float, bool)) and mk not in row:
                row[mk] = mv
        rows.append(row)
    wall = _time.perf_counter() - wall0
    table = _write_table(out / "sweep.csv", rows)
    (out / "sweep.json").write_text(json.dumps({"wall_time_s": wall, "runs": len(plan.jobs), "rows": len(rows),
                                                "scheduler": scheduler or "local"}, indent=2) + "\n")
    draw_plots(plan.plots, rows, out)
    n_failed = sum(1 for r in rows if not r["completed"])
    return SweepSummary(out, table, len(rows), n_failed, wall, rows)


def write_scenario(sc: dict, path: Path) -> None:
    """The resolved scenario (client paths) as a run directory's ``scenario.toml``."""
    from cosim.run.scenario_runner import package_version  # lazy: pulls pyarrow

    text = f"# resolved scenario, written by cosim {package_version()}; paths are absolute\n"
    path.write_text(text + dumps({k: v for k, v in sc.items() if k != "base_dir"}))


def _write_table(table: Path, rows: list[dict]) -> Path:
    columns: list[str] = []
    for r in rows:
        for c in r:
            if c not in columns:
                columns.append(c)
    with open(table, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=columns)
        w.writeheader()
        for r in rows:
            w.writerow(r)
    return table


def _distributed():
    """``dask.distributed`` (InputError naming the extra when it is not installed)."""
    try:
        import dask.distributed
    except ModuleNotFoundError as exc:
        if missing_extra(exc) is None:
            raise
        raise InputError(missing_extra(exc)) from None
    return dask.distributed


def _connect(distributed, plan: SweepPlan, scheduler: str | None, workers: int | None, security):
    """(client, local cluster or None): the named scheduler's client, else a local cluster's."""
    if scheduler:
        warning = plain_remote(scheduler)
        if warning:
            _log.warning("%s", warning)
        return distributed.Client(scheduler, security=security), None

    where = unguarded_call()
    if where is not None:  # every spawned worker would import the script and sweep again
        raise InputError(f"cosim.sweep is called at the top level of {where}: put the call "
                         "under `if __name__ == \"__main__\":` (the local cluster's worker "
                         "processes import the script again)")
    n = max(1, min(workers or os.cpu_count() or 1, len(plan.jobs)))
    with phase(f"starting a local Dask cluster ({n} worker{'s' if n > 1 else ''})"):
        cluster = distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                           dashboard_address=LOCAL_DASHBOARD, silence_logs=50)
        return distributed.Client(cluster), cluster


def _gather(distributed, client, plan: SweepPlan, quiet: bool, done) -> dict[int, dict]:
    """Submit every job (its files scattered once per digest); run index -> result, each passed
    to ``done(i, result)`` as it arrives (a failure is said at once unless quiet)."""
    scattered = {d: client.scatter(data, hash=True) for d, data in plan.blobs.items()}
    futures = {}
    for i, job in enumerate(plan.jobs):
        digests = tuple(job.files)
        fut = client.submit(run_job, job, *[scattered[d] for d in digests], digests=digests,
                            key=f"cosim-run-{i}-{os.getpid()}-{_time.time_ns()}", pure=False)
        futures[fut] = i
    results: dict[int, dict] = {}
    bar = None if quiet else Bar(plan.name, len(plan.jobs), "runs").begin()
    for n_done, fut in enumerate(distributed.as_completed(futures), 1):
        i = futures[fut]
        try:
            results[i] = fut.result()
        except Exception as exc:  # worker died
            results[i] = {"metrics": {}, "error": f"worker failed: {exc}"}
        done(i, results[i])
        if bar is not None:
            if results[i]["error"]:  # a failure is said at once, on its own line
                bar.close()
                _log.warning("run_%03d failed: %s", i, results[i]["error"])
            bar.update(n_done)
    if bar is not None:
        bar.close()
    return results


def _execute(plan: SweepPlan, scheduler: str | None, workers: int | None, quiet: bool, done,
             security=None) -> dict[int, dict]:
    """Submit every job (its files scattered once per digest) and gather the results."""
    distributed = _distributed()
    client, cluster = _connect(distributed, plan, scheduler, workers, security)
    try:
        return _gather(distributed, client, plan, quiet, done)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def check_plots(plots: dict | list | None, axes: list[str]) -> list[tuple[Any, dict]]:
    """(plot function, spec) per ``[sweep] plot`` table, each checked before anything runs."""
    specs = [] if not plots else (plots if isinstance(plots, list) else [plots])
    out = []
    for i, spec in enumerate(specs):
        where = f"sweep.plot[{i}]" if isinstance(plots, list) else "sweep.plot"
        if not isinstance(spec, dict):
            raise ScenarioError(f"{where} must be a table")
        try:
            fn = registry.lookup("plot", plot_kind(spec))
        except registry.UnknownNameError as exc:
            raise ScenarioError(f"{where}.kind: {exc}") from None
        check = getattr(fn, "check", None)
        try:
            if check is not None:
                check(spec, axes, where)
        except InputError as exc:
            raise ScenarioError(str(exc)) from None
        out.append((fn, spec))
    return out


def draw_plots(plots: list[tuple[Any, dict]], rows: list[dict], out: Path) -> list[Path]:
    """Draw every checked sweep plot into the sweep directory ``out``."""
    return [fn(rows, spec, out) for fn, spec in plots]
