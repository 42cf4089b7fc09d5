"""The scenario an SSP was exported from, kept inside the archive as ``resources/cosim-scenario.toml``.

SSP 1.0 holds the system (components, parameters, connections, the default experiment) but not
what a scenario asks of a run: its algorithm and other ``[simulation]`` settings, ``[output]``
and ``[metrics]``.  ``cosim export-ssp`` writes them into this file (SSP 1.0 sec. 2: an archive's
``resources/`` may hold any file a tool needs; other tools ignore it), and ``cosim run
system.ssp`` reads them back (``merge``), so the SSP run gives the scenario run's rows and
metrics.  The SSD's ``DefaultExperiment`` stays the authority for start, stop and step.  Of the
components, the file keeps what FMI 3 clocks need and SSP 1.0 cannot say (``COMPONENT_KEYS``:
the ticks of triggered clocks, Scheduled Execution); a clock connection is an ordinary
``ssd:Connection``.
"""
from __future__ import annotations

import tomllib
import zipfile
from pathlib import Path

from cosim.core import toml_writer as tomlwrite
from cosim.core.errors import SSPError

NAME = "resources/cosim-scenario.toml"
#: the scenario tables the file carries
TABLES = ("seed", "simulation", "output", "metrics")
#: component keys the file carries (``interface`` only when it is "se")
COMPONENT_KEYS = ("clock_ticks", "interface")
#: [simulation] keys the SSD's DefaultExperiment and step annotation hold already
_IN_SSD = ("start_time", "stop_time", "step")


def _names(value) -> list[str]:
    """Every string inside a (nested) scenario value."""
    if isinstance(value, str):
        return [value]
    if isinstance(value, dict):
        return [n for v in value.values() for n in _names(v)]
    if isinstance(value, (list, tuple)):
        return [n for v in value for n in _names(v)]
    return []


def sidecar_text(sc: dict, exported: list[str]) -> str:
    """The TOML text of a loaded scenario's run settings (see the module docstring); outputs
    and metrics that name a component left out of the SSP (``exported``: the ones in it) are
    dropped."""
    gone = tuple(f"{n}." for n in sc["components"] if n not in exported)
    data = {key: sc[key] for key in TABLES if sc.get(key) not in (None, {})}
    data["simulation"] = {k: v for k, v in sc["simulation"].items()
                          if k not in _IN_SSD and v is not None}
    kept = {n: {k: spec[k] for k in COMPONENT_KEYS if k in spec
                and (k != "interface" or str(spec[k]).lower() == "se")}
            for n, spec in sc["components"].items() if n in exported}
    if any(kept.values()):
        data["components"] = {n: keys for n, keys in kept.items() if keys}
    if gone and "output" in data:
        data["output"] = {**data["output"], "variables": [
            v for v in data["output"].get("variables", []) if not v.startswith(gone)]}
    if gone and "metrics" in data:
        data["metrics"] = {k: m for k, m in data["metrics"].items()
                           if not any(n.startswith(gone) for n in _names(m))}
    return tomlwrite.dumps(data)


def read_sidecar(ssp: Path) -> dict:
    """The run settings stored in the SSP archive ``ssp`` ({} when it holds none)."""
    try:
        with zipfile.ZipFile(ssp) as z:
            if NAME not in z.namelist():
                return {}
            text = z.read(NAME).decode("utf-8")
    except (OSError, zipfile.BadZipFile):
        return {}  # the reader reports what is wrong with the archive
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SSPError(f"{ssp.name}: {NAME} is not valid TOML: {exc}") from None


def merge(data: dict, ssp: Path) -> dict:
    """``data`` (the scenario dict of the SSP's system) with the stored run settings."""
    stored = read_sidecar(ssp)
    out = {**data, **{k: v for k, v in stored.items() if k not in ("simulation", "components")}}
    if stored.get("components"):
        out["components"] = {n: {**spec, **{k: v for k, v in stored["components"].get(n, {}).items()
                                            if k in COMPONENT_KEYS}}
                             for n, spec in data["components"].items()}
    out["simulation"] = {**data["simulation"], **{k: v for k, v in stored.get("simulation", {}).items()
                                                 if k not in _IN_SSD}}
    return out
