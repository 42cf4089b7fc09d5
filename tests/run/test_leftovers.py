"""Nothing left behind (issue 28, part 3): the folders FMUs are unpacked into are removed on
every path -- a completed run, a failed step, a crash or a time-out of the isolated child, a
setup error, SIGTERM -- in and out of process isolation; the processes an FMU forks end with
the run.  Each run is a child process under a memory limit with its own TMPDIR (``hostile``)."""
from __future__ import annotations

import signal
import subprocess
import sys
import time
import zipfile

import pytest

from tests.helpers.faulty_fmus import EXIT, HANG, NAN, SEGFAULT, faulty_or_skip, write_scenario
from tests.helpers.hostile import _limit_memory, cosim, leftovers, one_line, private_env


@pytest.fixture(scope="module")
def faulty_fmu(tmp_path_factory):
    return faulty_or_skip(tmp_path_factory)


def run(tmp, sc, *extra):
    return cosim(tmp, "run", str(sc), "--out", str(tmp / "out"), "--quiet", "--no-plots", *extra)


@pytest.mark.parametrize("isolation", ["process", "none"])
def test_a_completed_run_leaves_no_unpacked_fmu(tmp_path, faulty_fmu, isolation):
    sc = write_scenario(tmp_path, faulty_fmu, 0, stop_time=0.3,
                        component=f'isolation = "{isolation}"')
    r = run(tmp_path, sc)
    assert r.returncode == 0, r.stderr
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("fault, words", [
    (NAN, "is nan"), (SEGFAULT, "segmentation fault"), (EXIT, "exited with status 3")])
def test_a_failed_step_leaves_no_unpacked_fmu(tmp_path, faulty_fmu, fault, words):
    sc = write_scenario(tmp_path, faulty_fmu, fault, stop_time=2.0)
    line = one_line(run(tmp_path, sc), 1, "component 'plant' failed at t = 1 s", words)
    assert str(tmp_path / "out") in line  # where the rows up to the failure are
    assert leftovers(tmp_path) == []


def test_a_child_killed_at_its_step_timeout_leaves_no_unpacked_fmu(tmp_path, faulty_fmu):
    sc = write_scenario(tmp_path, faulty_fmu, HANG, extra="step_timeout = 1.0", stop_time=2.0)
    one_line(run(tmp_path, sc), 1, "no answer within step_timeout = 1 s")
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("isolation", ["process", "none"])
def test_a_setup_error_leaves_no_unpacked_fmu(tmp_path, faulty_fmu, isolation):
    """A shared library that does not load: the run fails in setup (exit 1)."""
    broken = tmp_path / "src" / "broken.fmu"
    broken.parent.mkdir()
    with zipfile.ZipFile(faulty_fmu) as src, zipfile.ZipFile(broken, "w") as dst:
        for m in src.infolist():
            dst.writestr(m, b"not a library" if m.filename.endswith(".so") else src.read(m))
    sc = write_scenario(tmp_path, broken, 0, component=f'isolation = "{isolation}"')
    one_line(run(tmp_path, sc), 1, "component 'plant' failed", "instantiate")
    assert leftovers(tmp_path) == []


def _long_run(tmp, fmu, isolation: str) -> subprocess.Popen:
    """``cosim run`` of a very long run in a process of its own, once it has written rows."""
    sc = write_scenario(tmp, fmu, 0, stop_time=1e5, component=f'isolation = "{isolation}"')
    out = tmp / "out"
    proc = subprocess.Popen([sys.executable, "-m", "cosim.commands.cli", "run", str(sc), "--out", str(out),
                             "--quiet", "--no-plots", "--yes"], env=private_env(tmp),
                            stderr=subprocess.PIPE, text=True, preexec_fn=_limit_memory)
    t0 = time.monotonic()
    while time.monotonic() - t0 < 120 and not (
            (out / "results.csv").exists() and (out / "results.csv").read_text().count("\n") > 3):
        time.sleep(0.05)
    return proc


@pytest.mark.parametrize("isolation", ["process", "none"])
def test_sigterm_leaves_no_unpacked_fmu(tmp_path, faulty_fmu, isolation):
    proc = _long_run(tmp_path, faulty_fmu, isolation)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("isolation", ["process", "none"])
def test_the_next_run_removes_what_a_sigkilled_master_left(tmp_path, faulty_fmu, isolation):
    """SIGKILL of the master leaves its unpack folders (nothing can run); the next run removes
    them, and only them: a file, a folder of another name and a live process's folder stay, a
    folder whose process id now belongs to a process started at another time goes."""
    import os

    from cosim.core.scratch import root_name, start_time

    proc = _long_run(tmp_path, faulty_fmu, isolation)
    proc.kill()
    proc.communicate(timeout=60)
    left = leftovers(tmp_path)
    mine = root_name()
    assert left and all(n.startswith(f"{mine}/cosim-") and f"-{proc.pid}." in n for n in left), left
    scratch = tmp_path / "tmp" / mine
    me, start = os.getpid(), start_time(os.getpid())
    kept = ["notes.txt", "cosim-user-folder", f"cosim-plant-{me}.{start}-live0001"]
    (scratch / kept[0]).write_text("not cosim's")
    for name in kept[1:] + [f"cosim-plant-{me}.{start + 1}-reused01"]:
        (scratch / name).mkdir()
        (scratch / name / "modelDescription.xml").write_text("<x/>")
    time.sleep(1.0)  # the killed master's child (isolation) ends with it (PR_SET_PDEATHSIG)
    sc2 = write_scenario(tmp_path, faulty_fmu, 0, stop_time=0.3)
    r = run(tmp_path, sc2, "--force")
    assert r.returncode == 0, r.stderr
    assert leftovers(tmp_path) == sorted(f"{mine}/{n}" for n in kept)
