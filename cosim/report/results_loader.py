"""``cosim.load(directory)``: a results directory read back -- a run's (``metrics.json`` +
``results.csv``) as a ``RunResult``, a sweep's (``sweep.json`` + ``sweep.csv``) as a
``SweepSummary`` -- so that ``cosim.load(d).to_pandas()`` works on anything a run or a sweep
wrote, in another session or on another machine."""
from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import TYPE_CHECKING

from cosim.core.errors import InputError

if TYPE_CHECKING:
    from cosim.run.scenario_runner import RunResult
    from cosim.sweep.parameter_sweep import SweepSummary


def _value(text: str):
    """A sweep.csv cell as the number or boolean it holds, else the text ('' -> None)."""
    if text == "":
        return None
    if text in ("True", "False", "true", "false"):
        return text.lower() == "true"
    try:
        number = float(text)
    except ValueError:
        return text
    return int(number) if number.is_integer() and "." not in text and "e" not in text.lower() else number


def load_sweep(directory: str | Path) -> SweepSummary:
    """The sweep in ``directory`` (``sweep.json`` + ``sweep.csv``) as a ``SweepSummary``."""
    from cosim.sweep.parameter_sweep import SweepSummary  # lazy: pulls numpy

    d = Path(directory)
    info = json.loads((d / "sweep.json").read_text())
    with open(d / "sweep.csv", newline="") as f:
        rows = [{k: _value(v) for k, v in row.items()} for row in csv.DictReader(f)]
    failed = sum(1 for r in rows if r.get("completed") is False)
    return SweepSummary(d, d / "sweep.csv", len(rows), failed,
                        float(info.get("wall_time_s", float("nan"))), rows)


def load_run(directory: str | Path) -> RunResult:
    """The run in ``directory`` (``metrics.json``, ``results.csv`` when there) as a ``RunResult``."""
    from cosim.master.result_files import read_results  # lazy: pulls numpy
    from cosim.run.scenario_runner import RunResult  # lazy: pulls pyarrow, numpy

    d = Path(directory)
    metrics = json.loads((d / "metrics.json").read_text())
    series = read_results(d / "results.csv") if (d / "results.csv").is_file() else {}
    error = metrics.get("error")
    code = 0 if metrics.get("completed", error is None) else (130 if metrics.get("interrupted") else 1)
    return RunResult(d, metrics, error, series, code)


def load(directory: str | Path) -> RunResult | SweepSummary:
    """The run or sweep in ``directory``: a ``cosim.run.scenario_runner.RunResult`` (metrics, series from
    results.csv, error, exit code) or a ``cosim.sweep.parameter_sweep.SweepSummary`` (rows from sweep.csv).
    InputError (one line) when the directory holds neither."""
    d = Path(directory)
    if (d / "sweep.json").is_file() and (d / "sweep.csv").is_file():
        return load_sweep(d)
    if (d / "metrics.json").is_file():
        return load_run(d)
    raise InputError(f"{d}: not a run's or a sweep's results directory (no metrics.json or "
                     "sweep.json)")
