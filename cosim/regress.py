"""Scripted regression: run a suite of scenarios and compare them with stored references.

Promise: ``run_suite(suite, out_dir)`` runs every case of a suite file (a ``cosim run`` each, in
its own directory ``out_dir/<case>``, in a process pool when there are several cores), compares
the listed signals on the reference's time grid and the listed scalars of ``metrics.json``
(rules in ``cosim.compare``), prints one line per case, and writes ``out_dir/report.md`` (a table,
and for every failing signal a PNG of reference vs new with the tolerance band in
``out_dir/diffs/<case>/``) and, if asked, JUnit XML.  ``update=True`` prints what changes and
then writes the failing or new cases' results as their references (only the compared signals,
every ``decimate``-th row); passing cases keep their reference.  A mistake in the suite file
raises ``SuiteError`` (a ``ScenarioError``: exit code 2) with one line naming the key or file.

Suite file (TOML; paths relative to the suite file)::

    description = "..."            # optional, shown in the report
    [defaults]                     # every key optional; a case's own key wins
    rtol = 1e-3                    # |new - ref| <= atol + rtol * |ref| per reference sample
    atol = 1e-6
    band = 0.1                     # instead of rtol: within +-band * range(ref) (+ atol); 0 = off
    decimate = 1                   # --update stores every k-th row (plus the last)

    [[case]]
    name = "pendulum_lqr"          # required; letters, digits, _ . - (its directory name)
    scenario = "../pendulum_lqr.toml"         # required
    reference = "references/pendulum_lqr"     # default references/<name>
    signals = ["plant.theta1", "ctrl.force"]  # default: every column of the reference
    metrics = { regulation_cost = { rtol = 0.02 } }  # or a list of names (default tolerances)
    set = { "simulation.stop_time" = 3.0 }    # scenario overrides, as cosim run --set
    tolerances = { "ctrl.force" = { atol = 0.05 } }  # per-signal rtol/atol/band
    rtol = 1e-3; atol = 1e-6; band = 0.1; decimate = 5   # as in [defaults]
    description = "..."
"""
from __future__ import annotations

import contextlib
import datetime as _dt
import json
import math
import os
import re
import sys
import time as _time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

from cosim.compare import (
    MetricComparison,
    SignalComparison,
    Tolerance,
    compare_metric,
    compare_signal,
    coverage_problem,
    MISSING,
    metric_value,
    on_grid,
    read_csv,
    write_csv,
)
from cosim.scenario import ScenarioError

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


class SuiteError(ScenarioError):
    """A mistake in a suite file or its cases (exit code 2)."""


# ------------------------------------------------------------------------------ suite file
_NUM = (int, float)
TOLERANCE_KEYS = {"rtol": _NUM, "atol": _NUM, "band": _NUM}
DEFAULT_KEYS = {**TOLERANCE_KEYS, "decimate": int}
CASE_KEYS = {
    "name": str,
    "description": str,
    "scenario": str,
    "reference": str,
    "signals": list,
    "metrics": (dict, list),
    "set": dict,
    "tolerances": dict,
    **DEFAULT_KEYS,
}
SUITE_KEYS = {"description": str, "defaults": dict, "case": list}
METRIC_KEYS = {"rtol": _NUM, "atol": _NUM}
_NAME_RE = re.compile(r"^[A-Za-z0-9_.-]+$")
_BUILTIN = Tolerance()


@dataclass
class Case:
    """One case of a suite, its paths resolved and its tolerances merged with [defaults]."""

    name: str
    scenario: Path
    reference: Path
    signals: list[str] | None
    metrics: dict[str, Tolerance]
    overrides: dict[str, Any]
    tolerance: Tolerance
    tolerances: dict[str, Tolerance]
    decimate: int = 1
    description: str = ""

    def tolerance_for(self, signal: str) -> Tolerance:
        return self.tolerances.get(signal, self.tolerance)

    @property
    def compares_signals(self) -> bool:
        """False for a metrics-only case (``signals = []``): its reference needs no results.csv."""
        return self.signals is None or len(self.signals) > 0


