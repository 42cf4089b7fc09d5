"""Scenario: the TOML file a user writes, loaded, validated and built into a System.

Promise: ``load_scenario(path, overrides)`` returns a plain dict with every key checked (unknown
keys rejected by their key path), paths resolved relative to the scenario file and defaults
filled in; ``build_system(scenario)`` turns it into components, connections and events, checking
that every connected or recorded variable exists with the right causality.  Every user mistake
raises ``ScenarioError`` with one line that names the key path and what was expected.
"""
from __future__ import annotations

import copy
import difflib
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cosim.component import Component
from cosim.master import Connection, Event


class ScenarioError(ValueError):
    """A mistake in a scenario file (exit code 2)."""


TOP_KEYS = {
    "name": str,
    "description": str,
    "seed": int,
    "connections": list,
    "simulation": dict,
    "components": dict,
    "events": list,
    "output": dict,
    "metrics": dict,
    "sweep": dict,
    "procedure": dict,
}
SIMULATION_KEYS = {"start_time": float, "stop_time": float, "step": float, "algorithm": str, "rtol": float}
COMPONENT_KINDS = ("fmu", "plant", "controller", "source")
COMPONENT_KEYS = {
    "fmu": str,
    "plant": str,
    "controller": str,
    "source": str,
    "parameters": dict,
    "step": float,
    "interface": str,
    "rtol": float,
    "feedthrough": bool,
}
EVENT_KEYS = {"time": float, "set": dict}
OUTPUT_KEYS = {"variables": list, "plots": bool, "plot_variables": list}
PROCEDURE_KEYS = {"name": str, "settings": dict}
#: parameter names whose string values are file paths, resolved relative to the scenario file
PATH_PARAMETER_NAMES = {"file", "path", "library", "infile"}


def _is_path_parameter(key: str) -> bool:
    return key in PATH_PARAMETER_NAMES or key.endswith("_file") or key.endswith("_path")


# --------------------------------------------------------------------------------- loading
def load_scenario(path: str | Path, overrides: list[str] | dict[str, Any] = ()) -> dict:
    """Read, override (``key.path=value``), validate and resolve a scenario file."""
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"scenario file not found: {path}")
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: invalid TOML: {exc}") from None
    return scenario_from_dict(data, path.parent.resolve(), overrides, default_name=path.stem)


