"""Gain-scheduled NMPC state weights: the diagonal of Q interpolated in a scheduling variable.

``WeightSchedule(points, table, variable, read)``: at a scheduling value s, every weight is
``numpy.interp(s, points, table[:, i])`` (linear between the points, clamped to the first /
last row outside them).  ``points`` (n,) strictly increasing, in the variable's unit;
``table`` (n, nx) the weights at the points; ``read(t, x)`` returns the current value of the
variable (t in s, x the measured state (nx,)).  The NMPC passes the result as the NLP parameter
q (``cosim.controllers.mpc.transcription``, ``q_parameter``), so the NLP is built once.

``parse_weight_schedule(spec, names, base, variables)``: the scenario form

    weight_schedule = {variable = "wind", points = [15, 18, 22], pitch_rate = [1, 3, 10]}
    weight_schedule = {variable = "wind", points = [15, 22], q_scaled = [[...nx...], [...nx...]]}

(per-entry lists, one value per point, the other entries constant at ``base``; or whole rows)
-> (variable, points (n,), table (n, nx)), or ValueError with one line naming what is wrong.
"""
from __future__ import annotations

from typing import Callable, Mapping, Sequence

import numpy as np


class WeightSchedule:
    """Diagonal weights interpolated (clamped) in one scheduling variable; see module docstring."""

    def __init__(self, points, table, variable: str, read: Callable[[float, np.ndarray], float]):
        self.points = np.asarray(points, float).reshape(-1)
        self.table = np.asarray(table, float).reshape(self.points.size, -1)
        self.variable, self._read = variable, read

    def at(self, s: float) -> np.ndarray:
        """The weights (nx,) at the scheduling value s."""
        return np.array([np.interp(float(s), self.points, col) for col in self.table.T])

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        return self.at(float(self._read(t, x)))


def parse_weight_schedule(spec: Mapping, names: Sequence[str], base: Sequence[float],
                          variables: Sequence[str]) -> tuple[str, np.ndarray, np.ndarray]:
    """(variable, points (n,), table (n, nx)) of the scenario form; ``names``: the state names
    (per-entry keys), ``base``: the constant weights of the entries not scheduled, ``variables``:
    the allowed scheduling variables.  ValueError (one line) on a bad schedule."""
    if not isinstance(spec, Mapping):
        raise ValueError(f"weight_schedule must be a table {{variable, points, ...}}, got {spec!r}")
    spec = dict(spec)
    variable = spec.pop("variable", None)
    if variable not in variables:
        raise ValueError(f"weight_schedule.variable must be one of {', '.join(variables)}, "
                         f"got {variable!r}")
    try:
        points = np.asarray(spec.pop("points"), float).reshape(-1)
    except (KeyError, TypeError, ValueError):
        raise ValueError("weight_schedule.points must be a list of numbers") from None
    n, nx = points.size, len(names)
    if n < 1 or not np.all(np.isfinite(points)) or np.any(np.diff(points) <= 0):
        raise ValueError(f"weight_schedule.points must be strictly increasing and finite, "
                         f"got {points.tolist()}")
    unknown = sorted(set(spec) - set(names) - {"q_scaled"})
    if unknown:
        raise ValueError(f"weight_schedule: unknown key(s) {', '.join(unknown)} (use q_scaled "
                         f"or state names: {', '.join(names)})")
    if "q_scaled" in spec:
        if len(spec) > 1:
            raise ValueError("weight_schedule: give either q_scaled rows or per-state lists, "
                             "not both")
        try:
            table = np.asarray(spec["q_scaled"], float)
        except (TypeError, ValueError):
            raise ValueError("weight_schedule.q_scaled must be a list of rows of numbers") from None
        if table.shape != (n, nx):
            raise ValueError(f"weight_schedule.q_scaled must have {n} rows (one per point) of "
                             f"{nx} values, got shape {table.shape}")
    else:
        if not spec:
            raise ValueError("weight_schedule: no weights given (q_scaled rows or per-state "
                             "lists)")
        table = np.tile(np.asarray(base, float), (n, 1))
        for key, values in spec.items():
            try:
                v = np.asarray(values, float).reshape(-1)
            except (TypeError, ValueError):
                raise ValueError(f"weight_schedule.{key} must be a list of numbers") from None
            if v.size != n:
                raise ValueError(f"weight_schedule.{key} needs {n} values (one per point), "
                                 f"got {v.size}")
            table[:, list(names).index(key)] = v
    if not np.all(np.isfinite(table)) or np.any(table < 0):
        raise ValueError("weight_schedule: weights must be finite and >= 0")
    return str(variable), points, table
