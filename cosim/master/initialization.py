"""Initialization: the values every component starts from at t0, as FMI 2.0/3.0 describe it.

Promise: ``settle(system, t0, call)`` runs while every FMU is in initialization mode (set up by
``Component.setup``, left by ``Component.end_initialization`` afterwards):

- components are visited in dependency order -- the connection graph cut at components without
  direct feedthrough (an FMU's ``ModelStructure`` output dependencies, ``Component.feedthrough``),
  the order gauss-seidel steps in; a system whose feedthrough components form a loop is visited
  in the scenario's order;
- each visit sets the component's connected inputs from its sources' current outputs and, the
  first time or when an input changed, lets it compute its outputs from them
  (``init_outputs``: an FMU sets the inputs and, when its outputs depend on them, reads its
  outputs again in initialization mode; a Python controller computes its first command); an FMU
  without declared feedthrough keeps the outputs of its start values until it leaves
  initialization mode;
- visits repeat (a fixed-point iteration) until no input changes by more than
  ``RTOL * max(1, |value|)``; an acyclic system settles in one pass, exactly.  When the values
  still change after ``MAX_SWEEPS`` passes, ``InitializationError`` names the components whose
  inputs kept changing (the loop), the input that moved most and by how much.

Python components and FMUs take part alike; so every component, however packaged, starts from
the same values (an exported controller FMU outputs at t0 the command the Python controller
computes there).
"""
from __future__ import annotations

import math
from typing import Callable

from cosim.core.component import Component
from cosim.core.errors import AlgebraicLoopError, SimulationError
from cosim.core.system import SystemStructure

#: passes over the components before an algebraic loop is declared not converging
MAX_SWEEPS = 50
#: an input has settled when it changes by at most RTOL * max(1, |value|) in a pass
RTOL = 1e-12

Call = Callable[[Component, float, Callable, float], None]


class InitializationError(SimulationError):
    """The initial values of an algebraic loop did not settle (exit code 1)."""

    def __init__(self, loop: list[str], t0: float, worst: str, change: float):
        super().__init__(" -> ".join(loop), t0,
                         f"the initial values of the loop {' -> '.join(loop + loop[:1])} did not "
                         f"settle in {MAX_SWEEPS} passes (input {worst} still changed by "
                         f"{change:.3g})", phase="setup")


def initialization_order(system: SystemStructure) -> list[str]:
    """Dependency order of the components (see the module docstring)."""
    try:
        return system.gauss_seidel_order()
    except AlgebraicLoopError:
        return list(system.components)


def _changed(old: dict, new: dict) -> tuple[str, float] | None:
    """The input that moved most between ``old`` and ``new`` and by how much, when some moved
    by more than the tolerance (None when all settled)."""
    worst, most = None, 0.0
    for key, value in new.items():
        before = old.get(key)
        if before == value:
            continue
        try:
            delta = abs(float(value) - float(before))
            bound = RTOL * max(1.0, abs(float(value)))
        except (TypeError, ValueError):  # strings, bytes, a missing value: any change counts
            delta, bound = math.inf, 0.0
        if not delta <= bound and (worst is None or delta > most):
            worst, most = key, delta
    return None if worst is None else (worst, most)


def settle(system: SystemStructure, t0: float, call: Call) -> int:
    """Propagate the connected values at ``t0`` until they settle; the number of passes.
    ``call(component, t0, fn, t0)`` runs ``fn(t0)`` of a component (the algorithm's ``invoke``)."""
    comps = system.components
    order = initialization_order(system)
    seen: dict[str, dict] = {}  # the inputs each component last computed its outputs from
    for sweep in range(1, MAX_SWEEPS + 1):
        moved: dict[str, tuple[str, float]] = {}  # visited before, inputs changed since
        computed = False
        for name in order:
            c = comps[name]
            system.route(name)
            change = _changed(seen[name], c.inputs) if name in seen else ("", math.inf)
            if change is None:
                continue
            if name in seen:
                moved[name] = change
            seen[name] = dict(c.inputs)
            call(c, t0, c.init_outputs, t0)
            computed = True
        if not computed:  # a pass that changed nothing: settled
            return sweep
    loop = [n for n in order if n in moved]
    worst = max(moved, key=lambda n: moved[n][1])
    raise InitializationError(loop, t0, f"{worst}.{moved[worst][0]}", moved[worst][1])