def scenario_from_dict(
    data: dict, base_dir: Path, overrides: list[str] | dict[str, Any] = (), default_name: str = "scenario"
) -> dict:
    """Validate a scenario given as a dict (paths relative to ``base_dir``)."""
    data = copy.deepcopy(data)
    items = overrides.items() if isinstance(overrides, dict) else [parse_override(o) for o in overrides]
    for key, value in items:
        set_dotted(data, key, value)
    _check_table(data, TOP_KEYS, "")
    data.setdefault("name", default_name)
    data.setdefault("seed", 0)
    data.setdefault("connections", [])
    data.setdefault("events", [])
    data.setdefault("metrics", {})
    data["base_dir"] = str(base_dir)

    sim = data.get("simulation")
    if sim is None:
        raise ScenarioError("missing [simulation] table (stop_time and step are required)")
    _check_table(sim, SIMULATION_KEYS, "simulation")
    for req in ("stop_time", "step"):
        if req not in sim:
            raise ScenarioError(f"simulation.{req} is required")
    sim.setdefault("start_time", 0.0)
    sim.setdefault("algorithm", "jacobi")
    sim.setdefault("rtol", 1e-6)
    for k in ("start_time", "stop_time", "step", "rtol"):
        sim[k] = float(sim[k])
    if sim["step"] <= 0 or not math.isfinite(sim["step"]):
        raise ScenarioError(f"simulation.step must be a positive number of seconds, got {sim['step']}")
    if not (math.isfinite(sim["start_time"]) and math.isfinite(sim["stop_time"])):
        raise ScenarioError("simulation.start_time and simulation.stop_time must be finite")
    if sim["stop_time"] <= sim["start_time"]:
        raise ScenarioError("simulation.stop_time must be greater than simulation.start_time")
    span = (sim["stop_time"] - sim["start_time"]) / sim["step"]
    if abs(span - round(span)) > 1e-6 * max(1.0, span):
        raise ScenarioError(
            f"simulation.stop_time - start_time = {sim['stop_time'] - sim['start_time']:g} s is not a "
            f"whole number of steps of {sim['step']:g} s")
    if sim["algorithm"] not in ("jacobi", "gauss-seidel"):
        raise ScenarioError(f"simulation.algorithm must be 'jacobi' or 'gauss-seidel', got '{sim['algorithm']}'")
    if not 0 < sim["rtol"] < 1:
        raise ScenarioError(f"simulation.rtol must be in (0, 1), got {sim['rtol']}")

    comps = data.get("components", {})
    if not comps and "procedure" not in data:
        raise ScenarioError("no [components.<name>] tables: a scenario needs at least one component")
    for name, spec in comps.items():
        where = f"components.{name}"
        if not isinstance(spec, dict):
            raise ScenarioError(f"{where} must be a table")
        if not name.isidentifier():
            raise ScenarioError(f"{where}: component names must be identifiers (letters, digits, _)")
        _check_table(spec, COMPONENT_KEYS, where)
        kinds = [k for k in COMPONENT_KINDS if k in spec]
        if len(kinds) != 1:
            raise ScenarioError(f"{where} needs exactly one of {', '.join(COMPONENT_KINDS)}, got {kinds or 'none'}")
        spec.setdefault("parameters", {})
        if "fmu" in spec:
            fmu = Path(spec["fmu"])
            spec["fmu"] = str(fmu if fmu.is_absolute() else (base_dir / fmu))
        for k, v in spec["parameters"].items():
            if isinstance(v, str) and _is_path_parameter(k) and v:
                p = Path(v)
                if not p.is_absolute():
                    spec["parameters"][k] = str(base_dir / p)
        step = spec.get("step", sim["step"])
        spec["step"] = float(step)
        ratio = spec["step"] / sim["step"]
        if spec["step"] <= 0 or abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
            raise ScenarioError(
                f"{where}.step = {spec['step']} must be a positive integer multiple of "
                f"simulation.step = {sim['step']}"
            )
        n_comp = (sim["stop_time"] - sim["start_time"]) / spec["step"]
        if abs(n_comp - round(n_comp)) > 1e-6 * max(1.0, n_comp):
            raise ScenarioError(
                f"{where}.step = {spec['step']:g} s does not divide the run "
                f"({sim['stop_time'] - sim['start_time']:g} s) into whole steps")

    conns = []
    for i, c in enumerate(data["connections"]):
        if not isinstance(c, str):
            raise ScenarioError(f"connections[{i}] must be a string 'a.out -> b.in'")
        conns.append(str(parse_connection(c, f"connections[{i}]")))
    data["connections"] = conns

    events = []
    for i, e in enumerate(data["events"]):
        where = f"events[{i}]"
        if not isinstance(e, dict):
            raise ScenarioError(f"{where} must be a table with 'time' and 'set'")
        _check_table(e, EVENT_KEYS, where)
        if "time" not in e or "set" not in e:
            raise ScenarioError(f"{where} needs 'time' and 'set'")
        for target in e["set"]:
            _split_var(target, f"{where}.set")
        events.append({"time": float(e["time"]), "set": dict(e["set"])})
    data["events"] = events

    out = data.setdefault("output", {})
    _check_table(out, OUTPUT_KEYS, "output")
    out.setdefault("plots", True)
    for key in ("variables", "plot_variables"):
        for i, v in enumerate(out.get(key, [])):
            if not isinstance(v, str):
                raise ScenarioError(f"output.{key}[{i}] must be a string 'component.variable'")
            _split_var(v, f"output.{key}[{i}]")

    for mname, mspec in data["metrics"].items():
        if not isinstance(mspec, dict):
            raise ScenarioError(f"metrics.{mname} must be a table")
    if "procedure" in data:
        _check_table(data["procedure"], PROCEDURE_KEYS, "procedure")
        if "name" not in data["procedure"]:
            raise ScenarioError("procedure.name is required")
        data["procedure"].setdefault("settings", {})
    return data


