"""Parameter sweeps: the Cartesian product of a scenario's ``[sweep]`` axes, run on dask.distributed.

``[sweep]`` maps axis names to lists:
- a dotted key (``"components.ctrl.parameters.window" = [0.2, 0.4]``) sets that key of the scenario;
- a plain name whose values are tables ``{ label = "pi", set = { "components.ctrl.controller" = "turbine_pi", ... } }``
  is a *variant* axis: each value sets several keys at once (a different controller with its own
  parameters and connections) and appears in the table under its label;
- a plain name whose values are scalars is a *variable*: it is a column of the table and is
  substituted where a variant's ``set`` has the string ``"${name}"`` (so a window length reaches
  only the controllers that have a window).
Runs whose resolved overrides are identical are computed once and share their row's figures.
``plot = { x = "window", y = "regulation_cost", group = "controller" }`` (or a list of such) draws
``y`` against ``x`` with one line per ``group`` into the sweep directory;
``plot = { signal = "plant.rotor_speed", reference = 1.267, group = "controller", overlay = "wind.wind_speed" }``
draws a recorded signal against time, one line per run (labelled by ``group``), normalised by
``reference`` (signal / reference) when given, with ``overlay`` on a second axis (the paper's Fig. 2).

Each run writes its own results directory under the sweep directory; ``sweep.csv`` has one row per
combination: the axis values, the run directory, whether it completed, its error, then every
scalar of its ``metrics.json``.  A failed run is a row with its error, never a lost sweep.
"""
from __future__ import annotations

import csv
import itertools
import json
import math
import os
import re
import time as _time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cosim.scenario import ScenarioError, load_scenario, parse_override

RESERVED = {"plot"}
_VAR = re.compile(r"^\$\{(\w+)\}$")


@dataclass
class SweepSummary:
    out_dir: Path
    table: Path
    n_runs: int
    n_failed: int
    wall_time_s: float
    rows: list[dict[str, Any]]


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


def _run_one(scenario_path: str, overrides: dict, out_dir: str) -> dict:
    """One sweep run (executes on a Dask worker).  Never raises: errors become the row's error."""
    import traceback

    from cosim.runner import run_scenario

    try:
        res = run_scenario(scenario_path, out_dir, overrides, quiet=True)
        return {"metrics": res.metrics, "error": res.error}
    except ScenarioError as exc:
        return {"metrics": {}, "error": f"bad scenario: {exc}"}
    except Exception as exc:  # a bug in a component must not lose the sweep
        return {"metrics": {}, "error": f"{type(exc).__name__}: {exc}", "traceback": traceback.format_exc()}


def _plants_used(sc: dict, overrides_list: list[dict]) -> set[str]:
    names = {spec["plant"] for spec in sc.get("components", {}).values() if "plant" in spec}
    for ov in overrides_list:
        for k, v in ov.items():
            if k.endswith(".plant") and isinstance(v, str):
                names.add(v)
            if isinstance(v, dict) and "plant" in v:
                names.add(v["plant"])
    return names


def run_sweep(
    path: str | Path,
    out_dir: str | Path | None = None,
    overrides: list[str] = (),
    scheduler: str | None = None,
    workers: int | None = None,
    quiet: bool = True,
) -> SweepSummary:
    """Run every combination of ``path``'s [sweep] and write ``sweep.csv`` (+ plots)."""
    from cosim import registry

    path = Path(path).resolve()
    sc = load_scenario(path, overrides)
    if "sweep" not in sc:
        raise ScenarioError(f"{path.name} has no [sweep] table")
    axes = parse_axes(sc["sweep"])
    plots = sc["sweep"].get("plot")
    plot_specs = [] if not plots else (plots if isinstance(plots, list) else [plots])
    for i, spec in enumerate(plot_specs):
        where = f"sweep.plot[{i}]" if isinstance(plots, list) else "sweep.plot"
        if not isinstance(spec, dict):
            raise ScenarioError(f"{where} must be a table")
        if "signal" in spec:
            if not isinstance(spec["signal"], str):
                raise ScenarioError(f"{where}.signal must be a 'component.variable' string")
        elif not spec.get("x") or not spec.get("y"):
            raise ScenarioError(f"{where} needs 'x' and 'y' (or 'signal' for a time-series plot)")
        elif spec["x"] not in {a.name for a in axes}:
            raise ScenarioError(f"{where}.x = '{spec['x']}' is not a sweep axis ({', '.join(a.name for a in axes)})")
        if spec.get("group") and spec["group"] not in {a.name for a in axes}:
            raise ScenarioError(f"{where}.group = '{spec['group']}' is not a sweep axis")
    combos = combinations(axes)
    base_overrides = dict(parse_override(o) for o in overrides)
    for _, ov in combos:  # validate every combination before anything runs
        load_scenario(path, {**base_overrides, **ov})
    out = Path(out_dir) if out_dir else Path("results") / f"{sc['name']}_sweep"
    out.mkdir(parents=True, exist_ok=True)
    for name in _plants_used(sc, [ov for _, ov in combos]):  # build FMUs once, before workers race
        registry.lookup("plant", name)()

    unique: dict[str, tuple[dict, str]] = {}
    keys = []
    for i, (labels, ov) in enumerate(combos):
        k = json.dumps({**base_overrides, **ov}, sort_keys=True, default=str)
        if k not in unique:
            unique[k] = ({**base_overrides, **ov}, str(out / f"run_{len(unique):03d}"))
        keys.append(k)

    wall0 = _time.perf_counter()
    results = _execute(str(path), unique, scheduler, workers, quiet)
    rows = []
    for (labels, _), k in zip(combos, keys):
        res = results[k]
        m = res["metrics"]
        row = {**labels, "run_dir": os.path.relpath(unique[k][1], out), "completed": res["error"] is None,
               "error": res["error"] or ""}
        for mk, mv in m.items():
            if isinstance(mv, (int, float, bool)) and mk not in row:
                row[mk] = mv
        rows.append(row)
    wall = _time.perf_counter() - wall0

    table = out / "sweep.csv"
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
    (out / "sweep.json").write_text(json.dumps({"wall_time_s": wall, "runs": len(unique), "rows": len(rows),
                                                "scheduler": scheduler or "local"}, indent=2) + "\n")
    for spec in plot_specs:
        _plot(rows, spec, out)
    n_failed = sum(1 for r in rows if not r["completed"])
    return SweepSummary(out, table, len(rows), n_failed, wall, rows)