@dataclass
class Suite:
    path: Path
    cases: list[Case]
    description: str = ""

    def select(self, names: Iterable[str] | None) -> list[Case]:
        """The named cases in suite order (all when ``names`` is empty); SuiteError for unknown names."""
        if not names:
            return list(self.cases)
        names = list(names)
        known = {c.name for c in self.cases}
        unknown = [n for n in names if n not in known]
        if unknown:
            raise SuiteError(f"{self.path}: no case named {', '.join(repr(n) for n in unknown)}; "
                             f"cases: {', '.join(sorted(known))}")
        return [c for c in self.cases if c.name in names]


def _check_keys(table: dict, schema: dict, where: str, path: Path) -> None:
    import difflib

    for key, value in table.items():
        if key not in schema:
            hint = difflib.get_close_matches(key, list(schema), n=1)
            extra = f" (did you mean '{hint[0]}'?)" if hint else f"; allowed: {', '.join(sorted(schema))}"
            raise SuiteError(f"{path}: unknown key '{where}{key}'{extra}")
        expected = schema[key]
        types = expected if isinstance(expected, tuple) else (expected,)
        if isinstance(value, bool) or not isinstance(value, types):
            names = {str: "a string", int: "an integer", float: "a number", list: "a list", dict: "a table"}
            want = " or ".join(dict.fromkeys(names[t] for t in types))
            raise SuiteError(f"{path}: '{where}{key}' must be {want}, got {value!r}")


def _tolerance(table: dict, base: Tolerance, where: str, path: Path) -> Tolerance:
    for key in ("rtol", "atol", "band"):
        if key in table and (not math.isfinite(table[key]) or table[key] < 0):
            raise SuiteError(f"{path}: '{where}{key}' must be a number >= 0, got {table[key]!r}")
    band = table.get("band", base.band)
    return Tolerance(
        rtol=float(table.get("rtol", base.rtol)),
        atol=float(table.get("atol", base.atol)),
        band=float(band) if band else None,
    )


def _flatten(table: dict, prefix: str = "") -> dict[str, Any]:
    """``{"simulation": {"stop_time": 3}}`` -> ``{"simulation.stop_time": 3}`` (merge, not replace)."""
    out = {}
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and v:
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def load_suite(path: str | Path) -> Suite:
    """Read and check a suite file: every key known, every scenario file present."""
    path = Path(path)
    if not path.is_file():
        raise SuiteError(f"suite file not found: {path}")
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise SuiteError(f"{path}: invalid TOML: {exc}") from None
    _check_keys(data, SUITE_KEYS, "", path)
    defaults = data.get("defaults", {})
    _check_keys(defaults, DEFAULT_KEYS, "defaults.", path)
    base_tol = _tolerance(defaults, _BUILTIN, "defaults.", path)
    base_decimate = _decimate(defaults, "defaults.", 1, path)
    raw_cases = data.get("case", [])
    if not raw_cases:
        raise SuiteError(f"{path}: no [[case]] tables")
    root = path.parent.resolve()
    cases, seen = [], set()
    for i, raw in enumerate(raw_cases):
        where = f"case[{i}]."
        if not isinstance(raw, dict):
            raise SuiteError(f"{path}: case[{i}] must be a table")
        _check_keys(raw, CASE_KEYS, where, path)
        name = raw.get("name")
        if name is None:
            raise SuiteError(f"{path}: case[{i}] needs a 'name'")
        if not _NAME_RE.match(name):
            raise SuiteError(f"{path}: case name '{name}' may hold only letters, digits, '_', '.', '-'")
        if name in seen:
            raise SuiteError(f"{path}: two cases are named '{name}'")
        seen.add(name)
        where = f"case '{name}'."
        if "scenario" not in raw:
            raise SuiteError(f"{path}: case '{name}' needs a 'scenario' (path relative to the suite file)")
        scenario = (root / raw["scenario"]).resolve()
        if not scenario.is_file():
            raise SuiteError(f"{path}: case '{name}': scenario not found: {scenario}")
        reference = (root / raw.get("reference", f"references/{name}")).resolve()
        signals = raw.get("signals")
        if signals is not None:
            for j, s in enumerate(signals):
                if not isinstance(s, str) or "." not in s or s == "time":
                    raise SuiteError(f"{path}: '{where}signals[{j}]' must be 'component.variable', got {s!r}")
            if len(set(signals)) != len(signals):
                raise SuiteError(f"{path}: '{where}signals' lists a signal twice")
        tol = _tolerance(raw, base_tol, where, path)
        metrics: dict[str, Tolerance] = {}
        raw_metrics = raw.get("metrics", {})
        if isinstance(raw_metrics, list):
            for j, m in enumerate(raw_metrics):
                if not isinstance(m, str):
                    raise SuiteError(f"{path}: '{where}metrics[{j}]' must be a metric name, got {m!r}")
                metrics[m] = Tolerance(tol.rtol, tol.atol)
        else:
            for m, spec in raw_metrics.items():
                if not isinstance(spec, dict):
                    raise SuiteError(f"{path}: '{where}metrics.{m}' must be a table like {{ rtol = 0.02 }}")
                _check_keys(spec, METRIC_KEYS, f"{where}metrics.{m}.", path)
                metrics[m] = _tolerance(spec, Tolerance(tol.rtol, tol.atol), f"{where}metrics.{m}.", path)
        per_signal: dict[str, Tolerance] = {}
        for s, spec in raw.get("tolerances", {}).items():
            if not isinstance(spec, dict):
                raise SuiteError(f"{path}: '{where}tolerances.{s}' must be a table like {{ atol = 0.01 }}")
            if signals is not None and s not in signals:
                raise SuiteError(f"{path}: '{where}tolerances.{s}': '{s}' is not in {where}signals")
            _check_keys(spec, TOLERANCE_KEYS, f"{where}tolerances.{s}.", path)
            per_signal[s] = _tolerance(spec, tol, f"{where}tolerances.{s}.", path)
        cases.append(Case(
            name=name,
            scenario=scenario,
            reference=reference,
            signals=list(signals) if signals is not None else None,
            metrics=metrics,
            overrides=_flatten(raw.get("set", {})),
            tolerance=tol,
            tolerances=per_signal,
            decimate=_decimate(raw, where, base_decimate, path),
            description=raw.get("description", ""),
        ))
    return Suite(path, cases, data.get("description", ""))