def parse_override(text: str) -> tuple[str, Any]:
    """``"simulation.stop_time=5"`` -> ("simulation.stop_time", 5.0); values parsed as TOML,
    anything that is not valid TOML is taken as a string."""
    if "=" not in text:
        raise ScenarioError(f"--set expects key.path=value, got '{text}'")
    key, raw = text.split("=", 1)
    key, raw = key.strip(), raw.strip()
    if not key:
        raise ScenarioError(f"--set expects key.path=value, got '{text}'")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value


def set_dotted(data: dict, key: str, value: Any) -> None:
    """Set ``data["a"]["b"]["c"] = value`` for key "a.b.c", creating tables on the way."""
    parts = key.split(".")
    d = data
    for p in parts[:-1]:
        nxt = d.setdefault(p, {})
        if not isinstance(nxt, dict):
            raise ScenarioError(f"cannot set '{key}': '{p}' is not a table")
        d = nxt
    d[parts[-1]] = value


def get_dotted(data: dict, key: str, default: Any = None) -> Any:
    d: Any = data
    for p in key.split("."):
        if not isinstance(d, dict) or p not in d:
            return default
        d = d[p]
    return d


def parse_connection(text: str, where: str = "connection") -> Connection:
    if "->" not in text:
        raise ScenarioError(f"{where}: expected 'a.out -> b.in', got '{text}'")
    left, right = (s.strip() for s in text.split("->", 1))
    src, src_var = _split_var(left, where)
    dst, dst_var = _split_var(right, where)
    return Connection(src, src_var, dst, dst_var)


def _split_var(text: str, where: str) -> tuple[str, str]:
    if "." not in text:
        raise ScenarioError(f"{where}: expected 'component.variable', got '{text}'")
    comp, var = text.split(".", 1)
    if not comp or not var:
        raise ScenarioError(f"{where}: expected 'component.variable', got '{text}'")
    return comp.strip(), var.strip()


_TYPE_NAMES = {str: "a string", int: "an integer", float: "a number", bool: "true or false", list: "a list", dict: "a table"}


def _check_table(table: dict, schema: dict, where: str) -> None:
    prefix = f"{where}." if where else ""
    for key, value in table.items():
        if key == "base_dir" and not where:
            continue
        if key not in schema:
            hint = difflib.get_close_matches(key, list(schema), n=1)
            extra = f" (did you mean '{hint[0]}'?)" if hint else f"; allowed: {', '.join(sorted(schema))}"
            raise ScenarioError(f"unknown key '{prefix}{key}'{extra}")
        expected = schema[key]
        ok = isinstance(value, expected) and not (expected in (int, float) and isinstance(value, bool))
        if expected is float and isinstance(value, int) and not isinstance(value, bool):
            ok = True
        if not ok:
            raise ScenarioError(f"'{prefix}{key}' must be {_TYPE_NAMES[expected]}, got {value!r}")


# --------------------------------------------------------------------------------- building
@dataclass
class System:
    components: dict[str, Component]
    connections: list[Connection]
    events: list[Event]
    recorded: list[tuple[str, str]]


