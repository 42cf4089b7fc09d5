"""Shared fixtures: FMUs built for the tests from independent tools (CasADi's FMU export)."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

from tests.helpers import ROOT, TINY_SWEEP, run_cli  # noqa: F401
from tests.helpers.c_fmus import (  # noqa: F401  (the C test FMUs' fixtures, for every test)
    all_types_fmu,
    bouncing_ball_fmu,
    state_space_fmu,
    stopper_fmu,
    thermostat_fmu,
    vanderpol_cs_fmu,
    vanderpol_fmu,
)


@pytest.fixture(scope="session", autouse=True)
def _test_caches(tmp_path_factory):
    """The FMU and JIT caches of a test session in its temporary folder (never the user's
    ~/.cache/cosim), unless the caller chose them (CI sets COSIM_FMU_CACHE); subprocesses the
    tests start inherit them.  The folder is the session's, shared by its pytest-xdist workers
    (each worker's own temporary folder is below it), so an FMU or an NLP library one worker
    built is found by the other: both caches write whole files only (``os.replace``)."""
    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent  # .../pytest-N/popen-gwK -> .../pytest-N, the session's
    with pytest.MonkeyPatch.context() as mp:
        for var, name in (("COSIM_FMU_CACHE", "fmu-cache"), ("COSIM_JIT_CACHE", "jit-cache")):
            if not os.environ.get(var):
                folder = base / name
                folder.mkdir(exist_ok=True)
                mp.setenv(var, str(folder))
        yield


@pytest.fixture(scope="session", autouse=True)
def _pythonfmu_state_released():
    """FMUs the tests instantiate with fmpy directly (``FMU2Slave``/``FMU2Model``, bypassing
    ``cosim.fmi.loading``) get the same treatment as cosim's own: a pythonfmu 0.7 library's
    global interpreter state is released after instantiation, so its unload at the end of the
    test process does not free it twice (``cosim.fmi.loading.release_python_state``; glibc's
    "corrupted double-linked list" at exit, issue 27)."""
    from fmpy.fmi2 import FMU2Model, FMU2Slave

    from cosim.fmi.loading import release_python_state

    originals = {cls: cls.instantiate for cls in (FMU2Slave, FMU2Model)}

    def wrapped(original):
        def instantiate(self, *args, **kwargs):
            out = original(self, *args, **kwargs)
            release_python_state(self)
            return out
        return instantiate

    with pytest.MonkeyPatch.context() as mp:
        for cls, original in originals.items():
            mp.setattr(cls, "instantiate", wrapped(original))
        yield


def _casadi_fmu(dest: Path, name: str, build) -> Path:
    """Export, compile and pack an FMI 3.0 Model Exchange FMU with CasADi's DaeBuilder."""
    import casadi as ca
    import fmpy

    cwd = os.getcwd()
    dest.mkdir(parents=True, exist_ok=True)
    os.chdir(dest)
    try:
        dae = ca.DaeBuilder(name)
        build(dae)
        files = dae.export_fmu()
        inc = os.path.join(os.path.dirname(fmpy.__file__), "c-code")
        files = dae.compile_fmu(files, {"include_dirs": [inc]})
        return dest / dae.pack_fmu(files, {"path": f"{name}.fmu"})
    finally:
        os.chdir(cwd)


def _vdp(dae):
    x = dae.add("x", "local", "continuous", {"start": 2.0})
    v = dae.add("v", "local", "continuous", {"start": 0.0})
    u = dae.add("u", "input", "continuous", {"start": 0.0})
    mu = dae.add("mu", "parameter", "tunable", {"start": 1.0})
    dae.eq(dae.der(x), v)
    dae.eq(dae.der(v), mu * (1 - x ** 2) * v - x + u)
    y = dae.add("y", "output", "continuous", {})
    dae.eq(y, x)
    w = dae.add("w", "output", "continuous", {})
    dae.eq(w, v)


@pytest.fixture(scope="session")
def vdp_me_fmu(tmp_path_factory) -> Path:
    """Van der Pol oscillator xdd = mu (1 - x^2) xd - x + u as an FMI 3.0 ME FMU (CasADi)."""
    return _casadi_fmu(tmp_path_factory.mktemp("vdp"), "vdp", _vdp)


FAILING_SLAVE = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status


class Failing(Fmi2Slave):
    """x' = 1; doStep fails once t reaches fail_time (for the error-path tests)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.x = 0.0
        self.fail_time = 0.5
        self.register_variable(Real("x", causality=Fmi2Causality.output))
        self.register_variable(Real("fail_time", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))

    def do_step(self, current_time, step_size):
        if current_time >= self.fail_time - 1e-12:
            self.log("pressure exceeded its design limit", status=Fmi2Status.error)
            return False
        self.x += step_size
        return True
'''


@pytest.fixture(scope="session")
def failing_fmu(tmp_path_factory) -> Path:
    """A pythonfmu FMU whose doStep returns an error from t = fail_time on."""
    from cosim.fmi.builder import build_fmu

    d = tmp_path_factory.mktemp("failing")
    script = d / "failing_slave.py"
    script.write_text(FAILING_SLAVE)
    return build_fmu(script, packages=())


@pytest.fixture(scope="module")
def pendulum_fmu(request) -> Path:
    """The bundled cart-pendulum FMU, the one fixture for it: pythonfmu's by default (scenarios'
    ``plant = "pendulum"`` is the compiled one); a test module with ``PENDULUM_FMU = "compiled"``
    gets the compiled (C) one, and ``parametrize("pendulum_fmu", ["compiled", "python"],
    indirect=True)`` gives each in turn."""
    from cosim.fmus import pendulum

    kind = getattr(request, "param", None) or getattr(request.module, "PENDULUM_FMU", "python")
    return pendulum.build_compiled() if kind == "compiled" else pendulum.build_python()
