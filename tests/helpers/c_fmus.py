"""Compile the hand-written C FMUs in ``tests/helpers/fmu_sources`` with gcc and pack them as .fmu files.

Two models, written for the test suite because no Python tool here exports them:
- ``bouncing_ball()``: FMI 2.0 Model Exchange (states h, v; one event indicator; state events),
- ``dahlquist(feedthrough=False)``: FMI 3.0 Co-Simulation, der(x) = -k x + u integrated exactly;
  ``feedthrough=True`` adds the output y = x + d u declared as depending on u,
- ``vanderpol()``: FMI 3.0 Model Exchange Van der Pol oscillator with an input and a termination
  request at ``stop_time``,
and those built by ``build(dest, model)`` (see each source's header comment).
Models written later implement only the API functions they need: the rest come as weak stubs
from ``fmi3_stubs.c`` / ``fmi2_stubs.c``, linked into the same binary.

Each call compiles ``<source>.c`` into ``binaries/<platform>/<modelIdentifier>.so`` (platform
``linux64`` for FMI 2, ``x86_64-linux`` for FMI 3), fills in the ``modelDescription.xml``
template (``string.Template``: GUID, modelIdentifier, variant lines) and zips both into
``<dest>/<modelIdentifier>.fmu``.  The GUID is passed to the compiler too (``-DGUID``), and the
binary refuses to instantiate with another one.  ``GccMissing`` when gcc is not on PATH.
"""
from __future__ import annotations

import math
import os
import shutil
import subprocess
import uuid
import zipfile
from pathlib import Path
from string import Template

import numpy as np

SOURCES = Path(__file__).resolve().parent / "fmu_sources"


class GccMissing(RuntimeError):
    """gcc is not installed: the C FMUs cannot be built."""


def fmi_include_dir() -> Path:
    """fmpy's copy of the FMI headers (fmi2Functions.h, fmi3Functions.h, ...)."""
    import fmpy

    return Path(fmpy.__file__).resolve().parent / "c-code"


def _compile(sources: list[Path], out: Path, defines: dict[str, str]) -> None:
    gcc = shutil.which("gcc")
    if gcc is None:
        raise GccMissing("gcc not found on PATH; the C test FMUs cannot be compiled")
    out.parent.mkdir(parents=True, exist_ok=True)
    cmd = [gcc, "-shared", "-fPIC", "-O1", "-Wall", f"-I{fmi_include_dir()}"]
    cmd += [f"-D{k}={v}" for k, v in defines.items()]
    cmd += [str(s) for s in sources] + ["-o", str(out), "-lm"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"gcc failed on {sources[0].name}:\n{r.stderr}")


def _pack(dest: Path, identifier: str, platform: str, source: str, xml: str,
          defines: dict[str, str]) -> Path:
    """Build dir ``dest/<identifier>/`` (binary + modelDescription.xml) and zip it."""
    build = dest / identifier
    if build.exists():
        shutil.rmtree(build)
    binary = build / "binaries" / platform / f"{identifier}.so"
    # the model, plus weak stubs for the API functions it leaves out (fmi2_stubs.c, fmi3_stubs.c)
    stubs = "fmi3_stubs.c" if platform == "x86_64-linux" else "fmi2_stubs.c"
    sources = [SOURCES / source] + ([SOURCES / stubs] if source not in _COMPLETE else [])
    _compile(sources, binary, defines)
    (build / "modelDescription.xml").write_text(xml)
    (build / "sources").mkdir()
    for f in sources + list(SOURCES.glob("*.h")):
        shutil.copy(f, build / "sources" / f.name)
    fmu = dest / f"{identifier}.fmu"
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
        for f in sorted(build.rglob("*")):
            if f.is_file():
                z.write(f, f.relative_to(build).as_posix())
    return fmu


#: sources that define every API function themselves (written before the stub files existed)
_COMPLETE = {"bouncing_ball.c", "dahlquist.c"}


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


def built(tmp_path_factory, fn, **kw) -> Path:
    """``fn(<fresh temporary folder>, **kw)`` for a pytest fixture; skips the test without gcc."""
    import pytest

    try:
        return fn(tmp_path_factory.mktemp("c_fmus"), **kw)
    except GccMissing as exc:
        pytest.skip(str(exc))


def build(dest: Path, model: str, fmi3: bool = True, identifier: str | None = None,
          substitutions: dict[str, str] | None = None, defines: dict[str, str] | None = None) -> Path:
    """Build ``fmu_sources/<model>.c`` with its ``<model>.xml`` into ``dest/<identifier>.fmu``.

    substitutions: extra ``$name`` fields of the XML template; defines: extra -D macros."""
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    guid, ident = _guid(), identifier or model
    xml = Template((SOURCES / f"{model}.xml").read_text()).substitute(
        guid=guid, model_identifier=ident, **(substitutions or {}))
    platform = "x86_64-linux" if fmi3 else "linux64"
    return _pack(dest, ident, platform, f"{model}.c", xml,
                 {"GUID": f'"{guid}"', **(defines or {})})