def build_system(scenario: dict) -> System:
    """Components (not yet set up), connections, events and the recorded variables."""
    from cosim.fmu import FMUComponent, FMUInputError
    from cosim import registry

    sim = scenario["simulation"]
    comps: dict[str, Component] = {}
    try:
        for name, spec in scenario["components"].items():
            where = f"components.{name}"
            params = dict(spec["parameters"])
            try:
                if "fmu" in spec or "plant" in spec:
                    if "plant" in spec:
                        builder = registry.lookup("plant", spec["plant"])
                        fmu_path = Path(builder())
                    else:
                        fmu_path = Path(spec["fmu"])
                    comp = FMUComponent(
                        name,
                        fmu_path,
                        parameters=params,
                        interface=spec.get("interface"),
                        rtol=spec.get("rtol", sim["rtol"]),
                        feedthrough=spec.get("feedthrough"),
                    )
                else:
                    for bad in ("interface", "rtol"):
                        if bad in spec:
                            raise ScenarioError(f"{where}.{bad} applies only to FMU components")
                    kind = "controller" if "controller" in spec else "source"
                    cls = registry.lookup(kind, spec[kind])
                    typed = getattr(cls, "Settings", None)
                    keys = getattr(typed, "__dataclass_fields__", None) or getattr(cls, "PARAMETERS", {})
                    if "seed" in keys and "seed" not in params:
                        params["seed"] = scenario["seed"]  # one seed reaches every random element
                    comp = cls(name, **params)
                    if "feedthrough" in spec:
                        comp.feedthrough = bool(spec["feedthrough"])
            except ScenarioError:
                raise
            except (ValueError, TypeError, KeyError) as exc:
                msg = str(exc).strip("'\"")
                if not msg.startswith(("FMU", "component", "unknown", "corrupt", "not an FMU")):
                    msg = f"{where}: {msg}"
                raise ScenarioError(msg) from None
            comp.rate = int(round(spec["step"] / sim["step"]))
            comps[name] = comp

        connections = [parse_connection(c) for c in scenario["connections"]]
        seen_inputs: dict[tuple[str, str], str] = {}
        for c in connections:
            where = f"connection '{c}'"
            _check_var(comps, c.src, c.src_var, "output", where)
            _check_var(comps, c.dst, c.dst_var, "input", where)
            key = (c.dst, c.dst_var)
            if key in seen_inputs:
                raise ScenarioError(f"{where}: input {c.dst}.{c.dst_var} is already driven by '{seen_inputs[key]}'")
            seen_inputs[key] = str(c)

        events = []
        for i, e in enumerate(scenario["events"]):
            for target, value in e["set"].items():
                comp, var = _split_var(target, f"events[{i}].set")
                where = f"events[{i}].set '{target}'"
                if comp not in comps:
                    raise ScenarioError(f"{where}: no component '{comp}'{_hint(comp, comps)}")
                c = comps[comp]
                if var in c.inputs:
                    if (comp, var) in seen_inputs:
                        raise ScenarioError(f"{where}: input is driven by '{seen_inputs[(comp, var)]}'; an event can only set an unconnected input")
                elif var in c.parameters or isinstance(c, FMUComponent):
                    if isinstance(c, FMUComponent):
                        try:
                            c._check_settable(var, value)
                        except FMUInputError as exc:
                            raise ScenarioError(f"{where}: {exc}") from None
                        v = c._vars[var]
                        if v.causality == "parameter" and v.variability != "tunable":
                            raise ScenarioError(f"{where}: parameter '{var}' is {v.variability}, not tunable, so it cannot change during a run")
                else:
                    raise ScenarioError(f"{where}: '{comp}' has no input or parameter '{var}'")
                events.append(Event(e["time"], comp, var, value))

        out = scenario["output"]
        if "variables" in out:
            recorded = [_split_var(v, "output.variables") for v in out["variables"]]
            for comp, var in recorded:
                _check_var(comps, comp, var, "any", f"output.variables '{comp}.{var}'")
        else:
            recorded = [(n, v) for n, c in comps.items() for v in c.outputs]
    except BaseException:
        for c in comps.values():
            c.terminate()
        raise
    return System(comps, connections, events, recorded)


def _hint(name: str, names) -> str:
    close = difflib.get_close_matches(name, list(names), n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""


def _check_var(comps: dict, comp: str, var: str, role: str, where: str) -> None:
    if comp not in comps:
        raise ScenarioError(f"{where}: no component '{comp}'{_hint(comp, comps)}")
    c = comps[comp]
    if role == "output" and var not in c.outputs:
        if var in c.inputs:
            raise ScenarioError(f"{where}: '{comp}.{var}' is an input, not an output")
        raise ScenarioError(f"{where}: '{comp}' has no output '{var}'{_hint(var, c.outputs)}")
    if role == "input" and var not in c.inputs:
        if var in c.outputs:
            raise ScenarioError(f"{where}: '{comp}.{var}' is an output, not an input")
        raise ScenarioError(f"{where}: '{comp}' has no input '{var}'{_hint(var, c.inputs)}")
    if role == "any" and var not in c.outputs and var not in c.inputs:
        raise ScenarioError(f"{where}: '{comp}' has no variable '{var}'{_hint(var, {**c.outputs, **c.inputs})}")
