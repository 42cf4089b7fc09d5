"""``cosim report DIR``: one self-contained HTML page for a run's or a sweep's results directory.

``write_report(directory, out=None) -> Path`` writes ``DIR/report.html`` (or ``out``):
- a run (``metrics.json``, ``results.csv``, ``scenario.toml``, ``units.json``): its status, its
  metrics, the resolved scenario as TOML, and interactive time-series plots of every recorded
  column (pick the columns; each axis labelled with its unit);
- a sweep (``sweep.json``, ``sweep.csv``): the table of runs (each linked to its run's report,
  written too), and each metric against a chosen parameter, one line per value of another.
The page needs no network: the data are JSON inside the page and the plotter is the page's own
script (``cosim.report.report_assets``), so it opens offline, from a mail or an archive.  Runs longer
than ``MAX_POINTS`` rows are shown at every k-th row (the page says so); the files keep all rows.
"""
from __future__ import annotations

import html
import json
import math
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from cosim.core.errors import InputError
from cosim.master.result_files import numeric_columns
from cosim.report.report_assets import CSS, JS
from cosim.report.results_loader import load_run, load_sweep

#: rows drawn per column at most (a longer run is shown at every k-th row, the last row kept)
MAX_POINTS = 4000
#: columns (run) or metrics (sweep) drawn when the page opens
SHOWN = 6
REPORT = "report.html"


def _number(v: Any) -> float | None:
    """A JSON-safe float with 6 significant digits (NaN and infinities as null)."""
    f = float(v)
    return float(f"{f:.6g}") if math.isfinite(f) else None


def _decimated(series: Mapping[str, np.ndarray]) -> tuple[dict[str, np.ndarray], int]:
    """The numeric columns at every k-th row (k chosen for at most ``MAX_POINTS``), and k."""
    cols = numeric_columns(series)
    n = len(cols.get("time", []))
    k = max(1, math.ceil(n / MAX_POINTS))
    if k == 1:
        return cols, 1
    idx = np.unique(np.append(np.arange(0, n, k), n - 1))
    return {name: v[idx] for name, v in cols.items()}, k


def _units(d: Path) -> dict[str, str]:
    """``units.json`` of a run directory ({column: unit}); {} for a run written without it."""
    try:
        return dict(json.loads((d / "units.json").read_text()))
    except (OSError, ValueError):
        return {}


def _scalars(metrics: Mapping[str, Any]) -> list[tuple[str, Any]]:
    """(name, value) of the metrics to tabulate: scalars, one level of component tables."""
    out: list[tuple[str, Any]] = []
    for k, v in metrics.items():
        if isinstance(v, dict):
            out += [(f"{k}.{kk}", vv) for kk, vv in v.items() if isinstance(vv, (int, float, str, bool))]
        elif isinstance(v, (int, float, str, bool)) or v is None:
            out.append((k, v))
    return out


def _cell(v: Any) -> str:
    if isinstance(v, float):
        return f'<td class="num">{html.escape(f"{v:.6g}")}</td>'
    if isinstance(v, (int, bool)):
        return f'<td class="num">{html.escape(str(v))}</td>'
    return f"<td>{html.escape('' if v is None else str(v))}</td>"


def _metrics_table(metrics: Mapping[str, Any]) -> str:
    rows = "".join(f"<tr><th>{html.escape(k)}</th>{_cell(v)}</tr>" for k, v in _scalars(metrics))
    return f"<table>{rows}</table>"


def _page(title: str, body: str, data: dict) -> str:
    """The whole page: style, body, the data as JSON and the plotting script, all inline."""
    payload = json.dumps(data, allow_nan=False, separators=(",", ":")).replace("</", "<\\/")
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)}</title><style>{CSS}</style></head><body>\n{body}\n"
            f"<script type=\"application/json\" id=\"cosim-data\">{payload}</script>\n"
            f"<script>{JS}</script>\n</body></html>\n")


def _status(metrics: Mapping[str, Any]) -> str:
    if metrics.get("error"):
        return f'<p class="status-failed">failed: {html.escape(str(metrics["error"]))}</p>'
    end = metrics.get("end_time")
    wall = metrics.get("wall_time_s")
    extra = f" to t = {end:g} s in {wall:.2f} s wall time" if isinstance(end, (int, float)) and \
        isinstance(wall, (int, float)) else ""
    return f'<p class="status-ok">completed{html.escape(extra)}</p>'


