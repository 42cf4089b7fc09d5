"""Scenario: the TOML file a user writes, loaded and validated into a plain dict.

Promise: ``load_scenario(path, overrides)`` returns a plain dict with every key checked (unknown
keys rejected by their key path, every number finite), paths resolved relative to the scenario
file and defaults filled in; ``build_system(scenario)`` (``cosim.scenario.build_system``) turns it into
components, connections and events, checking that every connected or recorded variable exists
with the right causality.  Every user mistake raises ``ScenarioError`` (an ``InputError``: exit
code 2) with one line that names the key path and what was expected.

Path-valued keys are declared by the component's class (``cosim.scenario.path_keys``: the ``path=True``
fields of its ``Settings``, else its ``PATH_PARAMETERS``, else the naming convention ``file``,
``path``, ``*_file``, ``*_path``).  A controller's reduced model names files too (``model_paths``):
``model_parameters.fmu`` of ``model = "fmu"`` and the file of ``model = "file.py:function"``.
Relative paths are resolved against the scenario file's folder.  A MuJoCo model file (``.xml``)
given as a component's ``fmu`` or as ``model_parameters.fmu`` is wrapped into its FMU on first
use (``cosim wrap mujoco``, cached by content) and the loaded scenario names that FMU.
"""
from __future__ import annotations

import copy
import logging
import math
import tomllib
from pathlib import Path
from typing import Any

from cosim.core.errors import InputError, ScenarioError  # noqa: F401 (ScenarioError: raised here, re-exported)
from cosim.core.limits import check_steps, plain_name, regular_file
from cosim.core.settings import check_table, printable
from cosim.core.system import Connection
from cosim.fmus.mujoco_wrap import wrap_mujoco
from cosim.master.result_files import FORMATS
from cosim.master.step_control import StepControl
from cosim.models.user_model import is_file_model, split_file_model
from cosim.scenario.dotted_keys import get_dotted, set_dotted, split_key  # noqa: F401  (re-exported)
from cosim.scenario.path_keys import component_path_keys, is_path_key
from cosim.ssp import include_system, is_ssp, ssp_scenario

_log = logging.getLogger(__name__)


_NUM = (int, float)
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
    "system": str,
}
SIMULATION_KEYS = {"start_time": _NUM, "stop_time": _NUM, "step": _NUM, "algorithm": str, "rtol": _NUM,
                   "step_timeout": _NUM, "setup_timeout": _NUM, "memory_limit_mib": _NUM,
                   "cpu_limit_s": _NUM, "rollback": bool, "component_timing": bool,
                   "step_control": dict, "extrapolation": int}
COMPONENT_KINDS = ("fmu", "plant", "controller", "source")
COMPONENT_KEYS = {
    "fmu": str,
    "plant": str,
    "fmu_kind": str,
    "controller": str,
    "source": str,
    "parameters": dict,
    "step": _NUM,
    "interface": str,
    "clock_ticks": dict,
    "rtol": _NUM,
    "feedthrough": bool,
    "isolation": str,
    "step_timeout": _NUM,
    "setup_timeout": _NUM,
    "memory_limit_mib": _NUM,
    "cpu_limit_s": _NUM,
}
CONNECTION_KEYS = {"from": str, "to": str, "factor": _NUM, "offset": _NUM}
EVENT_KEYS = {"time": _NUM, "set": dict}
OUTPUT_KEYS = {"variables": list, "plots": bool, "plot_variables": list, "allow_large": bool,
               "format": list}
PROCEDURE_KEYS = {"name": str, "settings": dict}


def _check(table: dict, schema: dict, where: str) -> None:
    """The shared checker (``cosim.core.settings.check_table``) raising ScenarioError."""
    try:
        check_table(table, schema, where)
    except InputError as exc:
        raise ScenarioError(str(exc)) from None


