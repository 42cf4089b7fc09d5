"""NLP solvers kept across runs in one process: a sweep worker's runs with the same NMPC settings
build the same NLP, and creating its IPOPT solver (``ca.nlpsol``) is most of the NMPC's set-up
(about 1.8 s per run on the loaded 2-core test machine).

``cached_nlpsol(name, plugin, nlp, opts)`` is ``ca.nlpsol(name, plugin, nlp, opts)``, made once
per distinct problem: the key is the SHA-256 of the NLP's serialized expression graph
(``ca.Function(x, p -> f, g).serialize()``: the same bytes exactly when the NLP is the same),
the plugin, the name and the options' ``repr``.  An nlpsol keeps no state from one call to the
next that changes a result (each call starts IPOPT from the given point; ``stats()`` describes
the last call), so a reused solver gives the results a fresh one gives.  At most
``ENTRIES`` solvers are kept (the oldest dropped).
"""
from __future__ import annotations

import hashlib
from collections import OrderedDict

import casadi as ca

#: solvers kept in this process
ENTRIES = 8

_solvers: "OrderedDict[str, ca.Function]" = OrderedDict()


def _key(name: str, plugin: str, nlp: dict, opts: dict) -> str:
    args = [nlp["x"]] + ([nlp["p"]] if "p" in nlp else [])
    outs = [nlp["f"]] + ([nlp["g"]] if "g" in nlp else [])
    graph = ca.Function("nlp_key", args, outs).serialize()
    text = f"{name}\0{plugin}\0{sorted(nlp)}\0{opts!r}\0{graph}"
    return hashlib.sha256(text.encode()).hexdigest()


def cached_nlpsol(name: str, plugin: str, nlp: dict, opts: dict) -> ca.Function:
    """``ca.nlpsol(name, plugin, nlp, opts)``, the same object for the same problem (module
    docstring)."""
    key = _key(name, plugin, nlp, opts)
    solver = _solvers.get(key)
    if solver is not None:
        _solvers.move_to_end(key)
        return solver
    solver = _solvers[key] = ca.nlpsol(name, plugin, nlp, opts)
    while len(_solvers) > ENTRIES:
        _solvers.popitem(last=False)
    return solver