def vanderpol(dest: Path) -> Path:
    """FMI 3.0 Model Exchange Van der Pol oscillator (input u, parameters mu, stop_time)."""
    return build(dest, "vanderpol")


def stopper(dest: Path) -> Path:
    """FMI 2.0 Co-Simulation clock x = t that ends the run at ``stop_time`` (fmi2Discard)."""
    return build(dest, "stopper", fmi3=False)


def vanderpol_cs(dest: Path, identifier: str = "vanderpol_cs") -> Path:
    """FMI 2.0 Co-Simulation Van der Pol oscillator with coupling inputs u0, u1 (one RK4 step per
    doStep: a step costs well under a microsecond)."""
    return build(dest, "vanderpol_cs", fmi3=False, identifier=identifier)


def clocks(dest: Path, interval: float = 1.0, shift: float = 0.0, identifier: str = "clocks") -> Path:
    """FMI 3.0 clocked model (Co-Simulation with event mode and Scheduled Execution in one
    binary) on the Reference FMUs' Clocks schedule; inClock1 ticks at shift + k interval (s)."""
    return build(dest, "clocks", identifier=identifier,
                 substitutions={"interval": repr(float(interval)), "shift": repr(float(shift))})


def all_types(dest: Path) -> Path:
    """FMI 3.0 Co-Simulation feedthrough y_T = u_T of every FMI 3 variable type T."""
    return build(dest, "all_types")


def state_space(dest: Path) -> Path:
    """FMI 3.0 Model Exchange der(x) = A x + u with arrays sized by the structural parameter n."""
    return build(dest, "state_space")


def thermostat(dest: Path) -> Path:
    """FMI 3.0 Model Exchange thermostat: discrete input, state events, time events."""
    return build(dest, "thermostat")


def pendulum_me(dest: Path, directional: bool = True) -> Path:
    """FMI 2.0 Model Exchange damped pendulum with a torque input; ``directional``: declare
    providesDirectionalDerivative (the binary implements it either way)."""
    ident = "pendulum_me" if directional else "pendulum_me_fd"
    return build(dest, "pendulum_me", fmi3=False, identifier=ident,
                 substitutions={"directional": "true" if directional else "false"})


def fmpy_cs_slave(path: Path, instance_name: str):
    """(fmpy FMU2Slave, {variable name: value reference}) of an FMI 2 CS FMU, instantiated and
    initialised at t = 0 (the reference loops of tests and benchmarks drive it by hand)."""
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave

    from tests.helpers.unzipped import unzipped

    md = read_model_description(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped(path),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=instance_name)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    return fmu, {v.name: v.valueReference for v in md.modelVariables}


# ---------------------------------------------------------------- pytest fixtures
def _fixture(fn):
    """A session fixture building ``fn``'s FMU once (tests/conftest.py imports them all)."""
    import pytest

    @pytest.fixture(scope="session", name=f"{fn.__name__}_fmu")
    def fixture(tmp_path_factory):
        return built(tmp_path_factory, fn)

    fixture.__doc__ = fn.__doc__
    return fixture


bouncing_ball_fmu = _fixture(bouncing_ball)
vanderpol_fmu = _fixture(vanderpol)
stopper_fmu = _fixture(stopper)
vanderpol_cs_fmu = _fixture(vanderpol_cs)
all_types_fmu = _fixture(all_types)
state_space_fmu = _fixture(state_space)
thermostat_fmu = _fixture(thermostat)


# ------------------------------------------------------------------ analytic references
#: gravity of the bouncing ball model, m/s^2 (its start value)
G = 9.81


def ball_reference(t_end: float, h0: float, e_of_t, v_min: float = 0.1):
    """Analytic bounce times and a function (h, v)(t) of the ball dropped at rest from h0.

    Bounce k at t_k rebounds with speed w_k = e(t_k) w_{k-1} (w_0 = sqrt(2 g h0) the impact speed
    of the first fall, t_1 = sqrt(2 h0 / g)), and flies 2 w_k / g; it rests once w_k < v_min."""
    t1 = math.sqrt(2 * h0 / G)
    bounces, speeds = [t1], []
    w = math.sqrt(2 * G * h0)
    while bounces[-1] < t_end:
        w *= e_of_t(bounces[-1])
        if w < v_min:
            speeds.append(0.0)
            break
        speeds.append(w)
        bounces.append(bounces[-1] + 2 * w / G)

    def state(t: float):
        if t < t1:
            return h0 - G * t * t / 2, -G * t
        k = int(np.searchsorted(bounces, t, side="right")) - 1
        tau, w = t - bounces[k], speeds[k]
        if w == 0.0:
            return 0.0, 0.0
        return w * tau - G * tau * tau / 2, w - G * tau

    return np.array(bounces), speeds, state



if __name__ == "__main__":  # build all three into ./c_fmus for a look
    out = Path(os.environ.get("OUT", "c_fmus"))
    for p in (bouncing_ball(out), dahlquist(out), dahlquist(out, feedthrough=True)):
        print(p)
