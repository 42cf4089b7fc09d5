"""Model description: read an FMU's modelDescription.xml and answer questions about it.

``read_description(path)`` validates the file (a regular file, a zip within ``cosim.core.limits``,
parses) and returns fmpy's
``ModelDescription``; the helpers below choose the interface, read the declared feedthrough and
list the variables for ``cosim inspect``.  Every mistake a user can make about the file is an
``FMUInputError`` (an ``InputError``: exit code 2) naming the FMU.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from cosim.core import limits
from cosim.core.errors import InputError
from cosim.core.units import variable_unit


class FMUInputError(InputError):
    """A user's mistake about an FMU: file, variable name, causality or value."""


def read_description(path: Path):
    """fmpy ModelDescription of the FMU at ``path``; FMUInputError if missing or corrupt."""
    from fmpy import read_model_description

    path = Path(path)
    try:  # a regular file within the size limits, checked before fmpy reads it
        members = {m.filename: m for m in limits.archive_members(path, "FMU")}
    except InputError as exc:
        raise FMUInputError(str(exc)) from None
    md = members.get("modelDescription.xml")
    if md is not None and md.file_size > limits.limit("COSIM_MAX_XML_BYTES"):
        raise FMUInputError(f"FMU {path}: modelDescription.xml is {md.file_size} bytes, more "
                            f"than the limit (COSIM_MAX_XML_BYTES)")
    try:
        return read_model_description(str(path), validate=False)
    except Exception as exc:  # fmpy raises plain Exceptions for broken XML
        raise FMUInputError(f"corrupt FMU {path}: {exc}") from None


def dimensions_text(v) -> str:
    """'' for a scalar, else '[3]', '[n]', '[n,n]': each dimension fixed or a structural
    parameter's name."""
    dims = getattr(v, "dimensions", None) or []
    if not dims:
        return ""
    names = [d.start if d.start is not None else (d.variable.name if d.variable is not None
                                                  else f"vr{d.valueReference}") for d in dims]
    return f"[{','.join(str(n) for n in names)}]"


def describe_variables(md) -> list[dict[str, Any]]:
    """Rows (name, causality, variability, type, start, unit, dims, description) for
    ``cosim inspect``."""
    rows = []
    for v in md.modelVariables:
        rows.append(
            dict(
                name=v.name,
                causality=v.causality,
                variability=v.variability,
                type=v.type,
                start=v.start,
                unit=variable_unit(v),
                display_unit=getattr(v, "displayUnit", None) or "",
                dims=dimensions_text(v),
                description=v.description or "",
            )
        )
    return rows


def choose_interface(md, requested: str | None, path: Path) -> str:
    """'cs' or 'me': the requested interface if the FMU has it, else Co-Simulation first."""
    has_cs, has_me = md.coSimulation is not None, md.modelExchange is not None
    if requested is None:
        return "cs" if has_cs else "me"
    requested = requested.lower()
    if requested not in ("cs", "me"):
        raise FMUInputError(f"interface must be 'cs' or 'me', got '{requested}'")
    if requested == "cs" and not has_cs:
        raise FMUInputError(f"FMU {path.name} has no Co-Simulation interface")
    if requested == "me" and not has_me:
        raise FMUInputError(f"FMU {path.name} has no Model Exchange interface")
    return requested


def has_feedthrough(md) -> bool:
    """True when some output is declared to depend on an input (ModelStructure).  Outputs with
    no declared dependencies are taken as not feedthrough (a Co-Simulation FMU computes its
    outputs at the end of a step); a scenario can override with ``feedthrough = true``."""
    inputs = {id(v) for v in md.modelVariables if v.causality == "input"}
    for unknown in getattr(md, "outputs", []) or []:
        deps = getattr(unknown, "dependencies", None)
        if deps and any(id(d) in inputs for d in deps):
            return True
    return False


def check_supported(md, path: Path) -> None:
    """FMUInputError, before anything is instantiated, for what ``FMUComponent`` does not run:
    FMUs with clocks or Scheduled Execution only (``cosim.fmi.factory`` picks their classes)
    and FMI 1.0."""
    name = Path(path).name
    if md.fmiVersion.startswith("1"):
        raise FMUInputError(f"FMU {name} is FMI {md.fmiVersion}: only FMI 2.0 and 3.0 are supported")
    if md.coSimulation is None and md.modelExchange is None:
        raise FMUInputError(f"FMU {name} offers only Scheduled Execution: run it as "
                            "cosim.fmi.scheduled_component.ScheduledFMU (cosim run does)")
    clocks = [v.name for v in md.modelVariables if v.type == "Clock"]
    if clocks:
        raise FMUInputError(f"FMU {name} has clock variables ({', '.join(clocks[:3])}"
                            f"{', ...' if len(clocks) > 3 else ''}): run it as "
                            "cosim.fmi.clocked.ClockedCoSimulation (cosim run does)")
