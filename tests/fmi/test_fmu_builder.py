"""cosim.fmi.builder: cache reuse, rebuild on source change, atomic concurrent builds, errors."""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest

from cosim.fmi.builder import build_fmu, cache_dir, source_hash

SLAVE = textwrap.dedent(
    """
    from pythonfmu import Fmi2Causality, Fmi2Slave, Real
    from {pkg}.gain import GAIN

    class Scaler(Fmi2Slave):
        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.u = 0.0
            self.y = 0.0
            self.register_variable(Real("u", causality=Fmi2Causality.input))
            self.register_variable(Real("y", causality=Fmi2Causality.output))

        def do_step(self, t, h):
            self.y = GAIN * self.u
            return True
    """
)


@pytest.fixture
def project(tmp_path, monkeypatch):
    """A throw-away importable package ``<pkg>`` with a data file and a slave script using it."""
    pkg = f"scalerpkg_{tmp_path.name.replace('-', '_')}"
    src = tmp_path / "src"
    (src / pkg / "data").mkdir(parents=True)
    (src / pkg / "__init__.py").write_text("")
    (src / pkg / "gain.py").write_text("GAIN = 2.0\n")
    (src / pkg / "data" / "table.csv").write_text("a,b\n1,2\n")
    script = tmp_path / "scaler_slave.py"
    script.write_text(SLAVE.format(pkg=pkg))
    monkeypatch.syspath_prepend(str(src))
    monkeypatch.setenv("COSIM_FMU_CACHE", str(tmp_path / "cache"))
    yield pkg, src / pkg, script
    for name in [m for m in sys.modules if m.startswith(pkg)]:
        del sys.modules[name]


def run_scaler(path: Path, u: float) -> float:
    import numpy as np
    from fmpy import simulate_fmu

    inputs = np.array([(0.0, u), (1.0, u)], dtype=[("time", float), ("u", float)])
    res = simulate_fmu(str(path), stop_time=0.1, output_interval=0.05, input=inputs,
                       output=["y"])
    return float(res["y"][-1])


def test_build_reuse_and_rebuild(project):
    pkg, pkg_dir, script = project
    first = build_fmu(script, packages=(pkg,))
    assert first.parent == cache_dir() == Path(os.environ["COSIM_FMU_CACHE"])
    names = zipfile.ZipFile(first).namelist()
    assert f"resources/{pkg}/gain.py" in names
    assert f"resources/{pkg}/data/table.csv" in names  # data files travel with the package
    assert not any("__pycache__" in n for n in names)
    assert run_scaler(first, 1.5) == pytest.approx(3.0)

    inode = first.stat().st_ino  # a rebuild replaces the file (its mtime is the cache's use clock)
    (pkg_dir / "__pycache__").mkdir(exist_ok=True)  # byte code is not part of the key
    (pkg_dir / "__pycache__" / "gain.cpython-311.pyc").write_bytes(b"\0junk")
    again = build_fmu(script, packages=(pkg,))
    assert again == first and again.stat().st_ino == inode  # reused, not rebuilt

    # a change of physics (package source) rebuilds under a new key
    (pkg_dir / "gain.py").write_text("GAIN = 5.0\n")
    changed = build_fmu(script, packages=(pkg,))
    assert changed != first and changed.is_file() and first.is_file()
    assert b"GAIN = 5.0" in zipfile.ZipFile(changed).read(f"resources/{pkg}/gain.py")

    # a change of a data file also rebuilds
    (pkg_dir / "data" / "table.csv").write_text("a,b\n1,3\n")
    assert build_fmu(script, packages=(pkg,)) not in (first, changed)

    # and so does a change of the slave script
    script.write_text(script.read_text() + "\n# comment\n")
    assert source_hash(script, (pkg,)) not in {p.stem.split("-")[-1] for p in (first, changed)}
    assert build_fmu(script, packages=(pkg,)).stem.split("-")[-1] == source_hash(
        script, (pkg,), {"canHandleVariableCommunicationStepSize": True,
                         "canGetAndSetFMUstate": True, "canSerializeFMUstate": True})[:20]
    # no temporary build folders left in the cache
    assert not [p for p in cache_dir().iterdir() if p.name.startswith(".build-")]


def test_build_restores_sys_path_and_modules(project):
    pkg, _, script = project
    sys.modules.pop(script.stem, None)  # an FMU run in this process imports its slave module
    before = list(sys.path)
    build_fmu(script, packages=(pkg,))
    assert sys.path == before
    assert script.stem not in sys.modules


def test_concurrent_builds_give_one_valid_fmu(project, tmp_path):
    pkg, pkg_dir, script = project
    code = textwrap.dedent(
        f"""
        import sys
        sys.path.insert(0, {str(pkg_dir.parent)!r})
        from cosim.fmi.builder import build_fmu
        print(build_fmu({str(script)!r}, packages=({pkg!r},)))
        """
    )
    # not this process's sys.path: FMUs loaded in-process leave their resources folders on it
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, env=env) for _ in range(3)]
    outs = [p.communicate(timeout=120) for p in procs]
    assert all(p.returncode == 0 for p in procs), [o[1] for o in outs]
    paths = {o[0].strip() for o in outs}
    assert len(paths) == 1
    path = Path(paths.pop())
    assert zipfile.ZipFile(path).testzip() is None
    assert run_scaler(path, 2.0) == pytest.approx(4.0)
    assert [p.name for p in cache_dir().iterdir()] == [path.name]


def test_missing_script_is_value_error(tmp_path):
    with pytest.raises(ValueError, match="nope_slave.py"):
        build_fmu(tmp_path / "nope_slave.py")


def test_broken_script_is_runtime_error_naming_it(project, tmp_path):
    pkg, _, _ = project
    bad = tmp_path / "broken_slave.py"
    bad.write_text("x = 1\n")  # no Fmi2Slave subclass
    with pytest.raises(RuntimeError, match="broken_slave.py"):
        build_fmu(bad, packages=(pkg,))
    bad2 = tmp_path / "syntax_slave.py"
    bad2.write_text("def (:\n")
    with pytest.raises(RuntimeError, match="syntax_slave.py"):
        build_fmu(bad2, packages=(pkg,))
    assert not [p for p in cache_dir().iterdir() if p.suffix == ".fmu"]


def test_unknown_package_is_value_error(project):
    _, _, script = project
    with pytest.raises(ValueError, match="no_such_package_xyz"):
        build_fmu(script, packages=("no_such_package_xyz",))


def test_build_all_builds_registered_plants(monkeypatch, tmp_path):
    monkeypatch.setenv("COSIM_FMU_CACHE", str(tmp_path / "cache"))
    from cosim.fmus import build_all

    built = build_all()
    assert "pendulum" in built
    assert built["pendulum"].is_file() and built["pendulum"].parent == tmp_path / "cache"
