"""No heap corruption at exit after mixed runs (issue 27 item 5).

A process that ran the Python LQR and its exported FMU in turn ended with glibc's ``corrupted
double-linked list``: pythonfmu 0.7's export library released its interpreter state twice when
it was unloaded (``cosim.fmi.loading.release_python_state``).  The mix runs here in one process
(``tests/helpers/exit_mix.py``) under glibc's heap checks (``MALLOC_CHECK_=3``, with the debug allocator
preloaded where glibc needs it, >= 2.34); the process and the controller FMU's child processes
must exit cleanly with nothing on stderr about the heap.  The corruption struck at random (in 1
to 5 of 10 child processes before the fix, depending on the heap's layout); valgrind finds its
cause every time (see ``release_python_state``), so the long version runs the mix 200 times
(run once on 2026-12-25: passed, exit code 0, 400 runs in 519 s; benchmarks/records/exit_memory/)."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from cosim.commands.cli import main
from tests.helpers import ROOT

DEBUG_MALLOC = Path("/lib/x86_64-linux-gnu/libc_malloc_debug.so.0")
HEAP_ERRORS = ("corrupted", "double free", "free(): invalid", "malloc(): ", "munmap_chunk")


@pytest.fixture(scope="module")
def lqr_fmu(tmp_path_factory):
    out = tmp_path_factory.mktemp("export") / "PendulumLQR.fmu"
    assert main(["export-fmu", str(ROOT / "scenarios/pendulum_lqr.toml"), "--component", "ctrl",
                 "--out", str(out)]) == 0
    return out


def run_mix(n: int, fmu: Path) -> subprocess.CompletedProcess:
    # LIBC_FATAL_STDERR_: glibc writes its fatal messages to stderr, not to the terminal
    env = dict(os.environ, MALLOC_CHECK_="3", LIBC_FATAL_STDERR_="1")
    if DEBUG_MALLOC.exists():
        env["LD_PRELOAD"] = str(DEBUG_MALLOC)
    return subprocess.run([sys.executable, str(ROOT / "tests" / "helpers" / "exit_mix.py"), str(n), str(fmu)],
                          env=env, capture_output=True, text=True, timeout=7200)


def check(proc: subprocess.CompletedProcess, n: int) -> None:
    bad = [line for line in proc.stderr.splitlines() if any(e in line for e in HEAP_ERRORS)]
    assert not bad, bad
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert f"ran {n} x 2" in proc.stdout


def test_mixed_runs_exit_cleanly(lqr_fmu):
    check(run_mix(10, lqr_fmu), 10)


@pytest.mark.slow
def test_200_mixed_runs_exit_cleanly(lqr_fmu):
    check(run_mix(200, lqr_fmu), 200)


ONE_INSTANCE = """import sys
from pathlib import Path
from cosim.fmi import FMUComponent
c = FMUComponent("ctrl", Path(sys.argv[1]))
c.setup(0.0)
c.step(0.0, 0.01)
c.terminate()
"""


@pytest.mark.slow
def test_pythonfmu_library_unloads_without_touching_freed_memory(lqr_fmu, tmp_path):
    """The cause itself, every time: under valgrind (minutes), a process that ran one instance of
    the exported FMU and exited reads no freed block in pythonfmu's ``finalizePythonInterpreter``
    (before the fix: "Invalid read of size 4 ... inside a block of size 128 free'd")."""
    check_unload_under_valgrind(lqr_fmu, tmp_path)


def check_unload_under_valgrind(fmu: Path, tmp_path: Path) -> None:
    """One instance of the pythonfmu (or pythonfmu3) FMU through cosim.fmi, under valgrind: no
    read of freed memory in the library's ``finalizePythonInterpreter``, no invalid free."""
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        pytest.skip("valgrind is not installed")
    log = tmp_path / "valgrind.log"
    env = dict(os.environ, PYTHONMALLOC="malloc")
    proc = subprocess.run([valgrind, "-q", f"--log-file={log}", sys.executable, "-c", ONE_INSTANCE,
                           str(fmu)], env=env, capture_output=True, text=True, timeout=3600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    text = log.read_text()
    assert "finalizePythonInterpreter" not in text, text[-3000:]
    assert "Invalid free" not in text
