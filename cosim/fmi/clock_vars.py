"""The Clock variables of an FMI 3.0 FMU and when its time-based input clocks tick.

``read_clocks(path, md)`` gives one ``ClockVar`` per Clock variable (name, value reference,
causality, intervalVariability, intervalDecimal, shiftDecimal, priority: fmpy 0.3 leaves the
last three unread, so they come from the XML), ``clocked_names(md)`` the variables that belong
to a clock (their ``clocks`` attribute), and ``input_ticks`` the tick times of the input clocks
that the importer activates by time (s):

- periodic clocks (``intervalVariability`` constant or fixed, ``intervalDecimal`` given): at
  ``shift + k interval`` from the start time to before the stop time;
- triggered clocks: at the times the scenario lists (``clock_ticks``), or never;
- countdown clocks: none known in advance (the FMU sets their interval while it runs).

What is not supported raises ``FMUInputError`` with one line: tunable and changing intervals,
interval fractions without a decimal interval, clocks named in ``clock_ticks`` that are not
triggered input clocks.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path

from cosim.fmi.description import FMUInputError

#: intervalVariability values of input clocks the importer activates by time, from the XML
PERIODIC = ("constant", "fixed")


@dataclass(frozen=True)
class ClockVar:
    """One Clock variable: interval and shift in s (None when the XML gives none)."""

    name: str
    vr: int
    causality: str
    variability: str
    interval: float | None = None
    shift: float = 0.0
    priority: int = 0


def read_clocks(path: Path, md) -> dict[str, ClockVar]:
    """Name -> ClockVar of every Clock variable of the FMU at ``path``, in XML order."""
    with zipfile.ZipFile(path) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    clocks = {}
    for c in root.iter("Clock"):
        interval = c.get("intervalDecimal")
        clocks[c.get("name", "")] = ClockVar(
            name=c.get("name", ""), vr=int(c.get("valueReference", "0")),
            causality=c.get("causality", "local"), variability=c.get("intervalVariability", ""),
            interval=float(interval) if interval is not None else None,
            shift=float(c.get("shiftDecimal", "0") or 0.0), priority=int(c.get("priority", "0") or 0))
    return clocks


def clocked_names(md) -> set[str]:
    """Names of the (non-clock) variables that belong to a clock (a ``clocks`` attribute)."""
    return {v.name for v in md.modelVariables if v.type != "Clock" and getattr(v, "clocks", None)}


def check_clocks(name: str, clocks: dict[str, ClockVar], given: dict[str, list]) -> None:
    """FMUInputError for clocks this importer cannot drive, and for ``given`` (the scenario's
    ``clock_ticks``: clock -> tick times, s) naming anything but a triggered input clock."""
    for c in clocks.values():
        if c.causality != "input":
            continue
        if c.variability in ("tunable", "changing"):
            raise FMUInputError(f"FMU '{name}': input clock {c.name} has intervalVariability "
                                f"'{c.variability}', which is not supported (constant, fixed, "
                                "triggered and countdown clocks are)")
        if c.variability in PERIODIC and (c.interval is None or not c.interval > 0):
            raise FMUInputError(f"FMU '{name}': input clock {c.name} is {c.variability} without "
                                "a positive intervalDecimal (interval fractions are not supported)")
    for key, times in given.items():
        c = clocks.get(key)
        if c is None or c.causality != "input" or c.variability != "triggered":
            raise FMUInputError(f"FMU '{name}': clock_ticks.{key} is not a triggered input clock "
                                f"of the FMU (those are: {', '.join(triggered(clocks)) or 'none'})")
        if not isinstance(times, list) or not all(
                isinstance(t, (int, float)) and math.isfinite(t) for t in times):
            raise FMUInputError(f"FMU '{name}': clock_ticks.{key} must be a list of times in s")


def triggered(clocks: dict[str, ClockVar]) -> list[str]:
    """Names of the triggered input clocks."""
    return [c.name for c in clocks.values() if c.causality == "input" and c.variability == "triggered"]


def input_ticks(clocks: dict[str, ClockVar], given: dict[str, list], start: float,
                stop: float) -> dict[str, list[float]]:
    """Input clock name -> its tick times known in advance in [start, stop) (s), sorted."""
    ticks: dict[str, list[float]] = {}
    for c in clocks.values():
        if c.causality != "input":
            continue
        if c.name in given:
            ticks[c.name] = sorted(float(t) for t in given[c.name] if start <= t < stop)
        elif c.variability in PERIODIC and c.interval:
            k = max(0, math.ceil((start - c.shift) / c.interval - 1e-9))
            times = []
            while c.shift + k * c.interval < stop - 1e-9 * c.interval:
                times.append(c.shift + k * c.interval)
                k += 1
            ticks[c.name] = times
    return ticks


class ClockedComponent:
    """What the clocked components share (mixed in before ``Component``): ``is_clocked``,
    the ticks known in advance, the ticks counted per input clock (``metrics``:
    ``clock_ticks``).  The class sets ``clocks`` and ``clock_ticks``."""

    is_clocked = True
    clocks: dict[str, ClockVar] = {}
    clock_ticks: dict[str, list] = {}

    def known_ticks(self, start: float, stop: float) -> dict[str, list[float]]:
        """Input clock -> its tick times in [start, stop) known in advance (s)."""
        return input_ticks(self.clocks, self.clock_ticks, start, stop)

    def count_ticks(self, active: list[str]) -> None:
        """Count one tick of each input clock in ``active``."""
        counts = self.__dict__.setdefault("_tick_counts", {})
        for clock in active:
            counts[clock] = counts.get(clock, 0) + 1

    def metrics(self) -> dict:
        return {"clock_ticks": dict(self.__dict__.get("_tick_counts", {}))}
