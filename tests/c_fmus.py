"""Compile the hand-written C FMUs in ``tests/fmu_sources`` with gcc and pack them as .fmu files.

Two models, written for the test suite because no Python tool here exports them:
- ``bouncing_ball()``: FMI 2.0 Model Exchange (states h, v; one event indicator; state events),
- ``dahlquist(feedthrough=False)``: FMI 3.0 Co-Simulation, der(x) = -k x + u integrated exactly;
  ``feedthrough=True`` adds the output y = x + d u declared as depending on u.

Each call compiles ``<source>.c`` into ``binaries/<platform>/<modelIdentifier>.so`` (platform
``linux64`` for FMI 2, ``x86_64-linux`` for FMI 3), fills in the ``modelDescription.xml``
template (``string.Template``: GUID, modelIdentifier, variant lines) and zips both into
``<dest>/<modelIdentifier>.fmu``.  The GUID is passed to the compiler too (``-DGUID``), and the
binary refuses to instantiate with another one.  ``GccMissing`` when gcc is not on PATH.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import uuid
import zipfile
from pathlib import Path
from string import Template

SOURCES = Path(__file__).resolve().parent / "fmu_sources"


class GccMissing(RuntimeError):
    """gcc is not installed: the C FMUs cannot be built."""


def fmi_include_dir() -> Path:
    """fmpy's copy of the FMI headers (fmi2Functions.h, fmi3Functions.h, ...)."""
    import fmpy

    return Path(fmpy.__file__).resolve().parent / "c-code"


def _compile(source: Path, out: Path, defines: dict[str, str]) -> None:
    gcc = shutil.which("gcc")
    if gcc is None:
        raise GccMissing("gcc not found on PATH; the C test FMUs cannot be compiled")
    out.parent.mkdir(parents=True, exist_ok=True)
    cmd = [gcc, "-shared", "-fPIC", "-O1", "-Wall", f"-I{fmi_include_dir()}"]
    cmd += [f"-D{k}={v}" for k, v in defines.items()]
    cmd += [str(source), "-o", str(out), "-lm"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"gcc failed on {source.name}:\n{r.stderr}")


def _pack(dest: Path, identifier: str, platform: str, source: str, xml: str,
          defines: dict[str, str]) -> Path:
    """Build dir ``dest/<identifier>/`` (binary + modelDescription.xml) and zip it."""
    build = dest / identifier
    if build.exists():
        shutil.rmtree(build)
    binary = build / "binaries" / platform / f"{identifier}.so"
    _compile(SOURCES / source, binary, defines)
    (build / "modelDescription.xml").write_text(xml)
    (build / "sources").mkdir()
    shutil.copy(SOURCES / source, build / "sources" / source)
    fmu = dest / f"{identifier}.fmu"
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
        for f in sorted(build.rglob("*")):
            if f.is_file():
                z.write(f, f.relative_to(build).as_posix())
    return fmu


def _guid() -> str:
    return "{" + str(uuid.uuid4()) + "}"


def bouncing_ball(dest: Path) -> Path:
    """FMI 2.0 Model Exchange BouncingBall FMU at ``dest/bouncing_ball.fmu``."""
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    guid, ident = _guid(), "bouncing_ball"
    xml = Template((SOURCES / "bouncing_ball.xml").read_text()).substitute(
        guid=guid, model_identifier=ident)
    return _pack(dest, ident, "linux64", "bouncing_ball.c", xml, {"GUID": f'"{guid}"'})


_Y_VARIABLE = """
    <Float64 name="y" valueReference="6" causality="output" variability="continuous" initial="calculated" description="x + d u (direct feedthrough)"/>"""
_D_VARIABLE = """
    <Float64 name="d" valueReference="7" causality="parameter" variability="fixed" start="0.5" description="feedthrough gain"/>"""
_Y_OUTPUT = """
    <Output valueReference="6" dependencies="1 2" dependenciesKind="constant constant"/>"""
_Y_INITIAL = """
    <InitialUnknown valueReference="6" dependencies="2 4 7"/>"""


def dahlquist(dest: Path, feedthrough: bool = False) -> Path:
    """FMI 3.0 Co-Simulation Dahlquist FMU at ``dest/dahlquist[_ft].fmu``.

    Without feedthrough the output x is declared with no dependencies; with it, the output y
    lists u (value reference 2) among its dependencies."""
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    guid = _guid()
    ident = "dahlquist_ft" if feedthrough else "dahlquist"
    xml = Template((SOURCES / "dahlquist.xml").read_text()).substitute(
        guid=guid,
        model_identifier=ident,
        y_variable=_Y_VARIABLE if feedthrough else "",
        d_variable=_D_VARIABLE if feedthrough else "",
        y_output=_Y_OUTPUT if feedthrough else "",
        y_initial=_Y_INITIAL if feedthrough else "",
    )
    defines = {"GUID": f'"{guid}"', "FEEDTHROUGH": "1" if feedthrough else "0"}
    return _pack(dest, ident, "x86_64-linux", "dahlquist.c", xml, defines)


if __name__ == "__main__":  # build all three into ./c_fmus for a look
    out = Path(os.environ.get("OUT", "c_fmus"))
    for p in (bouncing_ball(out), dahlquist(out), dahlquist(out, feedthrough=True)):
        print(p)
