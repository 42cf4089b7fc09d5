"""FMI 3.0 Scheduled Execution of one clocked FMU: a synchronous scheduler (the importer decides
when each model partition runs; FMI 3.0 sec. 5).

``run_scheduled(path, stop_time, triggered)`` instantiates the FMU for Scheduled Execution
(fmpy's ``FMU3ScheduledExecution`` with a ``clockUpdate`` callback of our own) and, at every
tick time from the start to before ``stop_time``:

- activates the model partition of every input clock due then, in the order of their
  ``priority`` (smaller value first): periodic clocks (``intervalDecimal``, ``shiftDecimal``)
  tick at shift + k interval, triggered clocks at the times given in ``triggered`` (s);
- after the FMU signalled ``clockUpdate``, reads the intervals of its countdown clocks
  (``fmi3GetIntervalDecimal``) and activates one whose qualifier is ``fmi3IntervalChanged`` that
  interval later (at once for 0);
- reads the outputs that are not clocks (Int32, Float64, Boolean) and the output clocks'
  states (1 ticked, 0 not), one row per tick time.

Partitions run one after another in this thread (no preemption: the lock callbacks do nothing).
This is what the Reference FMUs' ``scs_synchronous`` example does for their ``Clocks`` model.
``cosim run`` runs such an FMU among others through ``cosim.fmi.scheduled_component``.
"""
from __future__ import annotations

import math
import os
import shutil
from ctypes import c_double, c_int, c_uint32
from pathlib import Path

from cosim.core.errors import ComponentError
from cosim.fmi.description import FMUInputError

_INTERVAL_CHANGED = 2  # fmi3IntervalChanged


def clock_attributes(path: Path) -> dict[str, dict[str, str]]:
    """Each Clock variable's XML attributes by name (fmpy leaves intervalDecimal, shiftDecimal
    and priority unread)."""
    import xml.etree.ElementTree as ET
    import zipfile

    with zipfile.ZipFile(path) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    return {c.get("name", ""): dict(c.attrib) for c in root.iter("Clock")}


def _clocks(md) -> tuple[list, list, list]:
    """(input clocks, countdown input clocks, output clocks) of a model description."""
    clocks = [v for v in md.modelVariables if v.type == "Clock"]
    inputs = [v for v in clocks if v.causality == "input"]
    countdown = [v for v in inputs if getattr(v, "intervalVariability", None) == "countdown"]
    return inputs, countdown, [v for v in clocks if v.causality == "output"]


def _open(path: Path, md, on_update):
    """An instantiated, initialised fmpy FMU3ScheduledExecution calling ``on_update()``."""
    fmu = instantiate(path, md, on_update)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    return fmu


def instantiate(path: Path, md, on_update, logger=None):
    """An instantiated fmpy FMU3ScheduledExecution calling ``on_update()`` at a clockUpdate
    (``logger(env, status, category, message)``: its log messages; default: printed)."""
    from fmpy.fmi3 import (
        FMU3ScheduledExecution,
        fmi3Boolean,
        fmi3ClockUpdateCallback,
        fmi3InstanceEnvironment,
        fmi3LockPreemptionCallback,
        fmi3LogMessageCallback,
        fmi3UnlockPreemptionCallback,
        printLogMessage,
    )

    from cosim.fmi.loading import unpack  # lazy: pulls fmpy

    # bounded and checked as every FMU cosim unpacks (cosim.core.limits), into the run's scratch
    unzipdir = unpack(Path(path), "scheduled")
    try:
        fmu = FMU3ScheduledExecution(guid=md.guid, unzipDirectory=unzipdir,
                                     modelIdentifier=md.scheduledExecution.modelIdentifier,
                                     instanceName="scheduled")
    except Exception as exc:  # no binary for this platform, a library that does not load
        shutil.rmtree(unzipdir, ignore_errors=True)
        raise ComponentError(f"cannot instantiate: {exc}") from None
    keep = (fmi3LogMessageCallback(logger or printLogMessage),
            fmi3ClockUpdateCallback(lambda env: on_update()),
            fmi3LockPreemptionCallback(lambda: None), fmi3UnlockPreemptionCallback(lambda: None))
    fmu._callbacks = keep  # kept alive as long as the instance
    fmu.component = fmu.fmi3InstantiateScheduledExecution(
        b"scheduled", md.guid.encode(), (os.path.join(fmu.unzipDirectory, "resources") + os.sep).encode(),
        fmi3Boolean(False), fmi3Boolean(False), fmi3InstanceEnvironment(), *keep)
    if not fmu.component:
        shutil.rmtree(unzipdir, ignore_errors=True)
        raise FMUInputError(f"FMU {path.name}: fmi3InstantiateScheduledExecution failed")
    return fmu


