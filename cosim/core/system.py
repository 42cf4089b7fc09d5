"""System structure: the components a run steps and the connections between them.

- ``Connection``: ``src.src_var -> dst.dst_var`` (an output routed to an input);
- ``Event``: at ``time`` (s) set ``component.variable = value`` (applied by
  ``cosim.master.manipulators.EventManipulator``);
- ``SystemStructure``: components by name (insertion order is the scenario's order) and
  connections; it routes outputs to inputs (``route(name)``) and orders the components for
  gauss-seidel (``gauss_seidel_order``): a topological order of the connection graph, where cycles
  are cut at edges leaving a component without direct feedthrough (its outputs at t are its state,
  independent of its inputs at t).  A cycle made only of feedthrough components is an algebraic
  loop: ``AlgebraicLoopError`` (bad input, exit 2), never silently cut.
"""
from __future__ import annotations

from dataclasses import dataclass
from operator import itemgetter
from typing import Any, Iterable

from cosim.core.component import Component
from cosim.core.errors import AlgebraicLoopError


@dataclass(frozen=True)
class Connection:
    """``src.src_var -> dst.dst_var``, the value mapped as ``factor * value + offset`` (SSP
    linear transformations and unit conversions; the identity by default)."""

    src: str
    src_var: str
    dst: str
    dst_var: str
    factor: float = 1.0
    offset: float = 0.0

    def __str__(self) -> str:
        return f"{self.src}.{self.src_var} -> {self.dst}.{self.dst_var}"


@dataclass(frozen=True)
class Event:
    """At ``time`` (s) set ``component.variable = value`` (a parameter or an unconnected input)."""

    time: float
    component: str
    variable: str
    value: Any


class SystemStructure:
    """Named components and the connections between them, with the routing tables built once."""

    def __init__(self, components: dict[str, Component], connections: Iterable[Connection]):
        self.components = components
        self.connections = list(connections)
        #: per destination component: (dst_var, source component, src_var)
        self._routes: dict[str, list[tuple[str, Component, str]]] = {n: [] for n in components}
        #: per destination component, the connections with a linear map:
        #: (dst_var, factor, offset, source component, src_var)
        self._mapped: dict[str, list[tuple[str, float, float, Component, str]]] = {n: [] for n in components}
        for c in self.connections:
            if c.factor == 1.0 and c.offset == 0.0:
                self._routes[c.dst].append((c.dst_var, components[c.src], c.src_var))
            else:
                self._mapped[c.dst].append((c.dst_var, c.factor, c.offset, components[c.src], c.src_var))
        #: the identity routes compiled per destination: (source component, getter of the source
        #: variables' values as a tuple, destination variables), one entry per source
        self._plans = {n: _compile(routes) for n, routes in self._routes.items()}
        #: destinations whose ``set_inputs`` is the base one (a plain dict update)
        self._plain = {n for n, c in components.items() if type(c).set_inputs is Component.set_inputs}

    def has_routes(self, name: str) -> bool:
        """Whether any connection ends at component ``name``."""
        return bool(self._plans[name] or self._mapped[name])

    def route(self, name: str) -> None:
        """Set the inputs of component ``name`` from the current outputs of its sources."""
        plan, mapped = self._plans[name], self._mapped[name]
        if plan:
            dst = self.components[name]
            if name in self._plain:  # the outputs are read now (a component may replace its dict)
                for src, get, dvs in plan:
                    dst.inputs.update(zip(dvs, get(src.outputs)))
            else:
                values: dict[str, float] = {}
                for src, get, dvs in plan:
                    values.update(zip(dvs, get(src.outputs)))
                dst.set_inputs(values)
        if mapped:
            self.components[name].set_inputs({dv: f * src.outputs[sv] + o for dv, f, o, src, sv in mapped})

    def router(self, names: Iterable[str]):
        """One function ``()`` that routes every destination in ``names``, in order, as
        ``route`` does: generated code, the identity routes into a plain component as one
        subscript read and one store per connection (the source's and destination's dicts
        looked up at the call: a component may replace them), the others through ``route``."""
        code = ["def route_all():"]
        env: dict[str, object] = {"route": self.route}
        for k, name in enumerate(names):
            plan, mapped = self._plans[name], self._mapped[name]
            if not plan and not mapped:
                continue
            if mapped or name not in self._plain:
                env[f"n{k}"] = name
                code.append(f"    route(n{k})")
                continue
            env[f"d{k}"] = self.components[name]
            code.append(f"    i = d{k}.inputs")
            for m, (dv, src, sv) in enumerate(self._routes[name]):
                env[f"s{k}_{m}"] = src
                code.append(f"    i[{dv!r}] = s{k}_{m}.outputs[{sv!r}]")
        code.append("    return None")
        exec("\n".join(code), env)
        return env["route_all"]

    def gauss_seidel_order(self) -> list[str]:
        """Components in an order where each reads what its predecessors just produced."""
        names = list(self.components)
        edges = {(c.src, c.dst) for c in self.connections if c.src != c.dst}
        order = _toposort(names, edges)
        if order is None:
            # cut edges that leave components without direct feedthrough, then retry
            kept = {(a, b) for a, b in edges if self.components[a].feedthrough}
            order = _toposort(names, kept)
            if order is None:
                cycle = _find_cycle(names, kept)
                raise AlgebraicLoopError(
                    "algebraic loop of direct-feedthrough components that gauss-seidel cannot "
                    f"order: {' -> '.join(cycle + cycle[:1])}"
                )
        return order