def _decimate(table: dict, where: str, default: int, path: Path) -> int:
    k = table.get("decimate", default)
    if k < 1:
        raise SuiteError(f"{path}: '{where}decimate' must be an integer >= 1, got {k}")
    return int(k)


def check_cases(suite: Suite, cases: list[Case], update: bool = False) -> list[dict]:
    """Load each case's scenario with its overrides (SuiteError names the case) and check that its
    reference exists (unless ``update``).  Returns the loaded scenarios."""
    from cosim.scenario import load_scenario

    loaded = []
    for c in cases:
        try:
            loaded.append(load_scenario(c.scenario, c.overrides))
        except ScenarioError as exc:
            raise SuiteError(f"{suite.path}: case '{c.name}': {exc}") from None
        if not update:
            if not c.reference.is_dir():
                raise SuiteError(f"{suite.path}: case '{c.name}': reference not found: {c.reference} "
                                 "(create it with cosim regress --update)")
            needed = (["results.csv"] if c.compares_signals else []) + (["metrics.json"] if c.metrics else [])
            for f in needed:
                if not (c.reference / f).is_file():
                    raise SuiteError(f"{suite.path}: case '{c.name}': reference has no {f}: {c.reference / f}")
    return loaded


def plants_used(scenario: dict) -> set[str]:
    """Registered plant names a scenario uses: components' ``plant`` keys and any ``plant`` string
    inside a procedure's settings."""
    from cosim import registry

    known = set(registry.names("plant"))
    found = {spec["plant"] for spec in scenario.get("components", {}).values() if "plant" in spec}

    def scan(obj):
        if isinstance(obj, dict):
            for k, v in obj.items():
                if k == "plant" and isinstance(v, str) and v in known:
                    found.add(v)
                else:
                    scan(v)
        elif isinstance(obj, list):
            for v in obj:
                scan(v)

    scan(scenario.get("procedure", {}))
    return found


def _all_plants() -> list[str]:
    """A procedure may build any plant inside its run: build them all first."""
    from cosim import registry

    return registry.names("plant")


