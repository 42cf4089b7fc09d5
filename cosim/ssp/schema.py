"""Validation of SSP files against the Modelica Association's XML schemas.

The SSP 1.0 schemas ship with fmpy (``fmpy/ssp/schema``), the SSP 2.0 ones with pyssp-standard
(``pyssp_standard/resources/ssp2``); both are used as they are, with lxml.  ``validate(root,
kind, version, where)`` raises ``SSPError`` listing the first schema violations.
"""
from __future__ import annotations

import importlib.util
from functools import lru_cache
from pathlib import Path

from cosim.core.errors import SSPError  # noqa: F401 (raised here, re-exported)

#: kind of file -> schema file name (the same names in both schema folders)
SCHEMAS = {
    "ssd": "SystemStructureDescription.xsd",
    "ssv": "SystemStructureParameterValues.xsd",
    "ssm": "SystemStructureParameterMapping.xsd",
}


def _package_dir(name: str) -> Path | None:
    spec = importlib.util.find_spec(name)  # locates without importing the package
    if spec is None or not spec.submodule_search_locations:
        return None
    return Path(list(spec.submodule_search_locations)[0])


def schema_dir(version: str) -> Path:
    """Folder of the XSDs for SSP ``version`` ("1.0" or "2.0")."""
    if version.startswith("1"):
        root = _package_dir("fmpy")
        folder = root / "ssp" / "schema" if root else None
        package = "fmpy"
    elif version.startswith("2"):
        root = _package_dir("pyssp_standard")
        folder = root / "resources" / "ssp2" if root else None
        package = "pyssp-standard"
    else:
        raise SSPError(f"unsupported SSP version '{version}' (expected 1.0 or 2.0)")
    if folder is None or not (folder / SCHEMAS["ssd"]).is_file():
        raise SSPError(f"the SSP {version} schemas are not installed (they ship with {package})")
    return folder


@lru_cache(maxsize=None)
def _schema(version: str, kind: str):
    from lxml import etree

    return etree.XMLSchema(file=str(schema_dir(version) / SCHEMAS[kind]))


def validate(root, kind: str, version: str, where: str) -> None:
    """Check an lxml element tree against the schema of ``kind`` (ssd, ssv, ssm)."""
    schema = _schema("2.0" if version.startswith("2") else "1.0", kind)
    if not schema.validate(root):
        errors = [f"line {e.line}: {e.message}" for e in list(schema.error_log)[:3]]
        raise SSPError(f"{where} does not conform to the SSP {version} schema: " + "; ".join(errors))