def _compile(routes: list[tuple[str, Component, str]]) -> list[tuple[Component, Any, tuple[str, ...]]]:
    """(source, getter, destination variables) per source of ``routes`` (dst_var, source,
    src_var): the getter (``operator.itemgetter``) reads the source variables in one C call."""
    by_source: dict[int, tuple[Component, list[str], list[str]]] = {}
    for dv, src, sv in routes:
        by_source.setdefault(id(src), (src, [], []))
        by_source[id(src)][1].append(sv)
        by_source[id(src)][2].append(dv)
    plan = []
    for src, svs, dvs in by_source.values():
        plan.append((src, tuple_getter(svs), tuple(dvs)))
    return plan


def tuple_getter(keys):
    """``f(mapping) -> tuple of mapping[k] for k in keys`` in one C call (``operator.itemgetter``,
    whose single-key form returns the bare value, wrapped for one key)."""
    keys = list(keys)
    if len(keys) == 1:
        key = keys[0]
        return lambda values: (values[key],)
    return itemgetter(*keys)


def _toposort(names: list[str], edges: set[tuple[str, str]]) -> list[str] | None:
    """Kahn's algorithm, stable in the given name order; None if there is a cycle."""
    indeg = {n: 0 for n in names}
    for _, b in edges:
        indeg[b] += 1
    order, ready = [], [n for n in names if indeg[n] == 0]
    while ready:
        n = ready.pop(0)
        order.append(n)
        for a, b in sorted(edges, key=lambda e: names.index(e[1])):
            if a == n:
                indeg[b] -= 1
                if indeg[b] == 0:
                    ready.append(b)
    return order if len(order) == len(names) else None


def _find_cycle(names: list[str], edges: set[tuple[str, str]]) -> list[str]:
    """One cycle of the graph as a list of names (empty if none)."""
    succ = {n: [b for a, b in edges if a == n] for n in names}
    state: dict[str, int] = {}
    stack: list[str] = []

    def dfs(n):
        state[n] = 1
        stack.append(n)
        for m in succ[n]:
            if state.get(m) == 1:
                return stack[stack.index(m):]
            if m not in state:
                found = dfs(m)
                if found:
                    return found
        state[n] = 2
        stack.pop()
        return None

    for n in names:
        if n not in state:
            found = dfs(n)
            if found:
                return list(found)
    return []
