"""Python components that ride along into the child of ``cosim.master.isolation_group``.

A run of isolated FMUs with Python components (controllers, sources) in the loop would pay one
round trip to the FMU's process per communication step.  Instead, when every Python component of
the run can travel (``can_ride``: a ``PythonComponent`` that pickles, with no step time-out and
no process limits of its own), the whole run goes to the one child as for an FMU-only run: the
Python components are sent with the FMUs (built, not set up), stepped there by the same
``Execution`` (same algorithm and routing: the same rows, bit for bit), and nothing crosses the
process boundary per step.  When the run ends the child sends each rider back in its end state
(``pack``: pickled after ``terminate``, the child's call marks removed) and the parent's object
takes that state over (``take_back``), so what a caller reads from it afterwards (its metrics,
logs, counters) is what an in-process run leaves; a rider whose end state does not pickle
sends its ``metrics()`` alone.

The FMUs stay contained as before (the parent survives a crash and names the component); a
Python component's exception comes back as the ``SimulationError`` naming it, the time and the
reason.  A component class that must stay in the parent (it talks to something there) sets
``may_ride = False``; the run then takes the per-step path of ``cosim.master.isolation``.
"""
from __future__ import annotations

import pickle
from typing import Any

from cosim.core.component import PythonComponent

#: instance attributes the child adds to a component (its call marks), removed before packing
_CHILD_ATTRIBUTES = ("setup", "init_outputs", "step", "_call_mark")


#: top-level packages (besides the standard library) a rider's pickle may refer to: what the
#: child imports as the parent does (a user's module loaded from a file may not be importable)
TRAVELLING_PACKAGES = frozenset({"cosim", "numpy", "scipy", "casadi", "control"})


class _ModuleRecorder(pickle.Pickler):
    """A pickler that notes the module of every class and function it refers to."""

    def __init__(self, file):
        super().__init__(file, protocol=pickle.HIGHEST_PROTOCOL)
        self.modules: set[str] = set()

    def reducer_override(self, obj):
        if isinstance(obj, type) or callable(obj):
            module = getattr(obj, "__module__", None)
            if isinstance(module, str):
                self.modules.add(module)
        return NotImplemented


def can_ride(c) -> bool:
    """A Python component that can run in the isolation child (see the module docstring): it
    pickles, and only with the standard library's, this project's and its numeric libraries'
    classes and functions."""
    import io
    import sys

    if not isinstance(c, PythonComponent) or getattr(c, "step_timeout", None) is not None:
        return False
    if not getattr(c, "may_ride", True):
        return False
    recorder = _ModuleRecorder(io.BytesIO())
    try:
        recorder.dump(c)
    except Exception:  # open files, locks, lambdas: stays in the parent
        return False
    tops = {m.split(".")[0] for m in recorder.modules}
    return all(t in TRAVELLING_PACKAGES or t in sys.stdlib_module_names for t in tops)


def pack(comps: dict[str, Any], names: list[str]) -> dict[str, tuple[bytes | None, dict]]:
    """Child side, after the run: per rider its pickled end state (None when it does not
    pickle) and its metrics."""
    out: dict[str, tuple[bytes | None, dict]] = {}
    for name in names:
        c = comps[name]
        for attr in _CHILD_ATTRIBUTES:
            c.__dict__.pop(attr, None)
        try:
            metrics = c.metrics()
        except Exception as exc:  # as the runner records it in process
            metrics = {"metrics_error": str(exc)}
        try:
            blob: bytes | None = pickle.dumps(c)
        except Exception:
            blob = None
        out[name] = (blob, metrics)
    return out


def take_back(components: dict[str, Any], riders: dict[str, tuple[bytes | None, dict]]) -> None:
    """Parent side: each rider's object takes over the end state the child sent."""
    for name, (blob, metrics) in riders.items():
        c = components[name]
        if blob is not None:
            try:
                c.__dict__.update(pickle.loads(blob).__dict__)
                continue
            except Exception:  # fall back to the figures alone
                pass
        c.metrics = lambda m=metrics: m
