"""Suite files: loading and checking a regression suite (every key known, every file present).

``load_suite(path) -> Suite`` reads the TOML file described in ``cosim.regress``; a mistake raises
``SuiteError`` (an ``InputError``: exit code 2) with one line naming the file and the key path.
``check_cases`` loads each case's scenario with its overrides; ``plants_used``/``build_plants``
build the bundled plant FMUs once before any worker starts.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable

from cosim.core import registry
from cosim.core.errors import InputError
from cosim.core.settings import check_table
from cosim.regress.compare import Tolerance
from cosim.scenario.scenario_file import ScenarioError, load_scenario, read_toml


class SuiteError(ScenarioError):
    """A mistake in a suite file or its cases (exit code 2)."""


_NUM = (int, float)
TOLERANCE_KEYS = {"rtol": _NUM, "atol": _NUM, "band": _NUM}
DEFAULT_KEYS = {**TOLERANCE_KEYS, "decimate": int}
CASE_KEYS = {
    "name": str,
    "description": str,
    "scenario": str,
    "reference": str,
    "signals": list,
    "metrics": (dict, list),
    "set": dict,
    "tolerances": dict,
    **DEFAULT_KEYS,
}
SUITE_KEYS = {"description": str, "defaults": dict, "case": list}
METRIC_KEYS = {"rtol": _NUM, "atol": _NUM}
_NAME_RE = re.compile(r"^[A-Za-z0-9_.-]+$")
_BUILTIN = Tolerance()


@dataclass
class Case:
    """One case of a suite, its paths resolved and its tolerances merged with [defaults]."""

    name: str
    scenario: Path
    reference: Path
    signals: list[str] | None
    metrics: dict[str, Tolerance]
    overrides: dict[str, Any]
    tolerance: Tolerance
    tolerances: dict[str, Tolerance]
    decimate: int = 1
    description: str = ""

    def tolerance_for(self, signal: str) -> Tolerance:
        return self.tolerances.get(signal, self.tolerance)

    @property
    def compares_signals(self) -> bool:
        """False for a metrics-only case (``signals = []``): its reference needs no results.csv."""
        return self.signals is None or len(self.signals) > 0


@dataclass
class Suite:
    path: Path
    cases: list[Case]
    description: str = ""

    def select(self, names: Iterable[str] | None) -> list[Case]:
        """The named cases in suite order (all when ``names`` is empty); SuiteError for unknown names."""
        if not names:
            return list(self.cases)
        names = list(names)
        known = {c.name for c in self.cases}
        unknown = [n for n in names if n not in known]
        if unknown:
            raise SuiteError(f"{self.path}: no case named {', '.join(repr(n) for n in unknown)}; "
                             f"cases: {', '.join(sorted(known))}")
        return [c for c in self.cases if c.name in names]


def _check(table: dict, schema: dict, where: str, path: Path) -> None:
    """The shared checker (``cosim.core.settings.check_table``), its message prefixed by the file."""
    try:
        check_table(table, schema, where.rstrip("."))
    except InputError as exc:
        raise SuiteError(f"{path}: {exc}") from None


def _tolerance(table: dict, base: Tolerance, where: str, path: Path) -> Tolerance:
    for key in ("rtol", "atol", "band"):
        if key in table and (not math.isfinite(table[key]) or table[key] < 0):
            raise SuiteError(f"{path}: '{where}{key}' must be a number >= 0, got {table[key]!r}")
    band = table.get("band", base.band)
    return Tolerance(
        rtol=float(table.get("rtol", base.rtol)),
        atol=float(table.get("atol", base.atol)),
        band=float(band) if band else None,
    )


def _decimate(table: dict, where: str, default: int, path: Path) -> int:
    k = table.get("decimate", default)
    if k < 1:
        raise SuiteError(f"{path}: '{where}decimate' must be an integer >= 1, got {k}")
    return int(k)


def flatten(table: dict, prefix: str = "") -> dict[str, Any]:
    """``{"simulation": {"stop_time": 3}}`` -> ``{"simulation.stop_time": 3}`` (merge, not replace)."""
    out = {}
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and v:
            out.update(flatten(v, key + "."))
        else:
            out[key] = v
    return out


def load_suite(path: str | Path) -> Suite:
    """Read and check a suite file: every key known, every scenario file present."""
    path = Path(path)
    data = read_toml(path, SuiteError, what="suite")
    _check(data, SUITE_KEYS, "", path)
    defaults = data.get("defaults", {})
    _check(defaults, DEFAULT_KEYS, "defaults.", path)
    base_tol = _tolerance(defaults, _BUILTIN, "defaults.", path)
    base_decimate = _decimate(defaults, "defaults.", 1, path)
    raw_cases = data.get("case", [])
    if not raw_cases:
        raise SuiteError(f"{path}: no [[case]] tables")
    root = path.parent.resolve()
    cases: list[Case] = []
    for i, raw in enumerate(raw_cases):
        case = _parse_case(i, raw, root, base_tol, base_decimate, path)
        if case.name in {c.name for c in cases}:
            raise SuiteError(f"{path}: two cases are named '{case.name}'")
        cases.append(case)
    return Suite(path, cases, data.get("description", ""))


def _parse_case(i: int, raw: Any, root: Path, base_tol: Tolerance, base_decimate: int, path: Path) -> Case:
    """One ``[[case]]`` table, checked, its paths resolved against the suite's folder ``root``."""
    if not isinstance(raw, dict):
        raise SuiteError(f"{path}: case[{i}] must be a table")
    _check(raw, CASE_KEYS, f"case[{i}].", path)
    name = raw.get("name")
    if name is None:
        raise SuiteError(f"{path}: case[{i}] needs a 'name'")
    if not _NAME_RE.match(name):
        raise SuiteError(f"{path}: case name '{name}' may hold only letters, digits, '_', '.', '-'")
    where = f"case '{name}'."
    if "scenario" not in raw:
        raise SuiteError(f"{path}: case '{name}' needs a 'scenario' (path relative to the suite file)")
    scenario = (root / raw["scenario"]).resolve()
    if not scenario.is_file():
        raise SuiteError(f"{path}: case '{name}': scenario not found: {scenario}")
    signals = raw.get("signals")
    if signals is not None:
        for j, s in enumerate(signals):
            if not isinstance(s, str) or "." not in s or s == "time":
                raise SuiteError(f"{path}: '{where}signals[{j}]' must be 'component.variable', got {s!r}")
        if len(set(signals)) != len(signals):
            raise SuiteError(f"{path}: '{where}signals' lists a signal twice")
    tol = _tolerance(raw, base_tol, where, path)
    return Case(
        name=name,
        scenario=scenario,
        reference=(root / raw.get("reference", f"references/{name}")).resolve(),
        signals=list(signals) if signals is not None else None,
        metrics=_metric_tolerances(raw.get("metrics", {}), tol, where, path),
        overrides=flatten(raw.get("set", {})),
        tolerance=tol,
        tolerances=_signal_tolerances(raw.get("tolerances", {}), signals, tol, where, path),
        decimate=_decimate(raw, where, base_decimate, path),
        description=raw.get("description", ""),
    )


