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

The child starts with the parent's ``sys.path`` (``child_paths``, ``adopt_paths``), so a
component from any module it can import the same way rides too: a user's installed controller
package, a project's own modules; not a class defined in ``__main__`` or in a file loaded by path.

The FMUs stay contained as before (the parent survives a crash and names the component); a
Python component's exception comes back as the ``SimulationError`` naming it, the time and the
reason.  A component class that must stay in the parent (it talks to something there) sets
``may_ride = False``; the run then takes the per-step path of ``cosim.master.isolation``.
"""
from __future__ import annotations

import importlib.machinery
import io
import os
import pickle
import sys
from typing import Any

from cosim.core.component import PythonComponent

#: instance attributes the child adds to a component (its call marks), removed before packing
_CHILD_ATTRIBUTES = ("setup", "init_outputs", "step", "_call_mark")


#: top-level packages that always travel (besides the standard library); any other module a
#: rider's pickle refers to travels when the child can import it as the parent did (``travels``)
TRAVELLING_PACKAGES = frozenset({"cosim", "numpy", "scipy", "casadi", "control"})


def travels(module: str) -> bool:
    """Whether the child, started with the parent's ``sys.path`` (``child_paths``), imports
    ``module`` as the parent did: the standard library, ``TRAVELLING_PACKAGES``, or a package
    found on ``sys.path`` at the file the parent loaded it from (an installed controller
    package, a project's own modules); not ``__main__`` nor a module loaded from a file by
    path."""
    top = module.split(".")[0]
    if top in TRAVELLING_PACKAGES or top in sys.stdlib_module_names:
        return True
    if top in ("__main__", "__mp_main__"):
        return False
    spec = importlib.machinery.PathFinder.find_spec(top, sys.path)
    loaded = sys.modules.get(top)
    if spec is None or loaded is None:
        return False
    origin = getattr(loaded, "__file__", None)
    return origin is not None and spec.origin is not None and \
        os.path.realpath(origin) == os.path.realpath(spec.origin)


def child_paths() -> dict:
    """What the parent sends its child before the run: its ``sys.path`` (see ``adopt_paths``)."""
    return {"sys_path": list(sys.path)}


def adopt_paths(message: dict) -> None:
    """Child side: import from the parent's ``sys.path`` first (its own entries after)."""
    parent = [p for p in message.get("sys_path", []) if isinstance(p, str)]
    sys.path[:] = parent + [p for p in sys.path if p not in parent]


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
    pickles, and only with classes and functions of modules that ``travel``."""

    if not isinstance(c, PythonComponent) or getattr(c, "step_timeout", None) is not None:
        return False
    if not getattr(c, "may_ride", True):
        return False
    recorder = _ModuleRecorder(io.BytesIO())
    try:
        recorder.dump(c)
    except Exception:  # open files, locks, lambdas: stays in the parent
        return False
    return all(travels(m) for m in recorder.modules)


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
