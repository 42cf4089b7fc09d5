"""Declare the ``min``/``max`` of Real variables in a built FMU's modelDescription.xml
(pythonfmu 0.7 cannot).

``annotate_limits(root, limits)`` sets ``min`` and ``max`` on each named Real variable and moves a
declared ``start`` outside that range onto the nearest bound (fmpy's validation rejects a start
outside [min, max]; ``cosim wrap mujoco`` declares an actuator's ``ctrlrange``, which MuJoCo
clamps the control to anyway, so the clamped start is the value the model acts on).
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from typing import Mapping

from cosim.fmi.step_constraint import rewrite_description


def annotate_limits(root: ET.Element, limits: Mapping[str, tuple[float, float]]) -> None:
    """Write ``limits`` (variable -> (min, max)) into a parsed FMI 2.0 model description (in
    place).  ValueError for a variable that is not Real or absent, or min > max."""
    reals = {sv.get("name"): sv.find("Real") for sv in root.iter("ScalarVariable")}
    for var, (lo, hi) in limits.items():
        real = reals.get(var)
        if real is None:
            raise ValueError(f"limits: '{var}' is not a Real variable of {root.get('modelName')}")
        lo, hi = float(lo), float(hi)
        if not lo <= hi:
            raise ValueError(f"limits: '{var}' has min {lo} > max {hi}")
        if math.isfinite(lo):
            real.set("min", repr(lo))
        if math.isfinite(hi):
            real.set("max", repr(hi))
        start = real.get("start")
        if start is not None and not lo <= float(start) <= hi:
            real.set("start", repr(min(max(float(start), lo), hi)))


def declare_limits(fmu, limits: Mapping[str, tuple[float, float]]) -> None:
    """Rewrite the FMU archive at ``fmu`` with the limits declared (see ``annotate_limits``)."""
    rewrite_description(fmu, lambda root: annotate_limits(root, limits))
