"""PNG plots: a run's recorded series, and the generic sweep plot kinds.

Every figure is a ``matplotlib.figure.Figure`` rendered straight to a file (the Agg canvas that
``Figure.savefig`` picks for PNG): no pyplot state, no backend choice in library code.

Sweep plot kinds are found through the ``cosim.plots`` entry-point group
(``registry.lookup("plot", kind)``): a kind is a function ``(rows, spec, out_dir) -> Path`` where
``rows`` are the rows of ``sweep.csv`` (dicts: axis labels, ``run_dir``, ``completed``, metrics),
``spec`` the ``[sweep] plot`` table and ``out_dir`` the sweep directory.  It may carry a
``check(spec, axes, where)`` attribute that raises ``InputError`` before any run starts.  The
bundled kinds:

- ``lines``: ``y`` (a metric) against ``x`` (a sweep axis), one line per ``group`` (an axis);
  several runs at one ``x`` (e.g. seeds) are faint points with their mean as the line.  Keys
  ``x``, ``y``, ``group``, ``xlabel``, ``ylabel``, ``logy``, ``file``.
- ``series``: a recorded ``signal`` against time, one line per completed run (labelled by
  ``group``), divided by ``reference`` when given, ``overlay`` (another recorded signal) on a
  second axis.  Keys ``signal``, ``reference``, ``group``, ``overlay``, ``ylabel``,
  ``overlay_label``, ``file``.  (``scenarios/wind_ecg.toml`` draws the paper's Fig. 2 with it.)

A spec without ``kind`` is ``series`` when it has ``signal``, else ``lines``.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np

from cosim.core.errors import InputError
from cosim.core.settings import check_table
from cosim.core.units import label


def _figure(figsize):
    from matplotlib.figure import Figure

    return Figure(figsize=figsize)


def plot_series(series: dict[str, np.ndarray], out_dir: Path, variables: list[str] | None = None,
                title: str = "", max_per_figure: int = 8,
                units: dict[str, str] | None = None) -> list[Path]:
    """Write ``<component>.png`` figures of the recorded variables (one axis per variable, shared
    time axis in s, each labelled with its name and unit from ``units``, column -> unit name,
    ``cosim.core.units.column_units``); returns the files."""
    units = units or {}
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t = series["time"]
    names = variables or [k for k in series if k != "time"]
    groups: dict[str, list[str]] = {}
    for n in names:
        groups.setdefault(n.split(".", 1)[0], []).append(n)
    files = []
    for comp, cols in groups.items():
        for part in range(0, len(cols), max_per_figure):
            chunk = cols[part:part + max_per_figure]
            fig = _figure((8, 1.6 * len(chunk) + 0.8))
            axes = fig.subplots(len(chunk), 1, sharex=True, squeeze=False)
            for ax, col in zip(axes[:, 0], chunk):
                ax.plot(t, series[col], lw=1.0)
                ax.set_ylabel(label(col.split(".", 1)[1], units.get(col, "")), fontsize=8)
                ax.grid(True, alpha=0.3)
            axes[-1, 0].set_xlabel("time [s]")
            fig.suptitle(f"{title} - {comp}" if title else comp)
            fig.tight_layout()
            suffix = "" if part == 0 else f"_{part // max_per_figure + 1}"
            f = out_dir / f"{comp}{suffix}.png"
            fig.savefig(f, dpi=90)
            files.append(f)
    return files


# ------------------------------------------------------------------------------ sweep plot kinds
LINES_KEYS = {"kind": str, "x": str, "y": str, "group": str, "xlabel": str, "ylabel": str,
              "logy": bool, "file": str}
SERIES_KEYS = {"kind": str, "signal": str, "reference": float, "group": str, "overlay": str,
               "ylabel": str, "overlay_label": str, "file": str}


def _check_group(spec: dict, axes: list[str], where: str) -> None:
    if spec.get("group") and spec["group"] not in axes:
        raise InputError(f"{where}.group = '{spec['group']}' is not a sweep axis ({', '.join(axes)})")


def _check_lines(spec: dict, axes: list[str], where: str) -> None:
    check_table(spec, LINES_KEYS, where)
    if not spec.get("x") or not spec.get("y"):
        raise InputError(f"{where} needs 'x' and 'y' (or 'signal' for a time-series plot)")
    if spec["x"] not in axes:
        raise InputError(f"{where}.x = '{spec['x']}' is not a sweep axis ({', '.join(axes)})")
    _check_group(spec, axes, where)


def _check_series(spec: dict, axes: list[str], where: str) -> None:
    check_table(spec, SERIES_KEYS, where)
    if not spec.get("signal"):
        raise InputError(f"{where}.signal must be a 'component.variable' string")
    if spec.get("reference") == 0:
        raise InputError(f"{where}.reference must not be zero")
    _check_group(spec, axes, where)


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and not (isinstance(v, float) and math.isnan(v))


def plot_lines(rows: list[dict], spec: dict, out_dir: Path) -> Path:
    """Kind ``lines``: metric ``y`` against axis ``x``, one line per ``group``."""
    x, y, group = spec["x"], spec["y"], spec.get("group")
    fig = _figure((6.5, 4.2))
    ax = fig.subplots()
    groups: dict[Any, list[tuple[Any, float]]] = {}
    for r in rows:
        if _number(r.get(y)):
            groups.setdefault(r.get(group) if group else y, []).append((r.get(x), r[y]))
    markers = "os^vD<>"
    for i, (g, pts) in enumerate(groups.items()):
        by_x: dict[Any, list[float]] = {}
        for px, py in pts:
            by_x.setdefault(px, []).append(py)
        xs = sorted(by_x, key=lambda v: (isinstance(v, str), v))
        line, = ax.plot(xs, [sum(by_x[v]) / len(by_x[v]) for v in xs], marker=markers[i % len(markers)], label=str(g))
        if any(len(by_x[v]) > 1 for v in xs):
            ax.plot([p[0] for p in pts], [p[1] for p in pts], ls="none", marker=markers[i % len(markers)],
                    color=line.get_color(), alpha=0.3, ms=4)
    ax.set_xlabel(spec.get("xlabel", axis_label(x)))
    ax.set_ylabel(spec.get("ylabel", y))
    if spec.get("logy"):
        ax.set_yscale("log")
    ax.grid(True, alpha=0.3)
    if group:
        ax.legend(title=axis_label(group))
    fig.tight_layout()
    f = Path(out_dir) / spec.get("file", f"{y}_vs_{x}.png")
    fig.savefig(f, dpi=100)
    return f


def axis_label(name: str) -> str:
    """A readable name for a sweep axis: ``components.plant.parameters.k1`` -> ``plant.k1``,
    ``components.ctrl.controller`` -> ``ctrl.controller``, ``simulation.step`` -> ``simulation
    step``; a variant or variable axis keeps its name."""
    parts = name.split(".")
    if len(parts) >= 4 and parts[0] == "components" and parts[2] == "parameters":
        return f"{parts[1]}.{'.'.join(parts[3:])}"
    if len(parts) >= 3 and parts[0] == "components":
        return ".".join(parts[1:])
    return " ".join(parts)


def _read_columns(path: Path, names: list[str]) -> dict[str, np.ndarray]:
    with open(path, newline="") as fh:
        header = next(csv.reader(fh))
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {n: data[:, header.index(n)] for n in names if n in header}


def plot_runs_series(rows: list[dict], spec: dict, out_dir: Path) -> Path:
    """Kind ``series``: a recorded signal against time, one line per completed run."""
    sig, group, overlay = spec["signal"], spec.get("group"), spec.get("overlay")
    ref = float(spec.get("reference", 1.0))
    fig = _figure((7.5, 4.2))
    ax = fig.subplots()
    drawn_overlay = False
    for r in rows:
        if not r["completed"]:
            continue
        path = Path(out_dir) / r["run_dir"] / "results.csv"
        cols = _read_columns(path, ["time", sig] + ([overlay] if overlay else []))
        if sig not in cols:
            raise InputError(f"sweep.plot: '{sig}' is not recorded in {path}")
        run_label = str(r.get(group)) if group else r["run_dir"]
        ax.plot(cols["time"], cols[sig] / ref, label=run_label, lw=1.2)
        if overlay and not drawn_overlay and overlay in cols:
            ax2 = ax.twinx()
            ax2.plot(cols["time"], cols[overlay], color="0.6", lw=0.8, ls="--", label=overlay)
            ax2.set_ylabel(spec.get("overlay_label", overlay))
            drawn_overlay = True
    ax.set_xlabel("time [s]")
    ax.set_ylabel(spec.get("ylabel", f"{sig} / {ref:g}" if "reference" in spec else sig))
    ax.grid(True, alpha=0.3)
    ax.legend(title=axis_label(group) if group else None, loc="upper left")
    fig.tight_layout()
    f = Path(out_dir) / spec.get("file", f"{sig.replace('.', '_')}_vs_time.png")
    fig.savefig(f, dpi=100)
    return f


plot_lines.check = _check_lines
plot_runs_series.check = _check_series


def plot_kind(spec: dict) -> str:
    """The spec's ``kind`` (default ``series`` with a ``signal``, else ``lines``)."""
    kind = spec.get("kind")
    if kind is None:
        return "series" if "signal" in spec else "lines"
    return kind