def build_plants(names: Iterable[str]) -> dict[str, str]:
    """Build (or find in the cache) each plant FMU once, before any worker starts, so parallel
    cases never race on a build.  Returns plant -> error message for the builds that failed."""
    from cosim import registry

    errors = {}
    for name in sorted(set(names)):
        try:
            registry.lookup("plant", name)()
        except registry.UnknownNameError as exc:
            raise SuiteError(str(exc)) from None
        except Exception as exc:  # a build failure fails the cases that need it, not the suite
            errors[name] = f"building plant '{name}' failed: {type(exc).__name__}: {exc}"
    return errors


# ------------------------------------------------------------------------------ one case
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
    from cosim.runner import run_scenario

    out = Path(out_dir) / case.name
    t0 = _time.perf_counter()
    series, metrics, error = {}, {}, None
    out.mkdir(parents=True, exist_ok=True)
    try:  # what components print goes to the case's run.log, not between the verdict lines
        with open(out / "run.log", "w") as log, contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
            rr = run_scenario(case.scenario, out, case.overrides, quiet=True, plots=False)
        metrics, error = rr.metrics, rr.error
        series = rr.series if rr.series and "time" in rr.series else {}
    except Exception as exc:  # ScenarioError was caught by check_cases; this is the toolchain's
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
    wall = _time.perf_counter() - t0
    result = CaseResult(case.name, "fail", "", error=error, out_dir=str(out), wall_time_s=wall)
    if series.get("time") is not None and len(series["time"]):
        result.end_time = float(series["time"][-1])
    return _judge(case, result, series, metrics, out_dir, plots, reference_required)


def _judge(case, result, series, metrics, out_dir, plots, reference_required) -> CaseResult:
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
    if ref is None:
        names = []
    else:
        names = case.signals if case.signals is not None else [c for c in ref.columns if c != "time"]
    t_new = series.get("time")
    diffs = Path(out_dir) / "diffs" / case.name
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
            png = diffs / f"{_file_name(name)}.png"
            try:
                plot_signal(png, case.name, cmp, ref.time, ref.data[name], t_new, series[name], tol)
                result.plots[name] = str(png)
            except Exception as exc:  # a plot must never hide a verdict
                cmp.message = (cmp.message + "; " if cmp.message else "") + f"plot failed: {exc}"
    for mname, tol in case.metrics.items():
        result.metrics.append(compare_metric(mname, ref_metrics, metrics, tol))

    bad_signals = [s for s in result.signals if not s.passed]
    bad_metrics = [m for m in result.metrics if not m.passed]
    ok = not result.error and not bad_signals and not bad_metrics
    result.status = "pass" if ok else "fail"
    parts = []
    if result.error:
        parts.append(f"run failed: {result.error}")
    if ref is None:
        problem = None
    else:
        problem = coverage_problem(ref.time, t_new) if t_new is not None else "the run recorded no rows"
    if problem and not result.error:
        parts.append(problem)
    missing = [s.name for s in bad_signals if math.isnan(s.t_worst)]
    if missing:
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
    elif ok and result.metrics:
        text = f"{_plural(len(result.metrics), 'metric')} within tolerance"
        rated = [m for m in result.metrics if m.allowed > 0 and math.isfinite(m.deviation)]
        if rated and not result.signals:
            w = max(rated, key=lambda m: m.deviation / m.allowed)
            text += f" (worst {w.name}: {100 * w.deviation / w.allowed:.3g} % of its tolerance)"
        parts.append(text)
    if not ok:
        stored = ref_metrics.get("_reference", {}) if isinstance(ref_metrics.get("_reference"), dict) else {}
        if stored.get("scenario_sha256") and stored["scenario_sha256"] != scenario_digest(case.scenario):
            parts.append(f"note: {case.scenario.name} changed since the reference was written")
    result.message = "; ".join(parts) or "nothing compared"
    return result


def scenario_digest(path: Path) -> str:
    """First 16 hex digits of the scenario file's SHA-256 (stored with a reference)."""
    import hashlib

    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]
    except OSError:
        return ""


def _file_name(signal: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]", "_", signal)


