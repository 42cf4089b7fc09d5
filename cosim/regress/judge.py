"""Judging one case: run its scenario, compare the listed signals and metrics with the reference.

``run_case(case, out_dir) -> CaseResult`` never raises for a failing run: the run's error becomes
the case's message.  The comparison rules are in ``cosim.regress.compare``; a failing signal gets a PNG of
reference vs new with the tolerance band (``cosim.regress.diffplot``).
"""
from __future__ import annotations

import hashlib
import json
import math
import re
import time as _time
from dataclasses import dataclass, field
from pathlib import Path

from cosim.regress.compare import (
    MetricComparison,
    SignalComparison,
    compare_metric,
    compare_signal,
    coverage_problem,
    read_csv,
)
from cosim.regress.diffplot import plot_signal
from cosim.regress.suite import Case


def plural(n: int, word: str) -> str:
    return f"{n} {word}" + ("" if n == 1 else "s")


@dataclass
class CaseResult:
    """What one case found.  ``status``: 'pass', 'fail' or 'new' (no reference yet, --update)."""

    name: str
    status: str
    message: str
    error: str | None = None
    signals: list[SignalComparison] = field(default_factory=list)
    metrics: list[MetricComparison] = field(default_factory=list)
    plots: dict[str, str] = field(default_factory=dict)
    out_dir: str = ""
    wall_time_s: float = 0.0
    end_time: float = math.nan

    @property
    def passed(self) -> bool:
        return self.status == "pass"

    @property
    def worst(self) -> SignalComparison | None:
        rated = [s for s in self.signals if not math.isnan(s.ratio)]
        failing = [s for s in self.signals if not s.passed]
        pool = [s for s in failing if not math.isnan(s.ratio)] or failing or rated
        if not pool:
            return None
        return max(pool, key=lambda s: (-1 if math.isnan(s.ratio) else s.ratio))

    def line(self, width: int = 0) -> str:
        """The case's one line: verdict, name, wall time, message."""
        verdict = {"pass": "PASS", "fail": "FAIL", "new": "NEW "}[self.status]
        return f"{verdict}  {self.name:<{width}}  {self.wall_time_s:6.1f} s  {self.message}"


def run_case(case: Case, out_dir: str | Path, plots: bool = True, reference_required: bool = True) -> CaseResult:
    """Run one case in ``out_dir/<case>`` and compare it with its reference (never raises for a
    failing run: the run's error becomes the case's message)."""
    from cosim.run.scenario_runner import run_scenario  # lazy: pulls pyarrow

    out = Path(out_dir) / case.name
    t0 = _time.perf_counter()
    series, metrics, error = {}, {}, None
    out.mkdir(parents=True, exist_ok=True)
    try:
        rr = run_scenario(case.scenario, out, case.overrides, quiet=True, plots=False)
        metrics, error = rr.metrics, rr.error
        series = rr.series if rr.series and "time" in rr.series else {}
    except Exception as exc:  # input errors were caught by check_cases; this is the toolchain's
        error = f"{type(exc).__name__}: {exc}"
    if not series and case.compares_signals and (out / "results.csv").is_file():  # procedures
        try:
            series = read_csv(out / "results.csv").data
        except (OSError, ValueError) as exc:
            error = error or f"cannot read the run's results.csv: {exc}"
    if not metrics and (out / "metrics.json").is_file():
        try:
            metrics = json.loads((out / "metrics.json").read_text())
        except (OSError, ValueError):
            metrics = {}
    result = CaseResult(case.name, "fail", "", error=error, out_dir=str(out),
                        wall_time_s=_time.perf_counter() - t0)
    if series.get("time") is not None and len(series["time"]):
        result.end_time = float(series["time"][-1])
    return judge(case, result, series, metrics, Path(out_dir), plots, reference_required)


