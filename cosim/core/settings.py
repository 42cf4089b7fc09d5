"""Typed settings: one checker for scenario tables, suite files and component settings.

A component declares its settings as a dataclass, one field per key, each made with ``setting``
(default, unit, one-line doc), as do-mpc declares ``MPCSettings``::

    @dataclass
    class LQRSettings:
        model: str = setting("my_model", doc="reduced model name (cosim.reduced_models)")
        q: list[float] | None = setting(None, doc="diagonal of Q, nx values")
        dt: float | None = setting(None, unit="s", doc="sample time of the discrete design")

``parse(LQRSettings, values, where)`` returns an instance; an unknown key, a wrong type or a value
outside ``choices``/``min``/``max`` raises ``InputError`` with the key path and a "did you mean"
hint; a key renamed with ``setting(..., renamed_from="old")`` is still accepted under its old name,
with one warning line.  ``check_table`` does the same for a plain schema ``{key: type or tuple of types}``.
``describe(cls)`` lists the fields (name, type, unit, default, doc) for README's key tables.
"""
from __future__ import annotations

import dataclasses
import logging
import math
import types
import typing
from dataclasses import MISSING, dataclass
from typing import Any, Union

from cosim.core import registry
from cosim.core.errors import InputError, did_you_mean

#: field metadata keys used by ``setting``
_META = ("unit", "doc", "choices", "min", "max", "path", "renamed_from")