def _execute(path: str, unique: dict, scheduler: str | None, workers: int | None, quiet: bool) -> dict:
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        n = workers or os.cpu_count() or 1
        n = max(1, min(n, len(unique)))
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=":0", silence_logs=50)
        client = Client(cluster)
    try:
        futures = {client.submit(_run_one, path, ov, d, key=f"cosim-run-{i}-{os.getpid()}-{_time.time_ns()}", pure=False): k
                   for i, (k, (ov, d)) in enumerate(unique.items())}
        results = {}
        done = 0
        for fut in as_completed(futures):
            k = futures[fut]
            try:
                results[k] = fut.result()
            except Exception as exc:  # worker died
                results[k] = {"metrics": {}, "error": f"worker failed: {exc}"}
            done += 1
            if not quiet:
                err = results[k]["error"]
                print(f"[{done}/{len(unique)}] {unique[k][1]}: {'FAILED ' + err if err else 'ok'}", flush=True)
        return results
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _plot(rows: list[dict], spec: dict, out: Path) -> Path | None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if "signal" in spec:
        return _plot_series(rows, spec, out, plt)
    x, y, group = spec.get("x"), spec.get("y"), spec.get("group")
    if not x or not y:
        raise ScenarioError("sweep.plot needs 'x' and 'y'")
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    groups: dict[Any, list[tuple[float, float]]] = {}
    for r in rows:
        if r.get(y) is None or not isinstance(r.get(y), (int, float)) or (isinstance(r[y], float) and math.isnan(r[y])):
            continue
        groups.setdefault(r.get(group) if group else y, []).append((r.get(x), r[y]))
    markers = "os^vD<>"
    for i, (g, pts) in enumerate(groups.items()):
        # several runs at one x (e.g. seeds): each as a faint point, their mean as the line
        by_x: dict[Any, list[float]] = {}
        for px, py in pts:
            by_x.setdefault(px, []).append(py)
        xs = sorted(by_x, key=lambda v: (isinstance(v, str), v))
        line, = ax.plot(xs, [sum(by_x[v]) / len(by_x[v]) for v in xs], marker=markers[i % len(markers)], label=str(g))
        if any(len(by_x[v]) > 1 for v in xs):
            ax.plot([p[0] for p in pts], [p[1] for p in pts], ls="none", marker=markers[i % len(markers)],
                    color=line.get_color(), alpha=0.3, ms=4)
    ax.set_xlabel(spec.get("xlabel", x))
    ax.set_ylabel(spec.get("ylabel", y))
    if spec.get("logy"):
        ax.set_yscale("log")
    ax.grid(True, alpha=0.3)
    if group:
        ax.legend(title=group)
    fig.tight_layout()
    f = out / spec.get("file", f"{y}_vs_{x}.png")
    fig.savefig(f, dpi=100)
    plt.close(fig)
    return f


def _plot_series(rows: list[dict], spec: dict, out: Path, plt) -> Path:
    """A recorded signal against time, one line per completed run."""
    import numpy as np

    sig, group, overlay = spec["signal"], spec.get("group"), spec.get("overlay")
    ref = float(spec.get("reference", 1.0))
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    drawn_overlay = False
    for r in rows:
        if not r["completed"]:
            continue
        path = out / r["run_dir"] / "results.csv"
        with open(path, newline="") as fh:
            header = next(csv.reader(fh))
        if sig not in header:
            raise ScenarioError(f"sweep.plot: '{sig}' is not recorded in {path}")
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
        t = data[:, 0]
        label = str(r.get(group)) if group else r["run_dir"]
        ax.plot(t, data[:, header.index(sig)] / ref, label=label, lw=1.2)
        if overlay and not drawn_overlay and overlay in header:
            ax2 = ax.twinx()
            ov = data[:, header.index(overlay)]
            ax2.plot(t, ov, color="0.6", lw=0.8, ls="--", label=overlay)
            ax2.set_ylabel(spec.get("overlay_label", overlay))
            drawn_overlay = True
    ax.set_xlabel("time [s]")
    ax.set_ylabel(spec.get("ylabel", f"{sig} / {ref:g}" if "reference" in spec else sig))
    ax.grid(True, alpha=0.3)
    ax.legend(title=group, loc="upper left")
    fig.tight_layout()
    f = out / spec.get("file", f"{sig.replace('.', '_')}_vs_time.png")
    fig.savefig(f, dpi=100)
    plt.close(fig)
    return f
