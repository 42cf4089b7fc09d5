"""Scenario figures computed from the recorded series (the ``[metrics]`` table).

Each entry is ``name = { kind = "...", ... }``; the kinds:
- ``quadratic_cost``: integral over [start, end] of (x - x_ref)' Q (x - x_ref) + (u - u_ref)' R (u - u_ref),
  keys ``states``, ``controls`` (lists of ``component.variable``), ``q``, ``r`` (diagonals), ``x_ref``,
  ``u_ref``.  Trapezoidal rule for the states, left rectangles for
  the controls (held over each step by a sampled controller).  Default kind of ``regulation_cost``.
- ``final_norm``: Euclidean norm of ``signals`` (or ``states``) minus ``ref`` at the last row.
  Default kind of ``final_state_norm``.
- ``max``, ``min``, ``mean``, ``std``, ``rms``, ``max_abs``: of one ``signal`` over [start, end];
  ``max_rate``: the largest |d signal / dt|; ``settle_time``: first time after which |signal| stays
  below ``fraction`` (default 0.05) of its peak.  The signal is transformed first:
  ``reference`` r gives signal / r - 1, then ``scale`` multiplies (e.g. 57.2958 for rad -> deg).
"""
from __future__ import annotations

import math

import numpy as np

DEFAULT_KINDS = {"regulation_cost": "quadratic_cost", "final_state_norm": "final_norm"}
SIGNAL_KINDS = {"max", "min", "mean", "std", "rms", "max_abs", "max_rate", "settle_time"}
KEYS = {
    "quadratic_cost": {"kind", "states", "controls", "q", "r", "x_ref", "u_ref", "start", "end"},
    "final_norm": {"kind", "signals", "states", "ref"},
    **{k: {"kind", "signal", "reference", "scale", "start", "end", "fraction"} for k in SIGNAL_KINDS},
}


from cosim.core.errors import InputError, did_you_mean  # noqa: E402


class MetricSpecError(InputError):
    """A [metrics] entry that cannot be computed (bad kind, key or signal name)."""


def validate(metrics: dict, columns: list[str]) -> None:
    """Raise MetricSpecError for unknown kinds/keys or signals that are not recorded."""
    for name, spec in metrics.items():
        where = f"metrics.{name}"
        if not isinstance(spec, dict):
            raise MetricSpecError(f"{where} must be a table, got {spec!r}")
        kind = spec.get("kind", DEFAULT_KINDS.get(name))
        if kind is None:
            raise MetricSpecError(f"{where}: 'kind' is required (one of {', '.join(sorted(KEYS))})")
        if not isinstance(kind, str) or kind not in KEYS:
            raise MetricSpecError(f"{where}: unknown kind '{kind}'{did_you_mean(str(kind), KEYS, 'one of')}")
        unknown = sorted(set(spec) - KEYS[kind])
        if unknown:
            raise MetricSpecError(f"{where}: unknown key(s) {', '.join(unknown)} for kind '{kind}'"
                                  f"{did_you_mean(unknown[0], KEYS[kind])}")
        if kind in SIGNAL_KINDS and not isinstance(spec.get("signal"), str):
            raise MetricSpecError(f"{where}: 'signal' (a 'component.variable' string) is required")
        for key in ("states", "controls", "signals"):
            if key in spec and not (isinstance(spec[key], list) and all(isinstance(s, str) for s in spec[key])):
                raise MetricSpecError(f"{where}.{key} must be a list of 'component.variable' strings")
        for sig in _signals(spec, kind):
            if sig not in columns:
                raise MetricSpecError(f"{where}: '{sig}' is not recorded (add it to output.variables)")
        groups = {"q": "states", "x_ref": "states", "r": "controls", "u_ref": "controls"}
        if kind == "final_norm":
            groups = {"ref": "signals" if "signals" in spec else "states"}
        elif kind != "quadratic_cost":
            groups = {}
        for key, group in groups.items():
            n = len(spec.get(group, []))
            v = spec.get(key)
            if v is not None and not (isinstance(v, list) and len(v) == n
                                      and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)):
                raise MetricSpecError(f"{where}.{key} must be a list of {n} numbers (one per entry of {group})")
        for key in ("reference", "scale", "start", "end", "fraction"):
            v = spec.get(key)
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))):
                raise MetricSpecError(f"{where}.{key} must be a number, got {v!r}")
        if spec.get("reference") == 0:
            raise MetricSpecError(f"{where}.reference must not be zero")