def setting(default: Any = MISSING, *, unit: str = "", doc: str = "", choices: tuple | None = None,
            min: float | None = None, max: float | None = None, path: bool = False,
            renamed_from: str | tuple[str, ...] = ()) -> Any:
    """A settings field: default (a list or dict default is copied per instance), SI unit (empty
    for none), one-line doc, allowed ``choices``, numeric ``min``/``max`` (inclusive), ``path``:
    a file path resolved against the scenario file's folder; ``renamed_from``: earlier names of
    the key, still accepted by ``parse`` with one deprecation warning each."""
    old = (renamed_from,) if isinstance(renamed_from, str) else tuple(renamed_from)
    meta = {"unit": unit, "doc": doc, "choices": choices, "min": min, "max": max, "path": path,
            "renamed_from": old}
    if isinstance(default, (list, dict)):
        value = default
        return dataclasses.field(default_factory=lambda: type(value)(value), metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def renamed_keys(cls: type) -> dict[str, str]:
    """Deprecated name -> current name of the fields of ``cls`` declared with ``renamed_from``."""
    return {old: f.name for f in dataclasses.fields(cls) for old in f.metadata.get("renamed_from", ())}


#: (settings class, deprecated key) pairs already warned about in this process
_WARNED: set[tuple[type, str]] = set()


def _current_names(cls: type, values: dict, where: str) -> dict:
    """``values`` with deprecated keys under their current names, one warning line per key and
    class in a process; InputError when a key is given under both names."""
    renamed = renamed_keys(cls)
    if not renamed or not renamed.keys() & values.keys():
        return values
    prefix = f"{where}." if where else ""
    out: dict[str, Any] = {}
    for key, value in values.items():
        new = renamed.get(key)
        if new is None:
            out[key] = value
            continue
        if new in values:
            raise InputError(f"'{printable(prefix + key)}' is the old name of "
                             f"'{printable(prefix + new)}': give only '{new}'")
        if (cls, key) not in _WARNED:
            _WARNED.add((cls, key))
            logging.getLogger("cosim").warning("'%s' is deprecated: it is now called '%s'",
                                               printable(prefix + key), new)
        out[new] = value
    return out


_NAMES = {str: "a string", int: "an integer", float: "a number", bool: "true or false",
          list: "a list", dict: "a table", tuple: "a list", type(None): "none"}


def _describe_type(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin in (Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if float in args and int in args:
            args.remove(int)
        return " or ".join(dict.fromkeys(_describe_type(a) for a in args))
    if origin in (list, tuple):
        args = [a for a in typing.get_args(tp) if a is not Ellipsis]
        return f"a list of {_describe_type(args[0])[2:]}s" if args else "a list"
    if origin is dict:
        return "a table"
    if tp is Any:
        return "any value"
    return _NAMES.get(tp, getattr(tp, "__name__", str(tp)))


def _conforms(value: Any, tp: Any) -> bool:
    """Whether a TOML value fits the annotation (ints are numbers; bools are not numbers)."""
    if tp is Any:
        return True
    origin = typing.get_origin(tp)
    if origin in (Union, types.UnionType):
        return any(_conforms(value, a) for a in typing.get_args(tp))
    if tp is type(None):
        return value is None
    if origin in (list, tuple):
        if not isinstance(value, (list, tuple)):
            return False
        args = [a for a in typing.get_args(tp) if a is not Ellipsis]
        return not args or all(_conforms(v, args[0]) for v in value)
    if origin is dict:
        return isinstance(value, dict)
    if tp is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if tp is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if isinstance(tp, type):
        return isinstance(value, tp)
    return True


def _finite(value: Any) -> bool:
    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, (list, tuple)):
        return all(_finite(v) for v in value)
    if isinstance(value, dict):
        return all(_finite(v) for v in value.values())
    return True


def printable(text: str) -> str:
    """``text`` with control characters escaped (``\\r``, ``\\x00``): a key named in a one-line
    message stays on one line."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def _check_value(key: str, value: Any, tp: Any, meta: dict, where: str) -> None:
    name = printable(f"{where}.{key}" if where else key)
    if not _conforms(value, tp):
        raise InputError(f"'{name}' must be {_describe_type(tp)}, got {value!r}")
    if not _finite(value):
        raise InputError(f"'{name}' must be finite, got {value!r}")
    choices = meta.get("choices")
    if choices and value is not None and value not in choices:
        raise InputError(f"'{name}' must be one of {', '.join(map(repr, choices))}, got {value!r}")
    lo, hi = meta.get("min"), meta.get("max")
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if lo is not None and value < lo:
            raise InputError(f"'{name}' must be >= {lo}, got {value!r}")
        if hi is not None and value > hi:
            raise InputError(f"'{name}' must be <= {hi}, got {value!r}")


def parse(cls: type, values: dict | None, where: str = "") -> Any:
    """An instance of the settings dataclass ``cls`` from ``values`` (InputError on bad input)."""
    values = _current_names(cls, dict(values or {}), where)
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    for key in values:
        if key not in fields:
            prefix = f"{where}." if where else ""
            raise InputError(f"unknown key '{printable(prefix + key)}'{did_you_mean(key, fields)}")
    for key, value in values.items():
        _check_value(key, value, hints[key], dict(fields[key].metadata), where)
    missing = [n for n, f in fields.items() if n not in values
               and f.default is MISSING and f.default_factory is MISSING]
    if missing:
        prefix = f"{where}." if where else ""
        raise InputError(f"missing key(s) {', '.join(prefix + m for m in missing)}")
    try:
        return cls(**values)
    except (TypeError, ValueError) as exc:  # a __post_init__ check of the settings class
        raise InputError(f"{where}: {exc}" if where else str(exc)) from exc


def check_table(table: dict, schema: dict[str, Any], where: str = "",
                ignore: tuple[str, ...] = ()) -> None:
    """Check a plain TOML table against ``{key: type | tuple of types}`` (InputError)."""
    prefix = f"{where}." if where else ""
    for key, value in table.items():
        if key in ignore:
            continue
        if key not in schema:
            raise InputError(f"unknown key '{printable(prefix + key)}'{did_you_mean(key, schema)}")
        expected = schema[key]
        tp = Union[expected] if isinstance(expected, tuple) else expected  # noqa: UP007
        _check_value(key, value, tp, {}, where)


def describe(cls: type) -> list[dict[str, Any]]:
    """One dict per field: name, type (words), unit, default, doc, choices, path, renamed_from."""
    hints = typing.get_type_hints(cls)
    rows = []
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        default = f.default if f.default is not MISSING else (
            f.default_factory() if f.default_factory is not MISSING else None)
        rows.append({"name": f.name, "type": _describe_type(hints[f.name]),
                     "unit": f.metadata.get("unit", ""), "default": default,
                     "doc": f.metadata.get("doc", ""), "choices": f.metadata.get("choices"),
                     "path": bool(f.metadata.get("path", False)),
                     "renamed_from": tuple(f.metadata.get("renamed_from", ()))})
    return rows


def path_keys(cls: type) -> tuple[str, ...]:
    """Names of the fields declared ``path=True`` (resolved against the scenario's folder)."""
    return tuple(f.name for f in dataclasses.fields(cls) if f.metadata.get("path"))


def as_dict(settings: Any) -> dict[str, Any]:
    """The settings instance as a plain dict (for metrics.json and the resolved scenario)."""
    return dataclasses.asdict(settings)


# ------------------------------------------------------------------------------ README key tables
#: README marks each generated table with these comments (name: the registered component name)
BEGIN, END = "<!-- settings:{name} -->", "<!-- /settings:{name} -->"


def _cell(text: Any) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _default_text(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, str):
        return f'`"{value}"`'
    if isinstance(value, bool):
        return f"`{str(value).lower()}`"
    return f"`{value!r}`"


def markdown_table(cls: type, name: str) -> str:
    """README's key table of a settings dataclass, between its ``settings:name`` markers."""
    lines = [BEGIN.format(name=name), "| key | type | unit | default | description |", "|---|---|---|---|---|"]
    for row in describe(cls):
        doc = row["doc"]
        if row["choices"]:
            doc += f" (one of {', '.join(map(repr, row['choices']))})"
        if row["path"]:
            doc += " (a path, relative to the scenario file)"
        if row["renamed_from"]:
            doc += f" (formerly {', '.join(f'`{k}`' for k in row['renamed_from'])}, still accepted)"
        lines.append(f"| `{row['name']}` | {_cell(row['type'])} | {_cell(row['unit'])} | "
                     f"{_cell(_default_text(row['default']))} | {_cell(doc.strip())} |")
    lines.append(END.format(name=name))
    return "\n".join(lines)


def table_keys(markdown: str, name: str) -> list[str] | None:
    """The keys listed in README's table of ``name`` (None when README has no such table)."""
    begin, end = BEGIN.format(name=name), END.format(name=name)
    if begin not in markdown:
        return None
    block = markdown.split(begin, 1)[1].split(end, 1)[0]
    keys = []
    for line in block.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) > 1 and cells[0].startswith("`") and cells[0].endswith("`"):
            keys.append(cells[0].strip("`"))
    return keys


def documented_names(markdown: str) -> list[str]:
    """Names of every generated table in README."""
    import re

    return re.findall(r"<!-- settings:([\w.-]+) -->", markdown)


def settings_classes() -> dict[str, type]:
    """Registered controller and source name -> its ``Settings`` dataclass (those that have one)."""
    found = {}
    for kind in ("controller", "source"):
        for name in registry.names(kind):
            try:
                cls = registry.lookup(kind, name)
            except InputError:
                continue
            settings = getattr(cls, "Settings", None)
            if isinstance(settings, type) and dataclasses.is_dataclass(settings):
                found[name] = settings
    return found


def refresh_readme(text: str, classes: dict[str, type], heading: str = "## Component settings") -> str:
    """README text with every table regenerated and missing ones appended under ``heading``."""
    for name, cls in classes.items():
        begin, end = BEGIN.format(name=name), END.format(name=name)
        table = markdown_table(cls, name)
        if begin in text:
            head, rest = text.split(begin, 1)
            text = head + table + rest.split(end, 1)[1]
        else:
            if heading not in text:
                text = text.rstrip("\n") + f"\n\n{heading}\n\nGenerated from each component's settings " \
                    "dataclass by `python -m cosim.core.settings --readme README.md`.\n"
            head, rest = text.split(heading, 1)
            nxt = rest.find("\n## ")
            cut = len(rest) if nxt < 0 else nxt
            text = head + heading + rest[:cut].rstrip("\n") + f"\n\n### `{name}`\n\n{table}\n" + rest[cut:]
    return text


def main(argv: list[str] | None = None) -> int:
    """``python -m cosim.core.settings --markdown NAME`` prints one table; ``--readme FILE`` refreshes all."""
    import argparse
    from pathlib import Path

    p = argparse.ArgumentParser(prog="python -m cosim.core.settings", description=main.__doc__)
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--markdown", metavar="NAME", help="print the key table of a registered component")
    g.add_argument("--readme", metavar="FILE", help="regenerate every key table in FILE")
    args = p.parse_args(argv)
    classes = settings_classes()
    if args.markdown:
        if args.markdown not in classes:
            p.exit(2, f"no registered controller or source '{args.markdown}' with a Settings dataclass"
                      f"{did_you_mean(args.markdown, classes)}\n")
        print(markdown_table(classes[args.markdown], args.markdown))
        return 0
    path = Path(args.readme)
    path.write_text(refresh_readme(path.read_text(encoding="utf-8"), classes), encoding="utf-8")
    return 0


__all__ = ["setting", "renamed_keys", "parse", "check_table", "describe", "path_keys", "as_dict", "dataclass",
           "markdown_table", "table_keys", "documented_names", "settings_classes", "refresh_readme"]

if __name__ == "__main__":
    raise SystemExit(main())