# --------------------------------------------------------------------------------- loading
def read_toml(path: Path, error: type[InputError] | None = None, what: str = "scenario") -> dict:
    """A TOML file as a dict; a missing file, non-UTF-8 bytes or bad TOML is one line (``error``)."""
    error = error or ScenarioError
    try:  # a regular file within COSIM_MAX_SCENARIO_BYTES, checked before it is read
        regular_file(path, f"{what} file", "COSIM_MAX_SCENARIO_BYTES")
    except InputError as exc:
        raise error(str(exc)) from None
    try:
        return tomllib.loads(path.read_bytes().decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not UTF-8 text (byte {exc.start}); TOML files must be UTF-8") from None
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: invalid TOML: {exc}") from None


def load_scenario(path: str | Path, overrides: list[str] | dict[str, Any] = ()) -> dict:
    """Read, override (``key.path=value``), validate and resolve a scenario file."""
    path = Path(path)

    if is_ssp(path):
        data, base = ssp_scenario(path)
        return scenario_from_dict(data, base, overrides, default_name=data["name"])
    data = read_toml(path)
    return scenario_from_dict(data, path.parent.resolve(), overrides, default_name=path.stem)


def scenario_from_dict(
    data: dict, base_dir: Path, overrides: list[str] | dict[str, Any] = (), default_name: str = "scenario"
) -> dict:
    """Validate a scenario given as a dict (paths relative to ``base_dir``)."""
    data = copy.deepcopy(data)
    items = list(overrides.items() if isinstance(overrides, dict) else [parse_override(o) for o in overrides])
    shortened = any(k in ("simulation.stop_time", "simulation") for k, _ in items)
    for key, value in items:
        set_dotted(data, key, value)
    if "system" in data:  # an SSP as the plant system, extended by this scenario

        data = include_system(data, base_dir)
    data.pop("base_dir", None)
    check_finite(data)
    _check(data, TOP_KEYS, "")
    data.setdefault("name", default_name)
    plain_name(data["name"])
    data.setdefault("seed", 0)
    data.setdefault("connections", [])
    data.setdefault("events", [])
    data.setdefault("metrics", {})
    data["base_dir"] = str(base_dir)
    sim = _simulation(data.get("simulation"))
    comps = data.get("components", {})
    if not comps and "procedure" not in data:
        raise ScenarioError("no [components.<name>] tables: a scenario needs at least one component")
    for name, spec in comps.items():
        _component(name, spec, sim, Path(base_dir))
    data["connections"] = _connections(data["connections"])
    data["events"] = _events(data["events"], sim, drop_late=shortened)
    _output(data.setdefault("output", {}))
    for mname, mspec in data["metrics"].items():
        if not isinstance(mspec, dict):
            raise ScenarioError(f"metrics.{mname} must be a table")
    if "procedure" in data:
        _check(data["procedure"], PROCEDURE_KEYS, "procedure")
        if "name" not in data["procedure"]:
            raise ScenarioError("procedure.name is required")
        data["procedure"].setdefault("settings", {})
    return data


def check_finite(value: Any, where: str = "") -> None:
    """ScenarioError naming the key path of the first NaN or infinite number in ``value``."""
    if isinstance(value, float) and not math.isfinite(value):
        raise ScenarioError(f"'{where}' must be finite, got {value!r}")
    if isinstance(value, dict):
        for k, v in value.items():
            check_finite(v, f"{where}.{k}" if where else str(k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            check_finite(v, f"{where}[{i}]")


def _whole(n: float) -> bool:
    return abs(n - round(n)) <= 1e-6 * max(1.0, n)


def _simulation(sim: Any) -> dict:
    """The checked ``[simulation]`` table with its defaults (times in s, as floats)."""
    if sim is None:
        raise ScenarioError("missing [simulation] table (stop_time and step are required)")
    _check(sim, SIMULATION_KEYS, "simulation")
    for req in ("stop_time", "step"):
        if req not in sim:
            raise ScenarioError(f"simulation.{req} is required")
    sim.setdefault("start_time", 0.0)
    sim.setdefault("algorithm", "jacobi")
    sim.setdefault("rtol", 1e-6)
    for k in ("start_time", "stop_time", "step", "rtol"):
        sim[k] = float(sim[k])
    if sim["step"] <= 0:
        raise ScenarioError(f"simulation.step must be a positive number of seconds, got {sim['step']}")
    if sim["stop_time"] <= sim["start_time"]:
        raise ScenarioError("simulation.stop_time must be greater than simulation.start_time")
    duration = sim["stop_time"] - sim["start_time"]
    check_steps(duration, sim["step"], "simulation")
    if not _whole(duration / sim["step"]):
        raise ScenarioError(
            f"simulation.stop_time - start_time = {duration:g} s is not a "
            f"whole number of steps of {sim['step']:g} s")
    if sim["algorithm"] not in ("jacobi", "gauss-seidel"):
        raise ScenarioError(f"simulation.algorithm must be 'jacobi' or 'gauss-seidel', got '{sim['algorithm']}'")
    if not 0 < sim["rtol"] < 1:
        raise ScenarioError(f"simulation.rtol must be in (0, 1), got {sim['rtol']}")
    if sim.get("extrapolation", 0) not in (0, 1, 2):
        raise ScenarioError(f"simulation.extrapolation must be 0, 1 or 2, got {sim['extrapolation']}")
    if "step_control" in sim:
        StepControl.parse(sim["step_control"])  # checked here; parsed again by the runner
    return sim


def _component(name: str, spec: Any, sim: dict, base_dir: Path) -> None:
    """Check one ``[components.<name>]`` table in place: kind, paths, step."""
    where = f"components.{printable(name)}"
    if not name.isidentifier():
        raise ScenarioError(f"{where}: component names must be identifiers (letters, digits, _)")
    if not isinstance(spec, dict):
        raise ScenarioError(f"{where} must be a table")
    _check(spec, COMPONENT_KEYS, where)
    kinds = [k for k in COMPONENT_KINDS if k in spec]
    if len(kinds) != 1:
        raise ScenarioError(f"{where} needs exactly one of {', '.join(COMPONENT_KINDS)}, got {kinds or 'none'}")
    spec.setdefault("parameters", {})
    if "fmu" in spec:
        fmu = Path(spec["fmu"])
        spec["fmu"] = wrapped(fmu if fmu.is_absolute() else (base_dir / fmu), f"{where}.fmu")
    keys = component_path_keys(spec)
    for k, v in spec["parameters"].items():
        if isinstance(v, str) and v and is_path_key(k, keys):
            p = Path(v)
            if not p.is_absolute():
                spec["parameters"][k] = str(base_dir / p)
    model_paths(spec["parameters"], base_dir)
    spec["step"] = float(spec.get("step", sim["step"]))
    ratio = spec["step"] / sim["step"]
    if not math.isfinite(ratio) or spec["step"] <= 0 or abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
        raise ScenarioError(
            f"{where}.step = {spec['step']} must be a positive integer multiple of "
            f"simulation.step = {sim['step']}"
        )
    if not _whole((sim["stop_time"] - sim["start_time"]) / spec["step"]):
        raise ScenarioError(
            f"{where}.step = {spec['step']:g} s does not divide the run "
            f"({sim['stop_time'] - sim['start_time']:g} s) into whole steps")


def model_paths(params: dict, base_dir: Path) -> None:
    """Resolve (in place) the files a controller's reduced model names: ``model_parameters.fmu``
    when ``model = "fmu"``, and the file of ``model = "path/to/file.py:function"``."""
    model = params.get("model")
    mp = params.get("model_parameters")
    if model == "fmu" and isinstance(mp, dict) and isinstance(mp.get("fmu"), str) and mp["fmu"]:
        fmu = Path(mp["fmu"])
        mp["fmu"] = wrapped(fmu if fmu.is_absolute() else base_dir / fmu, "model_parameters.fmu")
    elif is_file_model(model):
        file, function = split_file_model(model)
        if not Path(file).is_absolute():
            params["model"] = f"{base_dir / file}:{function}"


def wrapped(path: Path, where: str) -> str:
    """``path`` itself, or for a MuJoCo model file (``.xml``) named where an FMU is expected the
    FMU ``cosim wrap mujoco`` makes of it (built on first use, then cached by content)."""
    if path.suffix.lower() != ".xml":
        return str(path)

    try:
        return str(wrap_mujoco(path))
    except InputError as exc:
        raise ScenarioError(f"{where}: {exc}") from None


def _connections(raw: list) -> list[str]:
    conns = []
    for i, c in enumerate(raw):
        if isinstance(c, dict):  # {from, to, factor, offset}: to = factor * from + offset
            _check(c, CONNECTION_KEYS, f"connections[{i}]")
            conn = parse_connection(c, f"connections[{i}]")
            conns.append({"from": f"{conn.src}.{conn.src_var}", "to": f"{conn.dst}.{conn.dst_var}",
                          "factor": conn.factor, "offset": conn.offset})
            continue
        if not isinstance(c, str):
            raise ScenarioError(f"connections[{i}] must be a string 'a.out -> b.in' or a table "
                                "{from, to, factor, offset}")
        conns.append(str(parse_connection(c, f"connections[{i}]")))
    return conns


def _events(raw: list, sim: dict, drop_late: bool = False) -> list[dict]:
    """Checked ``[[events]]``: a time inside the run (an event takes effect at the first
    communication point at or after it, so it must come before the last step starts).  With
    ``drop_late`` (the stop time came from an override, e.g. a suite's shortened run) events
    after the run are dropped with a logged warning instead."""
    events, dropped = [], []
    last = sim["stop_time"] - sim["step"]
    for i, e in enumerate(raw):
        where = f"events[{i}]"
        if not isinstance(e, dict):
            raise ScenarioError(f"{where} must be a table with 'time' and 'set'")
        _check(e, EVENT_KEYS, where)
        if "time" not in e or "set" not in e:
            raise ScenarioError(f"{where} needs 'time' and 'set'")
        t = float(e["time"])
        if drop_late and t > last + 1e-9 * sim["step"]:
            dropped.append(t)
            continue
        if t < sim["start_time"] or t > last + 1e-9 * sim["step"]:
            raise ScenarioError(
                f"{where}.time = {t:g} s is outside the run: it must lie in [{sim['start_time']:g}, "
                f"{last:g}] s (start_time to the start of the last step) to take effect")
        for target in e["set"]:
            split_var(target, f"{where}.set")
        events.append({"time": t, "set": dict(e["set"])})
    if dropped:  # one line, however many
        _log.info("%d event(s) after the run dropped (stop_time %g s was overridden; times %g to "
                  "%g s)", len(dropped), sim["stop_time"], min(dropped), max(dropped))
    return events


def _output(out: dict) -> None:
    _check(out, OUTPUT_KEYS, "output")
    out.setdefault("plots", True)

    for i, f in enumerate(out.setdefault("format", ["csv"])):
        if f not in FORMATS:
            raise ScenarioError(f"output.format[{i}] = {f!r}: choose from {', '.join(FORMATS)}")
    for key in ("variables", "plot_variables"):
        seen: set[str] = set()
        for i, v in enumerate(out.get(key, [])):
            if not isinstance(v, str):
                raise ScenarioError(f"output.{key}[{i}] must be a string 'component.variable'")
            split_var(v, f"output.{key}[{i}]")
            if v in seen:
                raise ScenarioError(f"output.{key}[{i}]: '{printable(v)}' is listed twice")
            seen.add(v)


def parse_override(text: str) -> tuple[str, Any]:
    """``"simulation.stop_time=5"`` -> ("simulation.stop_time", 5.0); values parsed as TOML,
    anything that is not valid TOML is taken as a string."""
    if "=" not in text:
        raise ScenarioError(f"--set expects key.path=value, got '{text}'")
    key, raw = text.split("=", 1)
    key, raw = key.strip(), raw.strip()
    try:
        split_key(key)
    except ScenarioError:
        raise ScenarioError(f"--set expects key.path=value, got '{text}'") from None
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value


def parse_connection(text: str | dict, where: str = "connection") -> Connection:
    if isinstance(text, dict):
        if "from" not in text or "to" not in text:
            raise ScenarioError(f"{where}: a connection table needs 'from' and 'to'")
        src, src_var = split_var(text["from"], where)
        dst, dst_var = split_var(text["to"], where)
        return Connection(src, src_var, dst, dst_var, float(text.get("factor", 1.0)),
                          float(text.get("offset", 0.0)))
    if "->" not in text:
        raise ScenarioError(f"{where}: expected 'a.out -> b.in', got '{text}'")
    left, right = (s.strip() for s in text.split("->", 1))
    src, src_var = split_var(left, where)
    dst, dst_var = split_var(right, where)
    return Connection(src, src_var, dst, dst_var)


def split_var(text: str, where: str) -> tuple[str, str]:
    """``"comp.var"`` -> ("comp", "var"); ScenarioError otherwise."""
    if "." not in text:
        raise ScenarioError(f"{where}: expected 'component.variable', got '{text}'")
    comp, var = text.split(".", 1)
    if not comp.strip() or not var.strip():
        raise ScenarioError(f"{where}: expected 'component.variable', got '{text}'")
    return comp.strip(), var.strip()


_split_var = split_var  # the old private name


