"""Building a validated scenario dict into a System: components, connections, events, recorded.

``build_system(scenario)`` makes every component (FMUs through ``cosim.fmi``, controllers and
sources through the registry), then checks every connection, event target and recorded variable
against the components' variables (names, causality, tunability).  A mistake raises
``ScenarioError`` naming the key path; components already made are terminated first.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from cosim.core import registry
from cosim.core.component import Component
from cosim.core.errors import did_you_mean
from cosim.core.progress import phase
from cosim.core.system import Connection, Event
from cosim.core.units import connection_units
from cosim.fmi import FMUComponent, FMUInputError
from cosim.fmi.arrays import expand_connection, expand_variable
from cosim.fmi.factory import fmu_component
from cosim.fmi.step_constraint import check_step
from cosim.fmi.values import connection_problem
from cosim.scenario.scenario_file import ScenarioError, parse_connection, split_var


@dataclass
class System:
    components: dict[str, Component]
    connections: list[Connection]
    events: list[Event]
    recorded: list[tuple[str, str]]


def build_system(scenario: dict) -> System:
    """Components (not yet set up), connections, events and the recorded variables."""
    sim = scenario["simulation"]
    comps: dict[str, Component] = {}
    try:
        for name, spec in scenario["components"].items():
            comp = _make_component(name, spec, sim, scenario["seed"])
            comp.rate = int(round(spec["step"] / sim["step"]))
            comps[name] = comp
            check_step(comp, spec["step"], f"components.{name}.step")
        connections, driven = _connections(comps, scenario["connections"])
        events = _events(comps, scenario["events"], driven)
        recorded = _recorded(comps, scenario["output"])
        check_run_size(scenario, len(comps), len(recorded))
    except BaseException:
        for c in comps.values():
            c.terminate()
        raise
    return System(comps, connections, events, recorded)


def _message(exc: BaseException) -> str:
    """The exception's text with its quotes intact (a KeyError's str() adds its own quotes)."""
    if isinstance(exc, KeyError) and len(exc.args) == 1 and isinstance(exc.args[0], str):
        return exc.args[0]
    return str(exc)


#: values of a bundled plant's ``fmu_kind`` key
FMU_KINDS = ("default", "c", "python")


def plant_fmu(spec: dict) -> Path:
    """The FMU of a ``plant = NAME`` component spec: of its ``fmu_kind`` ("c": compiled,
    "python": pythonfmu, "default": compiled where the plant has one and a C compiler is found).
    Without ``fmu_kind``, a non-empty String parameter (a turbine's ``wind_field_file``) picks
    "python": compiled FMUs take Real parameters only.  ScenarioError for a bad kind."""
    import inspect

    build = registry.lookup("plant", spec["plant"])
    kind = spec.get("fmu_kind")
    if kind is None and any(isinstance(v, str) and v for v in spec.get("parameters", {}).values()):
        kind = "python"
    if kind is None:
        return Path(build())
    if kind not in FMU_KINDS:
        raise ScenarioError(f"fmu_kind must be one of {', '.join(FMU_KINDS)}, got {kind!r}")
    if "kind" in inspect.signature(build).parameters:
        return Path(build(kind=kind))
    if kind == "c":
        raise ScenarioError(f"plant {spec['plant']} has no compiled FMU (fmu_kind = \"c\")")
    return Path(build())


def _make_component(name: str, spec: dict, sim: dict, seed: int) -> Component:
    where = f"components.{name}"
    params = dict(spec["parameters"])
    try:
        if "fmu" in spec or "plant" in spec:
            if "plant" in spec:
                with phase(f"building FMU {spec['plant']} (or finding it in the cache)"):
                    fmu_path = plant_fmu(spec)
            else:
                fmu_path = Path(spec["fmu"])
            with phase(f"loading {fmu_path.name} for component '{name}'"):
                return fmu_component(name, fmu_path, spec, params, spec.get("rtol", sim["rtol"]))
        for bad in ("interface", "rtol", "fmu_kind", "clock_ticks"):
            if bad in spec:
                raise ScenarioError(f"{where}.{bad} applies only to FMU components")
        kind = "controller" if "controller" in spec else "source"
        cls = registry.lookup(kind, spec[kind])
        if "seed" in _parameter_names(cls) and "seed" not in params:
            params["seed"] = seed  # one seed reaches every random element
        with phase(f"creating component '{name}' ({kind} {spec[kind]})"):
            comp = cls(name, **params)
        if "feedthrough" in spec:
            comp.feedthrough = bool(spec["feedthrough"])
        return comp
    except ScenarioError:
        raise
    except (ValueError, TypeError, KeyError) as exc:
        msg = _message(exc)
        if not msg.startswith(("FMU", "component", "unknown", "corrupt", "not an FMU", where)):
            msg = f"{where}: {msg}"
        raise ScenarioError(msg) from None


def _parameter_names(cls) -> set[str]:
    import dataclasses

    settings = getattr(cls, "Settings", None)
    if settings is not None and dataclasses.is_dataclass(settings):
        return {f.name for f in dataclasses.fields(settings)}
    return set(getattr(cls, "PARAMETERS", {}))


def _check_var(comps: dict, comp: str, var: str, role: str, where: str) -> None:
    if comp not in comps:
        raise ScenarioError(f"{where}: no component '{comp}'{_hint(comp, comps)}")
    c = comps[comp]
    if role == "output" and var not in c.outputs:
        if var in c.inputs:
            raise ScenarioError(f"{where}: '{comp}.{var}' is an input, not an output")
        raise ScenarioError(f"{where}: '{comp}' has no output '{var}'{_ports(var, c.outputs, 'outputs')}")
    if role == "input" and var not in c.inputs:
        if var in c.outputs:
            raise ScenarioError(f"{where}: '{comp}.{var}' is an output, not an input")
        raise ScenarioError(f"{where}: '{comp}' has no input '{var}'{_ports(var, c.inputs, 'inputs')}")
    if role == "any" and var not in c.outputs and var not in c.inputs:
        raise ScenarioError(f"{where}: '{comp}' has no variable '{var}'"
                            f"{_ports(var, {**c.outputs, **c.inputs}, 'variables')}")


def _ports(name: str, names, what: str, shown: int = 12) -> str:
    """The close name, if any, and the valid ones (the first ``shown``, then how many more):
    " (did you mean 'x'?); inputs: a, b, c" -- one line whatever the component's size."""
    known = sorted(names)
    listed = ", ".join(known[:shown]) + (f" ... and {len(known) - shown} more"
                                          if len(known) > shown else "")
    return f"{_hint(name, known)}; {what}: {listed or 'none'}"


def _hint(name: str, names) -> str:
    """" (did you mean 'x'?)" when a known name is close, else nothing."""
    hint = did_you_mean(name, names)
    return hint if hint.startswith(" (") else ""


def _connections(comps: dict, texts: list[str]) -> tuple[list[Connection], dict[tuple[str, str], str]]:
    """The connections (whole arrays: one per element), checked: names, causality, kinds and
    units (``cosim.core.units.connection_units``; not for a table that declares its own factor or
    offset, which is the user's conversion)."""
    connections = [(e, isinstance(c, dict) and ("factor" in c or "offset" in c)) for c in texts
                   for e in expand_connection(comps, parse_connection(c))]
    driven: dict[tuple[str, str], str] = {}
    for c, declared in connections:
        where = f"connection '{c}'"
        _check_var(comps, c.src, c.src_var, "output", where)
        _check_var(comps, c.dst, c.dst_var, "input", where)
        problem = connection_problem(comps[c.src], c.src_var, comps[c.dst], c.dst_var)
        if problem:
            raise ScenarioError(f"{where}: {problem}")
        if not declared:
            connection_units(comps[c.src], c.src_var, comps[c.dst], c.dst_var, where)
        key = (c.dst, c.dst_var)
        if key in driven:
            raise ScenarioError(f"{where}: input {c.dst}.{c.dst_var} is already driven by '{driven[key]}'")
        driven[key] = str(c)
    return [c for c, _ in connections], driven


def _events(comps: dict, raw: list[dict], driven: dict) -> list[Event]:
    events = []
    for i, e in enumerate(raw):
        for target, value in e["set"].items():
            comp, var = split_var(target, f"events[{i}].set")
            where = f"events[{i}].set '{target}'"
            if comp not in comps:
                raise ScenarioError(f"{where}: no component '{comp}'{_hint(comp, comps)}")
            _check_event_target(comps[comp], comp, var, value, where, driven)
            events.append(Event(e["time"], comp, var, value))
    return events


def _check_event_target(c: Component, comp: str, var: str, value, where: str, driven: dict) -> None:
    if var in c.inputs:
        if (comp, var) in driven:
            raise ScenarioError(f"{where}: input is driven by '{driven[(comp, var)]}'; "
                                "an event can only set an unconnected input")
        if isinstance(c, FMUComponent) and var in getattr(c, "_vars", {}):
            try:  # the value must fit the input's type (a String for an Int32 is bad input)
                c._check_settable(var, value)
            except FMUInputError as exc:
                raise ScenarioError(f"{where}: {exc}") from None
    elif isinstance(c, FMUComponent):
        try:
            c._check_settable(var, value)
        except FMUInputError as exc:
            raise ScenarioError(f"{where}: {exc}") from None
        v = c._vars[var]
        if v.causality == "parameter" and v.variability != "tunable":
            raise ScenarioError(f"{where}: parameter '{var}' is {v.variability}, not tunable, "
                                "so it cannot change during a run")
    elif var not in c.parameters:
        raise ScenarioError(f"{where}: '{comp}' has no input or parameter '{var}'")


def _recorded(comps: dict, out: dict) -> list[tuple[str, str]]:
    if "variables" not in out:
        return [(n, v) for n, c in comps.items() for v in c.outputs]

    recorded = [split_var(v, "output.variables") for v in out["variables"]]
    recorded = [(c, e) for c, v in recorded  # whole arrays: one column per element
                for e in (expand_variable(comps[c], v) if c in comps else [v])]
    for comp, var in recorded:
        _check_var(comps, comp, var, "any", f"output.variables '{comp}.{var}'")
    return recorded


#: a run above either bound is refused unless ``[output] allow_large = true`` (``--yes``)
MAX_RESULTS_BYTES = 10e9
MAX_LOWER_BOUND_S = 3600.0
#: bytes of one CSV value (a float printed with full precision and its comma)
BYTES_PER_VALUE = 20
#: the master's lowest cost per component and step on this project's reference machine (README)
SECONDS_PER_COMPONENT_STEP = 5e-6


def run_size(scenario: dict, n_components: int, n_columns: int) -> dict[str, float]:
    """Estimate of a run's size: steps, rows, values, results.csv bytes and a lower bound of its
    wall time in s (every component at the master's floor cost per step)."""
    sim = scenario["simulation"]
    steps = round((sim["stop_time"] - sim["start_time"]) / sim["step"])
    values = (steps + 1) * (n_columns + 1)
    return {"steps": steps, "values": values, "bytes": values * BYTES_PER_VALUE,
            "seconds": steps * max(1, n_components) * SECONDS_PER_COMPONENT_STEP}


def check_run_size(scenario: dict, n_components: int, n_columns: int) -> None:
    """ScenarioError with the estimate when a run is very large and not confirmed."""
    if scenario["output"].get("allow_large"):
        return
    size = run_size(scenario, n_components, n_columns)
    if size["bytes"] <= MAX_RESULTS_BYTES and size["seconds"] <= MAX_LOWER_BOUND_S:
        return
    raise ScenarioError(
        f"this run is very large: {size['steps']:.3g} steps x {n_columns + 1} columns = about "
        f"{size['bytes'] / 1e9:.3g} GB of results.csv and at least {size['seconds'] / 3600:.3g} h; "
        "record fewer variables (output.variables), shorten it, or confirm with --yes "
        "(output.allow_large = true)")
