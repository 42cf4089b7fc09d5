"""The scenario an SSP was exported from, kept inside the archive as ``resources/cosim-scenario.toml``.

SSP 1.0 holds the system (components, parameters, connections, the default experiment) but not
what a scenario asks of a run: its algorithm and other ``[simulation]`` settings, ``[output]``
and ``[metrics]``.  ``cosim export-ssp`` writes them into this file (SSP 1.0 sec. 2: an archive's
``resources/`` may hold any file a tool needs; other tools ignore it), and ``cosim run
system.ssp`` reads them back (``merge``), so the SSP run gives the scenario run's rows and
metrics.  The SSD's ``DefaultExperiment`` stays the authority for start, stop and step.
"""
from __future__ import annotations

import tomllib
import zipfile
from pathlib import Path

from cosim import tomlwrite
from cosim.errors import SSPError

NAME = "resources/cosim-scenario.toml"
#: the scenario tables the file carries
TABLES = ("seed", "simulation", "output", "metrics")
#: [simulation] keys the SSD's DefaultExperiment and step annotation hold already
_IN_SSD = ("start_time", "stop_time", "step")


def sidecar_text(sc: dict) -> str:
    """The TOML text of a loaded scenario's run settings (see the module docstring)."""
    data = {key: sc[key] for key in TABLES if sc.get(key) not in (None, {})}
    data["simulation"] = {k: v for k, v in sc["simulation"].items()
                          if k not in _IN_SSD and v is not None}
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
    out = {**data, **{k: v for k, v in stored.items() if k != "simulation"}}
    out["simulation"] = {**data["simulation"], **{k: v for k, v in stored.get("simulation", {}).items()
                                                 if k not in _IN_SSD}}
    return out