def plot_signal(path: Path, case: str, cmp: SignalComparison, t_ref, y_ref, t_new, y_new, tol: Tolerance) -> None:
    """PNG: reference with its tolerance band and the new run (top), new - ref with +-tolerance
    on the reference grid (bottom), the worst sample marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    allowed = tol.allowed(y_ref)
    y_grid, covered = on_grid(t_ref, t_new, y_new)
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(8, 5.2), sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    ax.fill_between(t_ref, y_ref - allowed, y_ref + allowed, color="tab:blue", alpha=0.2, lw=0,
                    label=f"tolerance ({tol.describe()})")
    ax.plot(t_ref, y_ref, color="tab:blue", lw=1.2, label="reference")
    ax.plot(t_new, y_new, color="tab:red", lw=1.0, ls="--", label="new")
    ax.set_ylabel(cmp.name, fontsize=8)
    ax.legend(fontsize=7, loc="best")
    ax.grid(True, alpha=0.3)
    d = np.where(covered, y_grid - y_ref, np.nan)
    ax2.fill_between(t_ref, -allowed, allowed, color="tab:blue", alpha=0.2, lw=0)
    ax2.plot(t_ref, d, color="tab:red", lw=1.0)
    ax2.set_ylabel("new - ref", fontsize=8)
    ax2.set_xlabel("time [s]")
    ax2.grid(True, alpha=0.3)
    if not math.isnan(cmp.t_worst):
        for a in (ax, ax2):
            a.axvline(cmp.t_worst, color="k", lw=0.6, alpha=0.6)
    title = f"{case}: {cmp.name} - {cmp.n_out} of {cmp.n} samples out"
    if cmp.message:
        title += f"\n{cmp.message}"
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)


# ------------------------------------------------------------------------------ the suite
@dataclass
class SuiteResult:
    suite: Path
    out_dir: Path
    cases: list[CaseResult]
    report: Path
    junit: Path | None = None
    updated: list[str] = field(default_factory=list)
    update: bool = False

    @property
    def exit_code(self) -> int:
        if self.update:
            return EXIT_FAILED if any(c.error for c in self.cases) else EXIT_OK
        return EXIT_OK if all(c.passed for c in self.cases) else EXIT_FAILED


def default_jobs(n_cases: int) -> int:
    return max(1, min(os.cpu_count() or 1, n_cases))


def run_suite(
    suite: str | Path | Suite,
    out_dir: str | Path | None = None,
    *,
    update: bool = False,
    junit: str | Path | None = None,
    only: Iterable[str] | None = None,
    jobs: int | None = None,
    plots: bool = True,
    stream=None,
) -> SuiteResult:
    """Run (the ``only`` cases of) a suite; see the module docstring.  Raises SuiteError for a bad
    suite file before anything runs."""
    stream = stream if stream is not None else sys.stdout
    suite = suite if isinstance(suite, Suite) else load_suite(suite)
    cases = suite.select(only)
    scenarios = check_cases(suite, cases, update)
    out = Path(out_dir) if out_dir is not None else Path("results") / "regress" / suite.path.stem
    out.mkdir(parents=True, exist_ok=True)
    from cosim import registry

    known_plants = registry.names("plant")
    for c, sc in zip(cases, scenarios):
        for p in sorted(plants_used(sc) - set(known_plants)):
            raise SuiteError(f"{suite.path}: case '{c.name}': unknown plant '{p}'; known: {', '.join(known_plants)}")
    build_errors = build_plants(set().union(*(plants_used(s) for s in scenarios)))
    build_errors.update(build_plants(_all_plants() if any("procedure" in s for s in scenarios) else ()))
    width = max(len(c.name) for c in cases)

    results: dict[str, CaseResult] = {}

    def done(r: CaseResult):
        results[r.name] = r
        print(r.line(width), file=stream, flush=True)

    runnable = []
    for c, sc in zip(cases, scenarios):
        used = plants_used(sc) | (set(build_errors) if "procedure" in sc else set())
        failed = [build_errors[p] for p in sorted(used) if p in build_errors]
        if failed:
            done(CaseResult(c.name, "fail", f"run failed: {failed[0]}", error=failed[0], out_dir=str(out / c.name)))
        else:
            runnable.append(c)
    n_jobs = max(1, int(jobs)) if jobs else default_jobs(len(runnable))
    _execute(runnable, out, n_jobs, plots, not update, done)
    ordered = [results[c.name] for c in cases]

    result = SuiteResult(suite.path, out, ordered, out / "report.md", update=update)
    if update:
        by_name = {c.name: c for c in cases}
        print("", file=stream)
        for r in ordered:
            if _update_case(by_name[r.name], r, stream):
                result.updated.append(r.name)
        if result.updated:
            print(f"updated {len(result.updated)} reference(s): {', '.join(result.updated)}", file=stream)
        else:
            print("no reference changed", file=stream)
    write_report(result, suite, n_jobs)
    if junit is not None:
        result.junit = Path(junit)
        write_junit(result, result.junit)
    counts = {k: sum(c.status == k for c in ordered) for k in ("pass", "fail", "new")}
    text = f"{counts['pass']} of {len(ordered)} cases pass"
    if counts["new"]:
        text += f", {counts['new']} new"
    print(f"{text}; report in {result.report}", file=stream)
    return result


def _execute(cases: list[Case], out: Path, jobs: int, plots: bool, reference_required: bool, done) -> None:
    if not cases:
        return
    if jobs <= 1 or len(cases) == 1:
        for c in cases:
            done(run_case(c, out, plots, reference_required))
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    cases = sorted(cases, key=_expected_wall_time, reverse=True)  # longest first: shorter suite
    ctx = multiprocessing.get_context("spawn")  # a clean interpreter: no inherited FMU or thread state
    with ProcessPoolExecutor(max_workers=min(jobs, len(cases)), mp_context=ctx) as pool:
        futures = {pool.submit(run_case, c, out, plots, reference_required): c for c in cases}
        for fut in as_completed(futures):
            c = futures[fut]
            try:
                done(fut.result())
            except BrokenProcessPool:
                msg = "the worker process running this case died (crash in an FMU or out of memory?)"
                done(CaseResult(c.name, "fail", f"run failed: {msg}", error=msg, out_dir=str(out / c.name)))
            except Exception as exc:
                msg = f"{type(exc).__name__}: {exc}"
                done(CaseResult(c.name, "fail", f"run failed: {msg}", error=msg, out_dir=str(out / c.name)))


def _expected_wall_time(case: Case) -> float:
    """The wall time stored with the case's reference by --update (0 when unknown)."""
    try:
        info = json.loads((case.reference / "metrics.json").read_text()).get("_reference", {})
        return float(info.get("wall_time_s") or 0.0)
    except (OSError, ValueError, AttributeError, TypeError):
        return 0.0


