"""Comparison maths for regression: a new result against a stored reference.

Rules (per sample of the reference's time grid, the new result linearly interpolated onto it):
- ``rtol``/``atol``: ``|new - ref| <= atol + rtol * |ref|``;
- ``band`` (the FMI cross-check rule, as FMPy's ``validate_signal``): ``|new - ref| <= atol +
  band * (max(ref) - min(ref))``; a constant reference uses ``band * |ref|`` (0.5 if it is 0).
A new result that does not cover the reference's time span (a shorter run, a different start or
end time) fails and says so; a non-finite new value fails at its sample.
Scalars (``metrics.json`` entries) use the rtol/atol rule; lists compare element-wise, strings
and booleans by equality.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Tolerance:
    """``rtol``, ``atol`` (units of the signal); ``band`` (fraction of the reference's range)
    replaces the rtol term when it is set."""

    rtol: float = 1e-3
    atol: float = 1e-6
    band: float | None = None

    def allowed(self, ref: np.ndarray) -> np.ndarray:
        """Allowed |new - ref| at each reference sample (same shape as ``ref``)."""
        ref = np.asarray(ref, dtype=float)
        if self.band is None:
            return self.atol + self.rtol * np.abs(ref)
        finite = ref[np.isfinite(ref)]
        lo, hi = (finite.min(), finite.max()) if finite.size else (0.0, 0.0)
        if hi > lo:
            width = self.band * (hi - lo)
        else:
            width = 0.5 if lo == 0 else self.band * abs(lo)
        return np.full(ref.shape, self.atol + width)

    def describe(self) -> str:
        if self.band is not None:
            return f"band {self.band:g} of range (+ atol {self.atol:g})"
        return f"rtol {self.rtol:g}, atol {self.atol:g}"


def time_tolerance(t: float) -> float:
    """Two times closer than this (s) are the same communication point."""
    return 1e-9 * max(1.0, abs(t))


def coverage_problem(t_ref: np.ndarray, t_new: np.ndarray) -> str | None:
    """Why the new time grid cannot be compared over the whole reference span, or None."""
    if t_new.size == 0:
        return "the new run recorded no rows"
    if t_ref.size == 0:
        return "the reference has no rows"
    problems = []
    if abs(t_new[0] - t_ref[0]) > time_tolerance(t_ref[0]):
        problems.append(f"run starts at t = {t_new[0]:.6g} s, reference at {t_ref[0]:.6g} s")
    if abs(t_new[-1] - t_ref[-1]) > time_tolerance(t_ref[-1]):
        word = "shorter" if t_new[-1] < t_ref[-1] else "longer"
        problems.append(f"run ends at t = {t_new[-1]:.6g} s, reference at {t_ref[-1]:.6g} s ({word} run)")
    return "; ".join(problems) or None


def on_grid(t_ref: np.ndarray, t_new: np.ndarray, y_new: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(values of the new signal at the reference times, mask of reference samples the new run
    covers).  Linear interpolation; samples outside the new run's span are NaN and uncovered."""
    t_ref = np.asarray(t_ref, float)
    covered = np.zeros(t_ref.shape, bool)
    y = np.full(t_ref.shape, np.nan)
    if t_new.size == 0:
        return y, covered
    covered = (t_ref >= t_new[0] - time_tolerance(t_new[0])) & (t_ref <= t_new[-1] + time_tolerance(t_new[-1]))
    if t_new.size == 1:
        y[covered] = y_new[0]
    else:
        y[covered] = np.interp(t_ref[covered], t_new, y_new)
    return y, covered


@dataclass
class SignalComparison:
    """Outcome for one signal.  ``ratio`` = deviation / allowed at the worst sample (<= 1 passes);
    ``n_out`` samples of ``n`` are outside the tolerance; ``message`` says why it failed."""

    name: str
    passed: bool
    message: str = ""
    t_worst: float = math.nan
    deviation: float = math.nan
    allowed: float = math.nan
    ref_value: float = math.nan
    new_value: float = math.nan
    ratio: float = math.nan
    n_out: int = 0
    n: int = 0
    rule: str = ""

    def summary(self) -> str:
        """One line: the worst sample, or why there is none."""
        if math.isnan(self.t_worst):
            return f"{self.name}: {self.message}"
        dev = "non-finite" if not math.isfinite(self.deviation) else f"{self.deviation:.3g}"
        if self.passed:
            return (f"{self.name} at t = {self.t_worst:.6g} s: |new - ref| = {dev}, "
                    f"{100 * self.ratio:.3g} % of tolerance {self.allowed:.3g}")
        text = (f"{self.name} at t = {self.t_worst:.6g} s: |new - ref| = {dev} > tolerance {self.allowed:.3g}"
                f" (ref {self.ref_value:.6g}, new {self.new_value:.6g}; {self.n_out} of {self.n} samples out)")
        return f"{text}; {self.message}" if self.message else text


def compare_signal(name: str, t_ref, y_ref, t_new, y_new, tol: Tolerance) -> SignalComparison:
    """Compare one signal on the reference's time grid (see the module docstring)."""
    t_ref, y_ref = np.asarray(t_ref, float), np.asarray(y_ref, float)
    t_new, y_new = np.asarray(t_new, float), np.asarray(y_new, float)
    res = SignalComparison(name, True, n=int(t_ref.size), rule=tol.describe())
    problem = coverage_problem(t_ref, t_new)
    y, covered = on_grid(t_ref, t_new, y_new)
    if not covered.any():
        res.passed, res.message = False, problem or "no overlap in time"
        return res
    allowed = tol.allowed(y_ref)
    dev = np.abs(y - y_ref)
    dev = np.where(np.isfinite(dev) | ~covered, dev, np.inf)  # NaN/inf in the new run: out
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(allowed > 0, dev / allowed, np.where(dev > 0, np.inf, 0.0))
    ratio = np.where(np.isnan(ratio), np.inf, ratio)
    ratio = np.where(covered, ratio, -np.inf)
    both_nan = covered & np.isnan(y_ref) & np.isnan(y)  # a NaN in the reference matched by a NaN
    ratio = np.where(both_nan, 0.0, ratio)
    i = int(np.argmax(ratio))
    out = covered & (ratio > 1.0)
    res.t_worst = float(t_ref[i])
    res.deviation = float(dev[i])
    res.allowed = float(allowed[i])
    res.ref_value, res.new_value = float(y_ref[i]), float(y[i])
    res.ratio = float(ratio[i])
    res.n_out = int(out.sum())
    if res.n_out:
        res.passed = False
    if problem:
        res.passed, res.message = False, problem
    return res


@dataclass
class MetricComparison:
    """Outcome for one scalar of metrics.json."""

    name: str
    passed: bool
    ref: Any = None
    new: Any = None
    deviation: float = math.nan
    allowed: float = math.nan
    message: str = ""

    def summary(self) -> str:
        if self.message:
            return f"metric {self.name}: {self.message}"
        verdict = "<=" if self.passed else ">"
        return (f"metric {self.name} = {_fmt(self.new)}, reference {_fmt(self.ref)}: "
                f"|new - ref| = {self.deviation:.3g} {verdict} tolerance {self.allowed:.3g}")


MISSING = object()


def metric_value(metrics: dict, name: str) -> Any:
    """``metrics[name]``, or for a dotted name ``metrics["ctrl"]["iterations"]``; MISSING if absent."""
    if name in metrics:
        return metrics[name]
    d: Any = metrics
    for part in name.split("."):
        if not isinstance(d, dict) or part not in d:
            return MISSING
        d = d[part]
    return d


def compare_metric(name: str, ref_metrics: dict, new_metrics: dict, tol: Tolerance) -> MetricComparison:
    ref = metric_value(ref_metrics, name)
    new = metric_value(new_metrics, name)
    if ref is MISSING:
        return MetricComparison(name, False, None, None if new is MISSING else new,
                                message="not in the reference metrics.json (run with --update to add it)")
    if new is MISSING:
        return MetricComparison(name, False, ref, None, message="missing from the new run's metrics.json")
    res = MetricComparison(name, True, ref, new)
    if isinstance(ref, (str, bool)) or isinstance(new, (str, bool)) or ref is None or new is None:
        res.passed = ref == new
        res.deviation, res.allowed = (0.0 if res.passed else math.inf), 0.0
        if not res.passed:
            res.message = f"is {_fmt(new)}, reference {_fmt(ref)}"
        return res
    try:
        r = np.asarray(_num(ref), float)
        n = np.asarray(_num(new), float)
    except (TypeError, ValueError):
        res.passed = ref == new
        res.message = "" if res.passed else f"is {_fmt(new)}, reference {_fmt(ref)}"
        return res
    if r.shape != n.shape:
        res.passed = False
        res.message = f"has shape {n.shape}, reference {r.shape}"
        return res
    allowed = tol.atol + tol.rtol * np.abs(r)
    dev = np.abs(n - r)
    both_nan = np.isnan(r) & np.isnan(n)
    dev = np.where(both_nan, 0.0, np.where(np.isfinite(dev), dev, np.inf))
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(allowed > 0, dev / allowed, np.where(dev > 0, np.inf, 0.0))
    ratio = np.where(np.isnan(ratio), np.inf, ratio)
    i = int(np.argmax(ratio)) if ratio.size else 0
    res.deviation = float(dev.flat[i]) if dev.size else 0.0
    res.allowed = float(np.asarray(allowed).flat[i]) if dev.size else 0.0
    res.passed = bool(np.all(ratio <= 1.0))
    return res


def _num(v):
    """JSON numbers back from their spellings: None -> NaN, "inf"/"-inf" strings -> inf."""
    if v is None:
        return math.nan
    if isinstance(v, str):
        return float(v)
    if isinstance(v, (list, tuple)):
        return [_num(x) for x in v]
    return v


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return repr(v) if isinstance(v, str) else str(v)


# ------------------------------------------------------------------------------ CSV files
@dataclass
class Table:
    """Columns of a results CSV: ``columns`` in file order (the first is ``time``)."""

    columns: list[str]
    data: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def time(self) -> np.ndarray:
        return self.data["time"]


def read_csv(path: Path) -> Table:
    """A results.csv as arrays (header line, then numbers; 'nan'/'inf' allowed)."""
    path = Path(path)
    with open(path, newline="") as fh:
        reader = csv.reader(fh)
        try:
            header = [h.strip() for h in next(reader)]
        except StopIteration:
            raise ValueError(f"{path}: empty file") from None
        rows = [r for r in reader if r]
    if not header or header[0] != "time":
        raise ValueError(f"{path}: the first column must be 'time', got {header[:1]}")
    try:
        a = np.array([[float(x) for x in r] for r in rows], dtype=float).reshape(len(rows), -1)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    if rows and a.shape[1] != len(header):
        raise ValueError(f"{path}: rows have {a.shape[1]} values, header has {len(header)} columns")
    if not rows:
        a = np.zeros((0, len(header)))
    return Table(header, {name: a[:, i] for i, name in enumerate(header)})


def write_csv(path: Path, columns: list[str], data: dict[str, np.ndarray], every: int = 1,
              digits: int = 10) -> int:
    """Write ``time`` + ``columns``, every ``every``-th row plus the last; returns rows written.
    ``digits`` significant digits keep references small and diff-friendly."""
    t = np.asarray(data["time"], float)
    idx = np.arange(0, t.size, max(1, int(every)))
    if t.size and idx[-1] != t.size - 1:
        idx = np.append(idx, t.size - 1)
    names = ["time"] + [c for c in columns if c != "time"]
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fmt = f".{digits}g"
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(names)
        for i in idx:
            w.writerow([_cell(data[n][i], fmt) for n in names])
    return int(idx.size)


def _cell(x: float, fmt: str) -> str:
    x = float(x)
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return format(x, fmt)