def tick_times(md, attrs: dict, stop_time: float, triggered: dict[str, list[float]]) -> dict[float, list]:
    """Tick time (s) -> the input clocks (fmpy variables) due then, in priority order;
    countdown clocks are left out (the FMU sets their intervals while it runs)."""
    inputs, countdown, _ = _clocks(md)
    by_name = {v.name: v for v in inputs}
    unknown = set(triggered) - set(by_name)
    if unknown:
        raise FMUInputError(f"not input clocks of the FMU: {', '.join(sorted(unknown))}")
    due: dict[float, list] = {}
    for v in inputs:
        if v in countdown:
            continue
        a = attrs.get(v.name, {})
        interval = a.get("intervalDecimal")
        times = list(triggered.get(v.name, []))
        if interval and v.name not in triggered:
            shift, k = float(a.get("shiftDecimal", 0.0)), 0
            while shift + k * float(interval) < stop_time - 1e-12:
                times.append(shift + k * float(interval))
                k += 1
        for t in times:
            due.setdefault(round(float(t), 12), []).append(v)
    for clocks in due.values():
        clocks.sort(key=lambda v: int(attrs.get(v.name, {}).get("priority", 0)))
    return due


def run_scheduled(path: Path, stop_time: float, triggered: dict[str, list[float]] | None = None):
    """Run a Scheduled Execution FMU: (column names, rows) with one row [t, outputs...,
    output clocks...] per tick time (see the module docstring)."""
    from fmpy import read_model_description

    path = Path(path)
    md = read_model_description(str(path))
    if md.scheduledExecution is None:
        raise FMUInputError(f"FMU {path.name} has no ScheduledExecution interface")
    _, countdown, out_clocks = _clocks(md)
    outputs = [v for v in md.modelVariables if v.causality == "output" and v.type != "Clock"]
    updated = []
    fmu = _open(path, md, lambda: updated.append(True))
    due = tick_times(md, clock_attributes(path), stop_time, triggered or {})
    rows = []
    try:
        while due:
            t = min(due)
            clocks = due.pop(t)
            for v in clocks:  # a countdown clock due at once is appended and run at t too
                updated.clear()
                fmu.activateModelPartition(v.valueReference, t)
                if updated:
                    clocks += _countdowns(fmu, countdown, t, due)
            ticked = [float(x) for x in fmu.getClock([v.valueReference for v in out_clocks])] \
                if out_clocks else []
            rows.append([t, *_outputs(fmu, outputs), *ticked])
    finally:
        fmu.terminate()
        fmu.freeInstance()
        shutil.rmtree(fmu.unzipDirectory, ignore_errors=True)   # the folder _open unpacked
    return ["time", *(v.name for v in outputs), *(v.name for v in out_clocks)], rows


def _countdowns(fmu, countdown: list, t: float, due: dict[float, list]) -> list:
    """After a clockUpdate: the countdown clocks whose interval the FMU just set (qualifier
    changed) and that are due at once; later ones are added to ``due``."""
    if not countdown:
        return []
    n = len(countdown)
    iv, q = (c_double * n)(), (c_int * n)()
    fmu.getIntervalDecimal((c_uint32 * n)(*(v.valueReference for v in countdown)), iv, q)
    now = []
    for v, interval, qualifier in zip(countdown, iv, q):
        if qualifier != _INTERVAL_CHANGED or not math.isfinite(interval):
            continue
        when = round(t + float(interval), 12)
        if when <= t:
            now.append(v)
        else:
            due.setdefault(when, []).append(v)
    return now


def _outputs(fmu, outputs: list) -> list[float]:
    """The non-clock outputs' values, as floats."""
    getters = {"Int32": fmu.getInt32, "Float64": fmu.getFloat64, "Boolean": fmu.getBoolean}
    values = []
    for v in outputs:
        get = getters.get(v.type)
        values.append(float(get([v.valueReference])[0]) if get else math.nan)
    return values