def _signals(spec: dict, kind: str) -> list[str]:
    if kind == "quadratic_cost":
        return list(spec.get("states", [])) + list(spec.get("controls", []))
    if kind == "final_norm":
        return list(spec.get("signals", spec.get("states", [])))
    return [spec["signal"]] if "signal" in spec else []


def compute(metrics: dict, series: dict[str, np.ndarray]) -> dict[str, float]:
    """Values of every [metrics] entry from recorded series (name -> array, with 'time')."""
    out = {}
    t = series["time"]
    for name, spec in metrics.items():
        kind = spec.get("kind", DEFAULT_KINDS.get(name))
        out[name] = float(_compute(kind, spec, t, series))
    return out


def _window(spec, t):
    start = spec.get("start", -math.inf)
    end = spec.get("end", math.inf)
    return (t >= start - 1e-12) & (t <= end + 1e-12)


def _compute(kind, spec, t, s):
    if t.size == 0:
        return float("nan")
    if kind == "quadratic_cost":
        m = _window(spec, t)
        X = np.column_stack([s[k][m] for k in spec.get("states", [])]) if spec.get("states") else np.zeros((m.sum(), 0))
        U = np.column_stack([s[k][m] for k in spec.get("controls", [])]) if spec.get("controls") else np.zeros((m.sum(), 0))
        q = np.asarray(spec.get("q", np.ones(X.shape[1])), float)
        r = np.asarray(spec.get("r", np.ones(U.shape[1])), float)
        X = X - np.asarray(spec.get("x_ref", np.zeros(X.shape[1])), float)
        U = U - np.asarray(spec.get("u_ref", np.zeros(U.shape[1])), float)
        if m.sum() < 2:
            return 0.0
        tw = t[m]
        # states are continuous: trapezoidal rule; controls are held over [t_k, t_k+1) by the
        # sampled controller that produced them: left rectangle rule, exact for a zero-order hold
        state_part = np.trapezoid(X ** 2 @ q, tw)
        control_part = np.sum((U[:-1] ** 2 @ r) * np.diff(tw))
        return float(state_part + control_part)
    if kind == "final_norm":
        sig = spec.get("signals", spec.get("states", []))
        v = np.array([s[k][-1] for k in sig]) - np.asarray(spec.get("ref", np.zeros(len(sig))), float)
        return float(np.linalg.norm(v))
    x = s[spec["signal"]].astype(float)
    if "reference" in spec:
        x = x / float(spec["reference"]) - 1.0
    x = x * float(spec.get("scale", 1.0))
    m = _window(spec, t)
    xw, tw = x[m], t[m]
    if xw.size == 0:
        return float("nan")
    if kind == "max":
        return xw.max()
    if kind == "min":
        return xw.min()
    if kind == "mean":
        return xw.mean()
    if kind == "std":
        return xw.std()
    if kind == "rms":
        return math.sqrt(float(np.mean(xw ** 2)))
    if kind == "max_abs":
        return np.abs(xw).max()
    if kind == "max_rate":
        return float(np.abs(np.diff(xw) / np.diff(tw)).max()) if xw.size > 1 else 0.0
    if kind == "settle_time":
        a = np.abs(xw)
        thr = float(spec.get("fraction", 0.05)) * a.max()
        above = np.nonzero(a > thr)[0]
        if above.size == 0:
            return tw[0]
        last = above[-1]
        return tw[min(last + 1, tw.size - 1)]
    raise ValueError(kind)
