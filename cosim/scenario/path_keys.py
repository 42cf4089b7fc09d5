"""Which keys of a scenario hold file paths: one definition for resolving and for shipping.

A scenario names files only through its *path-typed* keys:

- ``components.<c>.fmu``;
- ``components.<c>.parameters.<key>`` for the keys the component's class declares as paths (the
  ``path=True`` fields of its ``Settings`` dataclass, ``cosim.core.settings.path_keys``, else its
  ``PATH_PARAMETERS`` tuple); a class that declares neither, a bundled plant and every FMU
  follow the naming convention ``file``, ``path``, ``*_file``, ``*_path``;
- a controller's reduced model: ``parameters.model_parameters.fmu`` of ``model = "fmu"``, and
  the file of ``parameters.model = "path/to/file.py:function"``;
- ``procedure.settings.<key>`` for the ``path=True`` fields of the procedure's ``Settings``
  (an attribute of its entry point), else the naming convention; and within the settings its
  ``Settings.OVERRIDES`` names (dotted scenario key -> value, as the ``twin`` procedure's
  ``set``), each value that lands on a path-typed key of the scenario.

``path_slots(scenario)`` lists them as ``(table, key)`` pairs of the scenario dict, so that a
caller reads or replaces each value in place.  Any other string is text, whatever it names: a
sweep ships no file that only a ``description`` or a label happens to name (``cosim.sweep.shipping``).
"""
from __future__ import annotations

from collections.abc import Iterator

from cosim.core import registry
from cosim.core.errors import InputError
from cosim.core.settings import path_keys
from cosim.models.user_model import is_file_model
from cosim.scenario.dotted_keys import set_dotted

#: path-valued parameter names for components that declare none (and FMUs)
CONVENTIONAL_PATH_NAMES = ("file", "path")


def conventional_path(key: str) -> bool:
    """Whether ``key`` names a path by the naming convention."""
    return key in CONVENTIONAL_PATH_NAMES or key.endswith("_file") or key.endswith("_path")


def _declared(cls) -> tuple[str, ...] | None:
    """The path keys a class declares (``Settings`` with ``path=True`` fields, else
    ``PATH_PARAMETERS``), None when it declares neither."""
    settings = getattr(cls, "Settings", None)
    if settings is not None:
        return path_keys(settings)
    declared = getattr(cls, "PATH_PARAMETERS", None)
    return tuple(declared) if declared is not None else None


def component_path_keys(spec: dict) -> tuple[str, ...] | None:
    """The path-valued parameters a controller's or source's class declares; None when it
    declares none, is an FMU or a plant, or cannot be found (``build_system`` reports an
    unknown name)."""
    kind = "controller" if "controller" in spec else "source" if "source" in spec else None
    if kind is None or not isinstance(spec[kind], str):
        return None
    try:
        return _declared(registry.lookup(kind, spec[kind]))
    except InputError:
        return None


def _procedure(name: object):
    """The registered procedure ``name`` (None when there is none)."""
    if not isinstance(name, str):
        return None
    try:
        return registry.lookup("procedure", name)
    except InputError:
        return None


def procedure_path_keys(name: object) -> tuple[str, ...] | None:
    """The path-valued settings a registered procedure declares (None: the convention)."""
    proc = _procedure(name)
    return None if proc is None else _declared(proc)


def _tables(value) -> list[dict]:
    """Every table in a TOML value (itself included)."""
    if isinstance(value, dict):
        return [value] + [t for v in value.values() for t in _tables(v)]
    if isinstance(value, list):
        return [t for v in value for t in _tables(v)]
    return []


def override_slots(scenario: dict, overrides: dict) -> Iterator[tuple[dict, str]]:
    """The path-typed entries of ``overrides`` (dotted key -> value, such as the ``twin``
    procedure's ``set``): ``(overrides, key)`` for a string that lands on a path-typed key, and
    the slots inside a table it sets."""
    import copy

    probe = copy.deepcopy({k: v for k, v in scenario.items() if k != "procedure"})
    for key, value in overrides.items():
        try:
            set_dotted(probe, key, value)  # the value itself, not a copy: found again below
        except InputError:
            continue
    inside = {id(t) for v in overrides.values() for t in _tables(v)}
    for table, key in path_slots(probe):
        if id(table) in inside:
            yield table, key
        else:
            yield from ((overrides, k) for k, v in overrides.items() if table[key] is v)


def is_path_key(key: str, declared: tuple[str, ...] | None) -> bool:
    """Whether parameter ``key`` is a path, given the declared keys (None: the convention)."""
    return key in declared if declared is not None else conventional_path(key)


def _strings(table: dict, keys) -> Iterator[tuple[dict, str]]:
    for key in keys:
        if isinstance(table.get(key), str) and table[key]:
            yield table, key


def component_slots(spec: dict) -> Iterator[tuple[dict, str]]:
    """The ``(table, key)`` pairs of one component table that hold paths (``model`` holds
    ``file.py:function`` only when ``is_file_model``)."""
    yield from _strings(spec, ("fmu",))
    params = spec.get("parameters")
    if not isinstance(params, dict):
        return
    declared = component_path_keys(spec)
    yield from _strings(params, [k for k in params if is_path_key(k, declared)])
    if is_file_model(params.get("model")):
        yield params, "model"
    mp = params.get("model_parameters")
    if params.get("model") == "fmu" and isinstance(mp, dict):
        yield from _strings(mp, ("fmu",))


def path_slots(scenario: dict) -> Iterator[tuple[dict, str]]:
    """Every ``(table, key)`` of a scenario dict whose value is a path-typed string."""
    for spec in (scenario.get("components") or {}).values():
        if isinstance(spec, dict):
            yield from component_slots(spec)
    proc = scenario.get("procedure")
    if isinstance(proc, dict) and isinstance(proc.get("settings"), dict):
        settings = proc["settings"]
        declared = procedure_path_keys(proc.get("name"))
        yield from _strings(settings, [k for k in settings if is_path_key(k, declared)])
        cls = getattr(_procedure(proc.get("name")), "Settings", None)
        for name in getattr(cls, "OVERRIDES", ()):  # settings that are scenario overrides
            if isinstance(settings.get(name), dict):
                yield from override_slots(scenario, settings[name])