def run_page(d: Path) -> str:
    """The report page of the run directory ``d``."""
    result = load_run(d)
    units = _units(d)
    cols, k = _decimated(result.series)
    time = cols.pop("time", np.zeros(0))
    columns: list[dict[str, Any]] = [
        {"name": n, "unit": units.get(n, ""), "values": [_number(x) for x in v]}
               for n, v in cols.items()]
    scenario = (d / "scenario.toml").read_text() if (d / "scenario.toml").is_file() else ""
    plot_vars = [c for c in _plot_variables(scenario) if c in cols]
    shown = plot_vars or [str(c["name"]) for c in columns[:SHOWN]]
    name = str(result.metrics.get("scenario", d.name))
    note = (f'<p class="note">{len(result.series.get("time", []))} rows; drawn at every {k}-th row'
            f' (the result files hold all)</p>' if k > 1 else "")
    body = (f"<h1>Run {html.escape(name)}</h1>{_status(result.metrics)}"
            f"<h2>Time series</h2><p class=\"note\">Pick the columns; drag in a plot to zoom in "
            f"time, double-click to zoom out.</p><div id=\"picker\" class=\"picker\"></div>{note}"
            f"<div id=\"panels\"></div>"
            f"<h2>Metrics</h2>{_metrics_table(result.metrics)}"
            f"<h2>Scenario</h2><pre>{html.escape(scenario)}</pre>")
    data = {"kind": "run", "time": [_number(x) for x in time], "columns": columns, "shown": shown}
    return _page(f"cosim run {name}", body, data)


def _plot_variables(scenario_toml: str) -> list[str]:
    """``[output] plot_variables`` of a resolved scenario.toml ([] when absent or unreadable)."""
    import tomllib

    try:
        return list(tomllib.loads(scenario_toml).get("output", {}).get("plot_variables", []))
    except (tomllib.TOMLDecodeError, AttributeError):
        return []


def sweep_page(d: Path, run_reports: Mapping[str, str]) -> str:
    """The report page of the sweep directory ``d`` (``run_reports``: run_dir -> its page)."""
    summary = load_sweep(d)
    header = (d / "sweep.csv").read_text().splitlines()[0].split(",")
    params = header[:header.index("run_dir")] if "run_dir" in header else []
    fixed = set(params) | {"run_dir", "completed", "error"}
    metrics = [c for c in header if c not in fixed and any(
        isinstance(r.get(c), (int, float)) and not isinstance(r.get(c), bool) for r in summary.rows)]
    rows = [{k: (_number(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v)
             for k, v in r.items()} for r in summary.rows]
    preferred = [m for m in metrics if not m.endswith("_s") and m not in ("steps", "seed",
                 "start_time", "end_time", "real_time_factor")]
    name = d.name
    table = "<table><tr>" + "".join(f"<th>{html.escape(c)}</th>" for c in header) + "</tr>"
    for r in summary.rows:
        cells = []
        for c in header:
            v = r.get(c)
            link = run_reports.get(str(v)) if c == "run_dir" else None
            cells.append(f'<td><a href="{html.escape(link)}">{html.escape(str(v))}</a></td>' if link
                         else _cell(v))
        table += "<tr>" + "".join(cells) + "</tr>"
    table += "</table>"
    body = (f"<h1>Sweep {html.escape(name)}</h1>"
            f"<p>{summary.n_runs} runs, {summary.n_failed} failed, {summary.wall_time_s:.1f} s wall time</p>"
            f"<h2>Metrics against the parameters</h2><div class=\"controls\">x <select id=\"x\"></select>"
            f" lines by <select id=\"group\"></select></div><div id=\"picker\" class=\"picker\"></div>"
            f"<div id=\"panels\"></div><h2>Runs</h2><div class=\"wide\">{table}</div>")
    data = {"kind": "sweep", "parameters": params, "metrics": metrics, "rows": rows,
            "shown": (preferred or metrics)[:SHOWN]}
    return _page(f"cosim sweep {name}", body, data)


def write_report(directory: str | Path, out: str | Path | None = None) -> Path:
    """Write the report page of a run's or a sweep's results directory; its path.

    A sweep's page links each run's page, written into the run's directory first.  InputError
    (one line) when ``directory`` holds neither a run nor a sweep."""
    d = Path(directory)
    if (d / "sweep.json").is_file():
        links = {}
        for run_dir in sorted(p for p in d.iterdir() if (p / "metrics.json").is_file()):
            page = write_report(run_dir)
            links[run_dir.name] = f"{run_dir.name}/{page.name}"
        text = sweep_page(d, links)
    elif (d / "metrics.json").is_file():
        text = run_page(d)
    else:
        raise InputError(f"{d}: not a run's or a sweep's results directory (no metrics.json or sweep.json)")
    target = Path(out) if out is not None else d / REPORT
    try:
        target.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise InputError(f"cannot write the report {target}: {exc}") from None
    return target


def add_cli(sub) -> None:
    """``cosim report DIR [--out FILE]``."""
    r = sub.add_parser("report", help="write a results directory's self-contained HTML report")
    r.add_argument("directory", help="a run's or a sweep's results directory")
    r.add_argument("--out", help=f"the page to write (default DIR/{REPORT})")
    r.set_defaults(func=run_cli)


def run_cli(args) -> int:
    print(write_report(args.directory, args.out))
    return 0