# ------------------------------------------------------------------------------ --update
def _update_case(case: Case, r: CaseResult, stream) -> bool:
    """Print what changes for one case, then write its reference; False when nothing is written."""
    say = lambda text: print(text, file=stream)  # noqa: E731
    if r.error:
        say(f"{case.name}: not updated, the run failed: {r.error}")
        return False
    if r.status == "pass":
        say(f"{case.name}: passes; reference kept")
        return False
    out = Path(r.out_dir)
    try:
        new = read_csv(out / "results.csv") if case.compares_signals else None
        new_metrics = json.loads((out / "metrics.json").read_text()) if (out / "metrics.json").is_file() else {}
    except (OSError, ValueError) as exc:
        say(f"{case.name}: not updated, cannot read the new results: {exc}")
        return False
    ref_csv = case.reference / "results.csv"
    old_columns = read_csv(ref_csv).columns[1:] if ref_csv.is_file() and new is not None else None
    if new is None:
        columns = []
    elif case.signals is not None:
        columns = case.signals
    elif old_columns is not None:
        columns = [c for c in old_columns if c in new.data]
    else:
        columns = [c for c in new.columns if c != "time"]
    absent = [c for c in columns if c not in new.data] if new is not None else []
    if absent:
        say(f"{case.name}: not updated, the new results lack {', '.join(absent)}")
        return False
    if r.status == "new":
        span = f", t = {new.time[0]:.6g}..{new.time[-1]:.6g} s" if new is not None and new.time.size else ""
        say(f"{case.name}: new reference {case.reference} ({_plural(len(columns), 'signal')}{span}, "
            f"{_plural(len(case.metrics), 'metric')})")
    else:
        say(f"{case.name}: reference changes:")
        if old_columns is not None:
            added = [c for c in columns if c not in old_columns]
            dropped = [c for c in old_columns if c not in columns]
            if added:
                say(f"  + signals {', '.join(added)}")
            if dropped:
                say(f"  - signals {', '.join(dropped)}")
        for s in r.signals:
            if not s.passed and s.message != "not in the reference (run with --update to add it)":
                say(f"  {s.summary()}")
        for m in r.metrics:
            if not m.passed:
                say(f"  metric {m.name}: {_short(m.ref)} -> {_short(m.new)}")
    metrics = {}
    for m in case.metrics:
        v = metric_value(new_metrics, m)
        if v is not MISSING:
            metrics[m] = v
        else:
            say(f"  metric {m} is not in the new run's metrics.json; not stored")
    case.reference.mkdir(parents=True, exist_ok=True)
    rows = write_csv(ref_csv, columns, new.data, every=case.decimate) if new is not None else 0
    from cosim.runner import package_version, write_metrics

    write_metrics(case.reference / "metrics.json", {
        **metrics,
        "_reference": {
            "case": case.name,
            "scenario": case.scenario.name,
            "scenario_sha256": scenario_digest(case.scenario),
            "overrides": case.overrides,
            "version": package_version(),
            "written_utc": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "end_time": float(new.time[-1]) if new is not None and new.time.size else None,
            "decimate": case.decimate,
            "wall_time_s": round(r.wall_time_s, 2),  # schedules the longest cases first
        },
    })
    wrote = f"{ref_csv} ({rows} rows x {_plural(len(columns), 'signal')}) and " if new is not None else f"{case.reference}/"
    say(f"  wrote {wrote}metrics.json ({_plural(len(metrics), 'metric')})")
    return True


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" + ("" if n == 1 else "s")


