"""FMI 3 array variables: their sizes (fixed, or from structural parameters) and element names.

An array variable ``y`` of dimensions (n,) becomes the elements ``y[1]`` ... ``y[n]`` (1-based,
the Modelica/FMI convention); of dimensions (n, m) ``y[1,1]``, ``y[1,2]``, ... in row-major
order, the order of FMI 3's serialised values.  A dimension is either fixed (``start``) or the
value of a structural parameter (``valueReference``), taken from the scenario's parameters when
set there, else from the parameter's start value.
"""
from __future__ import annotations

import itertools
from typing import Any

from cosim.fmi.description import FMUInputError


def dimension_sizes(v, by_vr: dict, parameters: dict[str, Any]) -> list[int]:
    """The sizes of ``v``'s dimensions ([] for a scalar).

    by_vr: value reference -> variable; parameters: the scenario's values by variable name."""
    sizes = []
    for d in getattr(v, "dimensions", None) or []:
        if d.start is not None:
            sizes.append(int(d.start))
            continue
        p = d.variable or by_vr.get(d.valueReference)
        if p is None:
            raise FMUInputError(f"array '{v.name}': dimension refers to the unknown value "
                                f"reference {d.valueReference}")
        value = parameters.get(p.name, p.start)
        try:
            sizes.append(int(value))
        except (TypeError, ValueError):
            raise FMUInputError(f"array '{v.name}': its size '{p.name}' has no integer value") from None
    return sizes


def element_names(name: str, sizes: list[int]) -> list[str]:
    """['y'] for a scalar, ['y[1]', ..., 'y[n]'] for a vector, ['A[1,1]', 'A[1,2]', ...] else."""
    if not sizes:
        return [name]
    return [f"{name}[{','.join(str(i + 1) for i in idx)}]"
            for idx in itertools.product(*(range(n) for n in sizes))]


def flatten(value: Any) -> list:
    """A TOML value (a scalar, a list, or a list of lists) as a flat row-major list."""
    if isinstance(value, (list, tuple)):
        return [x for item in value for x in flatten(item)]
    return [value]


def expand_variable(component, var: str) -> list[str]:
    """The element names of ``var`` when it names a whole array of ``component`` (an FMU with
    ``array_elements``), else ``[var]``."""
    elements = getattr(component, "array_elements", lambda _: None)(var)
    return elements if elements else [var]


def expand_connection(components: dict, c) -> list:
    """A connection of two whole arrays (``a.y -> b.u``) as one connection per element, with the
    sizes checked (FMUInputError); any other connection unchanged, as ``[c]``."""
    src = expand_variable(components[c.src], c.src_var) if c.src in components else [c.src_var]
    dst = expand_variable(components[c.dst], c.dst_var) if c.dst in components else [c.dst_var]
    if len(src) == 1 and len(dst) == 1:
        return [c]
    if len(src) != len(dst):
        raise FMUInputError(f"connection '{c}': {c.src}.{c.src_var} has {len(src)} elements, "
                            f"{c.dst}.{c.dst_var} has {len(dst)}")
    return [type(c)(c.src, s, c.dst, d) for s, d in zip(src, dst)]


def spread(names: list[str], value: Any) -> dict[str, Any]:
    """{element name: value}: a list (flattened) gives one value per element, a single value (or a
    list of one) goes to every element."""
    items = flatten(value)
    if len(items) != len(names):
        items = items[:1] * len(names)
    return dict(zip(names, items))
