"""``cosim list`` and ``cosim describe NAME``: what the registries hold, and one entry's ports and
settings, so that a scenario can be written without reading the source.

``entries()`` -> {kind: [(name, one-line summary)]} over plants, controllers, sources, reduced
models and procedures (the entry-point groups of ``cosim.core.registry``).  ``describe(name,
settings, out)`` prints every entry of that name (a plant and a reduced model may share it):
- controller / source: its inputs and outputs with units (the component built with ``settings``;
  where that needs settings the user has not given, the ports of its reduced model and the reason),
  then its settings table (key, type, unit, default, doc);
- plant: the FMU's variables (``cosim inspect`` of the bundled FMU, built on first use);
- reduced model: states, controls and disturbances with units and bounds;
- procedure: its docstring.
"""
from __future__ import annotations

import inspect as pyinspect
from typing import IO, Any

from cosim.core import registry
from cosim.core.errors import InputError, did_you_mean
from cosim.core.settings import describe as describe_settings
from cosim.models import reduced_model

#: the kinds ``cosim list`` shows, in order, with their headings
KINDS = {"plant": "plants (plant = NAME)", "controller": "controllers (controller = NAME)",
         "source": "signal sources (source = NAME)",
         "reduced_model": "reduced models (model = NAME)",
         "procedure": "procedures ([procedure] name = NAME)"}


def summary(obj: Any) -> str:
    """The first line of ``obj``'s docstring (its class's for an instance), or ''."""
    own = obj if callable(obj) else type(obj)
    doc = own.__dict__.get("__doc__") if isinstance(own, type) else own.__doc__
    doc = pyinspect.cleandoc(doc or "")
    return doc.strip().splitlines()[0].strip() if doc.strip() else ""


def entries() -> dict[str, list[tuple[str, str]]]:
    """{kind: [(name, summary)]} of every registered entry that loads (a broken plug-in is
    listed with the reason it does not load)."""
    found: dict[str, list[tuple[str, str]]] = {}
    for kind in KINDS:
        rows = []
        for name in registry.names(kind):
            try:
                rows.append((name, summary(registry.lookup(kind, name))))
            except InputError as exc:
                rows.append((name, f"(cannot be loaded: {exc})"))
        found[kind] = rows
    return found


def print_list(out: IO[str]) -> int:
    """``cosim list``: one heading per kind, one line per name; exit code 0."""
    for kind, rows in entries().items():
        print(KINDS[kind], file=out)
        width = max((len(n) for n, _ in rows), default=0)
        for name, text in rows:
            print(f"  {name:<{width}}  {text}", file=out)
    return 0


def _kinds_of(name: str) -> list[str]:
    return [k for k in KINDS if name in registry.names(k)]


def describe(name: str, settings: dict[str, Any], out: IO[str]) -> int:
    """``cosim describe NAME``: every entry of that name (see the module docstring); exit 0.
    InputError (exit 2) for a name that no registry holds, with the close names."""
    kinds = _kinds_of(name)
    if not kinds:
        known = sorted({n for k in KINDS for n in registry.names(k)})
        raise InputError(f"nothing is registered as '{name}'{did_you_mean(name, known, 'known')}")
    for i, kind in enumerate(kinds):
        if i:
            print(file=out)
        {"controller": _component, "source": _component, "plant": _plant,
         "reduced_model": _reduced_model, "procedure": _procedure}[kind](kind, name, settings, out)
    return 0


def _ports_table(names, units: dict, out: IO[str], label: str) -> None:
    names = list(names)
    indent = " " * (len(label) - len(label.lstrip()) + 2)
    print(f"{label} ({len(names)}):", file=out)
    for n in names:
        unit = units.get(n, "")
        print(f"{indent}{n}" + (f"  [{unit}]" if unit else ""), file=out)


def _component(kind: str, name: str, settings: dict, out: IO[str]) -> None:
    cls = registry.lookup(kind, name)
    print(f"{kind} '{name}': {summary(cls)}", file=out)
    try:
        comp = cls(name, **settings)
    except (InputError, ValueError, TypeError) as exc:
        print(f"ports: they depend on settings ({str(exc).splitlines()[0]})", file=out)
        model = _model_of(cls, settings)
        if model is not None:
            print(f"  with model '{model.name}': inputs are its states (and der_<state>, "
                  "disturbances where used), outputs its controls", file=out)
            _ports_table(model.state_names, model.units, out, "  states")
            _ports_table(model.control_names, model.units, out, "  controls")
    else:
        units = dict(getattr(comp, "units", {}) or {})
        _ports_table(comp.inputs, units, out, "inputs")
        _ports_table(comp.outputs, units, out, "outputs")
    settings_cls = getattr(cls, "Settings", None)
    if settings_cls is None:
        return
    rows = describe_settings(settings_cls)
    print(f"settings ({len(rows)}; components.<name>.parameters):", file=out)
    width = max(len(r["name"]) for r in rows) if rows else 0
    for r in rows:
        unit = f" [{r['unit']}]" if r["unit"] else ""
        print(f"  {r['name']:<{width}}  {r['type']}{unit} = {r['default']!r}  {r['doc']}", file=out)


def _model_of(cls, settings: dict):
    """The reduced model a model-based controller would use with ``settings`` (None if none)."""
    import dataclasses

    settings_cls = getattr(cls, "Settings", None)
    if settings_cls is None or "model" not in {f.name for f in dataclasses.fields(settings_cls)}:
        return None
    defaults = settings_cls()
    try:
        return reduced_model(settings.get("model", defaults.model),
                             **dict(settings.get("model_parameters", defaults.model_parameters)))
    except (InputError, ValueError, TypeError):
        return None


def _plant(kind: str, name: str, settings: dict, out: IO[str]) -> None:
    from pathlib import Path

    from cosim.fmi.inspect import inspect_fmu  # lazy: pulls fmpy, numpy

    builder = registry.lookup("plant", name)
    print(f"plant '{name}': {summary(builder)}", file=out)
    inspect_fmu(Path(builder()), out)


def _reduced_model(kind: str, name: str, settings: dict, out: IO[str]) -> None:
    factory = registry.lookup("reduced_model", name)
    print(f"reduced model '{name}': {summary(factory)}", file=out)
    try:
        m = reduced_model(name, **settings)
    except (ValueError, TypeError) as exc:
        raise InputError(f"reduced model '{name}': bad parameters: {exc}") from None
    for label, names, lb, ub in (("states", m.state_names, m.x_lb, m.x_ub),
                                 ("controls", m.control_names, m.u_lb, m.u_ub),
                                 ("disturbances", m.disturbance_names, None, None)):
        print(f"{label} ({len(names)}):", file=out)
        for k, n in enumerate(names):
            unit = m.units.get(n, "")
            bounds = "" if lb is None or ub is None else f"  bounds [{lb[k]:g}, {ub[k]:g}]"
            print(f"  {n}" + (f"  [{unit}]" if unit else "") + bounds, file=out)


def _procedure(kind: str, name: str, settings: dict, out: IO[str]) -> None:
    run = registry.lookup("procedure", name)
    print(f"procedure '{name}':", file=out)
    print(pyinspect.getdoc(run) or pyinspect.getdoc(pyinspect.getmodule(run)) or "", file=out)