def _short(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, list) and len(v) > 4:
        return "[" + ", ".join(_short(x) for x in v[:4]) + ", ...]"
    return str(v)


# ------------------------------------------------------------------------------ reports
def _g(x: float, spec: str = ".3g") -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return ""
    return format(x, spec)


def _md(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def write_report(result: SuiteResult, suite: Suite, jobs: int) -> Path:
    """``out_dir/report.md``: a table of cases, then every failing case's signals, metrics, plots."""
    from cosim.runner import package_version

    out = result.out_dir
    n_pass = sum(c.passed for c in result.cases)
    now = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    lines = [
        f"# Regression report: {suite.path.name}",
        "",
        f"{suite.description}\n" if suite.description else "",
        f"Suite `{suite.path}`, cosim {package_version()}, {now}, {jobs} worker(s). "
        f"**{n_pass} of {len(result.cases)} cases pass.**" + (" (run with --update)" if result.update else ""),
        "",
        "| case | result | worst signal | t [s] | \\|new - ref\\| | tolerance | failing | wall [s] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for c in result.cases:
        w = c.worst
        failing = sum(not s.passed for s in c.signals) + sum(not m.passed for m in c.metrics)
        total = len(c.signals) + len(c.metrics)
        verdict = {"pass": "pass", "fail": "**FAIL**", "new": "new"}[c.status]
        lines.append(
            f"| {c.name} | {verdict} | {w.name if w else ''} | {_g(w.t_worst, '.6g') if w else ''} | "
            f"{_g(w.deviation) if w else ''} | {_g(w.allowed) if w else ''} | {failing} of {total} | "
            f"{c.wall_time_s:.1f} |"
        )
    for c in result.cases:
        if c.passed:
            continue
        lines += ["", f"## {c.name}: {c.status}", "", _md(c.message), ""]
        if c.signals:
            lines += ["| signal | result | worst t [s] | ref | new | \\|new - ref\\| | tolerance | samples out | rule |",
                      "|---|---|---|---|---|---|---|---|---|"]
            for s in c.signals:
                res = "pass" if s.passed else f"**fail**{': ' + _md(s.message) if s.message else ''}"
                lines.append(f"| {s.name} | {res} | {_g(s.t_worst, '.6g')} | {_g(s.ref_value, '.6g')} | "
                             f"{_g(s.new_value, '.6g')} | {_g(s.deviation)} | {_g(s.allowed)} | "
                             f"{s.n_out} of {s.n} | {s.rule} |")
            lines.append("")
        if c.metrics:
            lines += ["| metric | result | reference | new | \\|new - ref\\| | tolerance |", "|---|---|---|---|---|---|"]
            for m in c.metrics:
                res = "pass" if m.passed else f"**fail**{': ' + _md(m.message) if m.message else ''}"
                lines.append(f"| {m.name} | {res} | {_md(_short(m.ref))} | {_md(_short(m.new))} | "
                             f"{_g(m.deviation)} | {_g(m.allowed)} |")
            lines.append("")
        for sig, png in c.plots.items():
            rel = os.path.relpath(png, out)
            lines += [f"![{c.name}: {sig}]({rel})", ""]
        lines.append(f"Run directory: `{os.path.relpath(c.out_dir, out) if c.out_dir else ''}`")
    result.report.parent.mkdir(parents=True, exist_ok=True)
    result.report.write_text("\n".join(lines) + "\n")
    return result.report


def write_junit(result: SuiteResult, path: Path) -> Path:
    """JUnit XML: one <testcase> per case; a comparison failure is <failure>, a failed run <error>."""
    import xml.etree.ElementTree as ET

    n_fail = sum(1 for c in result.cases if c.status != "pass" and not c.error)
    n_err = sum(1 for c in result.cases if c.error)
    total = sum(c.wall_time_s for c in result.cases)
    name = f"cosim.regress.{result.suite.stem}"
    root = ET.Element("testsuites", name=name, tests=str(len(result.cases)), failures=str(n_fail),
                      errors=str(n_err), time=f"{total:.3f}")
    ts = ET.SubElement(root, "testsuite", name=name, tests=str(len(result.cases)), failures=str(n_fail),
                       errors=str(n_err), skipped="0", time=f"{total:.3f}",
                       timestamp=_dt.datetime.now().strftime("%Y-%m-%dT%H:%M:%S"))
    for c in result.cases:
        tc = ET.SubElement(ts, "testcase", classname=name, name=c.name, time=f"{c.wall_time_s:.3f}")
        details = "\n".join([s.summary() for s in c.signals] + [m.summary() for m in c.metrics])
        if c.error:
            el = ET.SubElement(tc, "error", message=c.message, type="RunFailed")
            el.text = details
        elif c.status != "pass":
            el = ET.SubElement(tc, "failure", message=c.message, type="RegressionMismatch")
            el.text = details
        out = ET.SubElement(tc, "system-out")
        out.text = f"{c.message}\n{details}\nrun directory: {c.out_dir}\n"
    ET.indent(root)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ET.ElementTree(root).write(path, encoding="utf-8", xml_declaration=True)
    return path


# ------------------------------------------------------------------------------ CLI
def add_cli(subparsers) -> None:
    p = subparsers.add_parser("regress", help="run a regression suite against stored references")
    p.add_argument("suite", help="suite TOML file ([defaults] and [[case]] tables)")
    p.add_argument("--out", help="results directory (default results/regress/<suite name>)")
    p.add_argument("--update", action="store_true",
                   help="write failing or new cases' results as their references (after printing what changes)")
    p.add_argument("--junit", metavar="FILE", help="also write JUnit XML for CI systems")
    p.add_argument("--case", action="extend", nargs="+", metavar="NAME", help="run only these cases")
    p.add_argument("--jobs", type=int, default=None, metavar="N",
                   help="parallel worker processes (default: cores, at most the number of cases)")
    p.add_argument("--no-plots", action="store_true", help="no PNG of failing signals")
    p.set_defaults(func=run_cli)


def run_cli(args) -> int:
    """``cosim regress``: 0 all cases pass, 1 a case failed, 2 a bad suite file (one line)."""
    try:
        result = run_suite(args.suite, args.out, update=args.update, junit=args.junit, only=args.case,
                           jobs=args.jobs, plots=not args.no_plots)
    except ScenarioError as exc:
        print(f"cosim regress: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    return result.exit_code