def _metric_tolerances(raw: list | dict, tol: Tolerance, where: str, path: Path) -> dict[str, Tolerance]:
    metrics: dict[str, Tolerance] = {}
    if isinstance(raw, list):
        for j, m in enumerate(raw):
            if not isinstance(m, str):
                raise SuiteError(f"{path}: '{where}metrics[{j}]' must be a metric name, got {m!r}")
            metrics[m] = Tolerance(tol.rtol, tol.atol)
        return metrics
    for m, spec in raw.items():
        if not isinstance(spec, dict):
            raise SuiteError(f"{path}: '{where}metrics.{m}' must be a table like {{ rtol = 0.02 }}")
        _check(spec, METRIC_KEYS, f"{where}metrics.{m}.", path)
        metrics[m] = _tolerance(spec, Tolerance(tol.rtol, tol.atol), f"{where}metrics.{m}.", path)
    return metrics


def _signal_tolerances(raw: dict, signals: list | None, tol: Tolerance, where: str,
                       path: Path) -> dict[str, Tolerance]:
    per_signal: dict[str, Tolerance] = {}
    for s, spec in raw.items():
        if not isinstance(spec, dict):
            raise SuiteError(f"{path}: '{where}tolerances.{s}' must be a table like {{ atol = 0.01 }}")
        if signals is not None and s not in signals:
            raise SuiteError(f"{path}: '{where}tolerances.{s}': '{s}' is not in {where}signals")
        _check(spec, TOLERANCE_KEYS, f"{where}tolerances.{s}.", path)
        per_signal[s] = _tolerance(spec, tol, f"{where}tolerances.{s}.", path)
    return per_signal


def check_cases(suite: Suite, cases: list[Case], update: bool = False) -> list[dict]:
    """Load each case's scenario with its overrides (SuiteError names the case) and check that its
    reference exists (unless ``update``).  Returns the loaded scenarios."""
    loaded = []
    for c in cases:
        try:
            loaded.append(load_scenario(c.scenario, c.overrides))
        except InputError as exc:
            raise SuiteError(f"{suite.path}: case '{c.name}': {exc}") from None
        if not update:
            if not c.reference.is_dir():
                raise SuiteError(f"{suite.path}: case '{c.name}': reference not found: {c.reference} "
                                 "(create it with cosim regress --update)")
            needed = (["results.csv"] if c.compares_signals else []) + (["metrics.json"] if c.metrics else [])
            for f in needed:
                if not (c.reference / f).is_file():
                    raise SuiteError(f"{suite.path}: case '{c.name}': reference has no {f}: {c.reference / f}")
    return loaded


def plants_used(scenario: dict) -> set[str]:
    """Registered plant names a scenario uses: components' ``plant`` keys and any ``plant`` string
    inside a procedure's settings."""
    known = set(registry.names("plant"))
    found = {spec["plant"] for spec in scenario.get("components", {}).values() if "plant" in spec}

    def scan(obj):
        if isinstance(obj, dict):
            for k, v in obj.items():
                if k == "plant" and isinstance(v, str) and v in known:
                    found.add(v)
                else:
                    scan(v)
        elif isinstance(obj, list):
            for v in obj:
                scan(v)

    scan(scenario.get("procedure", {}))
    return found


def build_plants(names: Iterable[str]) -> dict[str, str]:
    """Build (or find in the cache) each plant FMU once, before any worker starts, so parallel
    cases never race on a build.  Returns plant -> error message for the builds that failed."""
    errors = {}
    for name in sorted(set(names)):
        try:
            registry.lookup("plant", name)()
        except registry.UnknownNameError as exc:
            raise SuiteError(str(exc)) from None
        except Exception as exc:  # a build failure fails the cases that need it, not the suite
            errors[name] = f"building plant '{name}' failed: {type(exc).__name__}: {exc}"
    return errors
