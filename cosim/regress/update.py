"""``cosim regress --update``: print what changes for a case, then write its results as its reference.

Only failing or new cases are written (passing cases keep their reference); the reference holds the
compared signals, every ``decimate``-th row (plus the last), the compared metrics and a
``_reference`` record (scenario digest, overrides, version, wall time).
"""
from __future__ import annotations

import datetime as _dt
import json
from pathlib import Path

from cosim.regress.compare import MISSING, metric_value, read_csv, write_csv
from cosim.regress.judge import CaseResult, plural, scenario_digest
from cosim.regress.suite import Case


def short(v) -> str:
    """A value for one line of text: floats to 6 digits, long lists cut after 4 entries."""
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, list) and len(v) > 4:
        return "[" + ", ".join(short(x) for x in v[:4]) + ", ...]"
    return str(v)


def update_case(case: Case, r: CaseResult, stream) -> bool:
    """Print what changes for one case, then write its reference; False when nothing is written."""
    def say(text):
        print(text, file=stream)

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
    columns = _columns(case, new, old_columns)
    absent = [c for c in columns if c not in new.data] if new is not None else []
    if absent:
        say(f"{case.name}: not updated, the new results lack {', '.join(absent)}")
        return False
    _say_changes(case, r, new, columns, old_columns, say)
    metrics = {}
    for m in case.metrics:
        v = metric_value(new_metrics, m)
        if v is not MISSING:
            metrics[m] = v
        else:
            say(f"  metric {m} is not in the new run's metrics.json; not stored")
    case.reference.mkdir(parents=True, exist_ok=True)
    rows = write_csv(ref_csv, columns, new.data, every=case.decimate) if new is not None else 0
    _write_reference_metrics(case, r, new, metrics)
    wrote = f"{ref_csv} ({rows} rows x {plural(len(columns), 'signal')}) and " if new is not None else f"{case.reference}/"
    say(f"  wrote {wrote}metrics.json ({plural(len(metrics), 'metric')})")
    return True


def _columns(case: Case, new, old_columns) -> list[str]:
    """The signals the new reference stores: the case's list, else the old reference's, else all."""
    if new is None:
        return []
    if case.signals is not None:
        return case.signals
    if old_columns is not None:
        return [c for c in old_columns if c in new.data]
    return [c for c in new.columns if c != "time"]


def _say_changes(case: Case, r: CaseResult, new, columns, old_columns, say) -> None:
    if r.status == "new":
        span = f", t = {new.time[0]:.6g}..{new.time[-1]:.6g} s" if new is not None and new.time.size else ""
        say(f"{case.name}: new reference {case.reference} ({plural(len(columns), 'signal')}{span}, "
            f"{plural(len(case.metrics), 'metric')})")
        return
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
            say(f"  metric {m.name}: {short(m.ref)} -> {short(m.new)}")


def _write_reference_metrics(case: Case, r: CaseResult, new, metrics: dict) -> None:
    from cosim.run.scenario_runner import package_version, write_metrics  # lazy: pulls pyarrow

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