def judge(case: Case, result: CaseResult, series: dict, metrics: dict, out_dir: Path, plots: bool,
          reference_required: bool) -> CaseResult:
    """Fill ``result`` (status, comparisons, message) from the new ``series``/``metrics``."""
    ref_csv = case.reference / "results.csv"
    ref_json = case.reference / "metrics.json"
    present = ref_csv.is_file() if case.compares_signals else ref_json.is_file()
    if not present:
        if reference_required:
            result.message = f"reference not found: {ref_csv if case.compares_signals else ref_json}"
        else:
            result.status = "new"
            end = f"the run ends at t = {result.end_time:.6g} s" if not math.isnan(result.end_time) else "the run is done"
            result.message = f"run failed: {result.error}" if result.error else f"no reference yet; {end}"
        return result
    try:
        ref = read_csv(ref_csv) if case.compares_signals else None
        ref_metrics = json.loads(ref_json.read_text()) if ref_json.is_file() else {}
    except (OSError, ValueError) as exc:
        result.message = f"cannot read the reference: {exc}"
        return result
    if ref is not None:
        _compare_signals(case, result, ref, series, out_dir / "diffs" / case.name, plots)
    for mname, tol in case.metrics.items():
        result.metrics.append(compare_metric(mname, ref_metrics, metrics, tol))
    bad_signals = [s for s in result.signals if not s.passed]
    bad_metrics = [m for m in result.metrics if not m.passed]
    ok = not result.error and not bad_signals and not bad_metrics
    result.status = "pass" if ok else "fail"
    problem = None
    if ref is not None:
        t_new = series.get("time")
        problem = coverage_problem(ref.time, t_new) if t_new is not None else "the run recorded no rows"
    parts = _message_parts(result, problem, bad_signals, bad_metrics)
    if not ok:
        stored = ref_metrics.get("_reference", {}) if isinstance(ref_metrics.get("_reference"), dict) else {}
        if stored.get("scenario_sha256") and stored["scenario_sha256"] != scenario_digest(case.scenario):
            parts.append(f"note: {case.scenario.name} changed since the reference was written")
    result.message = "; ".join(parts) or "nothing compared"
    return result


def _compare_signals(case: Case, result: CaseResult, ref, series: dict, diffs: Path, plots: bool) -> None:
    """One ``SignalComparison`` per compared signal; a PNG into ``diffs`` for each failing one."""
    names = case.signals if case.signals is not None else [c for c in ref.columns if c != "time"]
    t_new = series.get("time")
    for old in diffs.glob("*.png") if diffs.is_dir() else []:
        old.unlink()
    for name in names:
        if name not in ref.data:
            result.signals.append(SignalComparison(name, False, "not in the reference (run with --update to add it)"))
            continue
        if t_new is None or name not in series:
            result.signals.append(SignalComparison(name, False, "missing from the new results"))
            continue
        tol = case.tolerance_for(name)
        cmp = compare_signal(name, ref.time, ref.data[name], t_new, series[name], tol)
        result.signals.append(cmp)
        if not cmp.passed and plots and t_new.size:
            png = diffs / f"{file_name(name)}.png"
            try:
                plot_signal(png, case.name, cmp, ref.time, ref.data[name], t_new, series[name], tol)
                result.plots[name] = str(png)
            except Exception as exc:  # a plot must never hide a verdict
                cmp.message = (cmp.message + "; " if cmp.message else "") + f"plot failed: {exc}"


def _message_parts(result: CaseResult, problem: str | None, bad_signals: list, bad_metrics: list) -> list[str]:
    """The pieces of the case's one-line message: error, coverage, missing and worst signals,
    failing metrics, counts (or how close the metrics came)."""
    parts = []
    if result.error:
        parts.append(f"run failed: {result.error}")
    if problem and not result.error:
        parts.append(problem)
    if any(math.isnan(s.t_worst) for s in bad_signals):
        parts.append("; ".join(s.summary() for s in bad_signals if math.isnan(s.t_worst)))
    worst = result.worst
    if worst is not None and not math.isnan(worst.t_worst):
        text = worst.summary()
        if problem and worst.message == problem:  # said already
            text = text[: -(len(problem) + 2)]
        parts.append(("worst " if worst.passed else "") + text)
    parts.extend(m.summary() for m in bad_metrics)
    if bad_signals or bad_metrics:
        counts = []
        if result.signals:
            counts.append(f"{len(bad_signals)} of {len(result.signals)} signals fail")
        if result.metrics:
            counts.append(f"{len(bad_metrics)} of {len(result.metrics)} metrics fail")
        parts.append(", ".join(counts))
    elif result.status == "pass" and result.metrics:
        text = f"{plural(len(result.metrics), 'metric')} within tolerance"
        rated = [m for m in result.metrics if m.allowed > 0 and math.isfinite(m.deviation)]
        if rated and not result.signals:
            w = max(rated, key=lambda m: m.deviation / m.allowed)
            text += f" (worst {w.name}: {100 * w.deviation / w.allowed:.3g} % of its tolerance)"
        parts.append(text)
    return parts


def scenario_digest(path: Path) -> str:
    """First 16 hex digits of the scenario file's SHA-256 (stored with a reference)."""
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]
    except OSError:
        return ""


def file_name(signal: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]", "_", signal)
