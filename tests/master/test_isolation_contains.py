"""Isolation that contains (issue 28, part 4 of its list): every call into an isolated FMU has a
time-out (``setup_timeout`` for instantiation and initialisation, as ``step_timeout`` for a step),
a SIGTERM ends a run stuck in an FMU's fmi2Instantiate at once, what an FMU forks ends with the
run (the child runs in its own process group, killed as a group), and ``memory_limit_mib`` bounds
a child's address space and is named when reached."""
from __future__ import annotations

import signal
import subprocess
import sys
import time

import psutil
import pytest

from tests.helpers.faulty_fmus import faulty_or_skip, write_scenario
from tests.helpers.hostile import _limit_memory, cosim, leftovers, one_line, private_env


def _build(tmp_path_factory, mode):
    return faulty_or_skip(tmp_path_factory, mode)


@pytest.fixture(scope="module")
def stuck_fmu(tmp_path_factory):
    return _build(tmp_path_factory, 1)


@pytest.fixture(scope="module")
def forking_fmu(tmp_path_factory):
    return _build(tmp_path_factory, 2)


HOG_SLAVE = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class Hog(Fmi2Slave):
    """x' = 1; every step keeps 100 MB more."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.x = 0.0
        self.kept = []
        self.register_variable(Real("x", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.kept.append(bytearray(100 << 20))
        self.x += step_size
        return True
'''


@pytest.fixture(scope="module")
def hog_fmu(tmp_path_factory):
    """A pythonfmu FMU that keeps 100 MB more at every step."""
    from cosim.fmi.builder import build_fmu

    script = tmp_path_factory.mktemp("hog") / "hog_slave.py"
    script.write_text(HOG_SLAVE)
    return build_fmu(script, packages=())


def ours(tmp_path) -> list[psutil.Process]:
    """Processes (anywhere) whose TMPDIR lies under ``tmp_path``: the run's and what they forked."""
    found = []
    for p in psutil.process_iter():
        try:
            if p.environ().get("TMPDIR", "").startswith(str(tmp_path)):
                found.append(p)
        except (psutil.NoSuchProcess, psutil.AccessDenied, psutil.ZombieProcess):
            pass
    return found


def test_an_fmu_stuck_in_instantiate_meets_its_setup_timeout(tmp_path, stuck_fmu):
    """It used to hang for ever: setup and the initial outputs had no time-out."""
    sc = write_scenario(tmp_path, stuck_fmu, 0, extra="step_timeout = 2.0\nsetup_timeout = 2.0")
    r = cosim(tmp_path, "run", str(sc), "--out", str(tmp_path / "out"), "--quiet", "--no-plots",
              timeout=120)
    one_line(r, 1, "component 'plant' failed", "no answer within setup_timeout = 2 s",
             "its process was killed")
    assert leftovers(tmp_path) == [] and ours(tmp_path) == []


def test_sigterm_ends_a_run_stuck_in_instantiate(tmp_path, stuck_fmu):
    """The first SIGTERM used to be ignored while the child hung in fmi2Instantiate."""
    sc = write_scenario(tmp_path, stuck_fmu, 0)  # the default setup_timeout: 600 s
    proc = subprocess.Popen([sys.executable, "-m", "cosim.commands.cli", "run", str(sc), "--out",
                             str(tmp_path / "out"), "--quiet", "--no-plots"],
                            env=private_env(tmp_path), stderr=subprocess.PIPE, text=True,
                            preexec_fn=_limit_memory)
    t0 = time.monotonic()
    while not any("cosim.master.isolation" in " ".join(p.cmdline()) for p in ours(tmp_path)
                  if p.is_running()):
        assert time.monotonic() - t0 < 120 and proc.poll() is None, "no child started"
        time.sleep(0.1)
    time.sleep(1.0)  # the child is now in (or about to enter) fmi2Instantiate
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)  # one SIGTERM is enough
    assert proc.returncode == 143, err
    assert len(err.strip().splitlines()) == 1 and "interrupted" in err
    assert leftovers(tmp_path) == [] and ours(tmp_path) == []


def test_what_an_fmu_forks_ends_with_the_run(tmp_path, forking_fmu):
    """Its fork used to outlive the run (4 orphans after four runs)."""
    sc = write_scenario(tmp_path, forking_fmu, 0, stop_time=0.3)
    r = cosim(tmp_path, "run", str(sc), "--out", str(tmp_path / "out"), "--quiet", "--no-plots")
    assert r.returncode == 0, r.stderr
    time.sleep(0.5)
    assert ours(tmp_path) == []
    assert leftovers(tmp_path) == []


def test_a_setup_timeout_no_wait_can_hold_is_bad_input(tmp_path, stuck_fmu):
    sc = write_scenario(tmp_path, stuck_fmu, 0, component="setup_timeout = 1e20")
    r = cosim(tmp_path, "run", str(sc), "--out", str(tmp_path / "out"), "--quiet")
    one_line(r, 2, "components.plant.setup_timeout", "up to 1e+06")


def test_an_fmu_past_its_memory_limit_is_named_with_the_limit(tmp_path, hog_fmu):
    """100 MB more per step in a child limited to 1 GiB: the run ends with exit 1 naming the
    limit (it used to end in "unknown error", and only under an external ulimit), the rows up to
    then kept whole."""
    sc = tmp_path / "s.toml"
    sc.write_text(f'[simulation]\nstop_time = 3.0\nstep = 0.1\nmemory_limit_mib = 1024\n'
                  f'[components.hog]\nfmu = "{hog_fmu}"\nisolation = "process"\n')
    r = cosim(tmp_path, "run", str(sc), "--out", str(tmp_path / "out"), "--quiet", "--no-plots")
    one_line(r, 1, "component 'hog' failed", "(memory_limit_mib = 1024 reached)")
    rows = (tmp_path / "out" / "results.csv").read_text().splitlines()[1:]
    assert 1 <= len(rows) <= 10  # at most 1 GiB / 100 MB steps, each row whole
    assert [float(r.split(",")[0]) for r in rows] == pytest.approx([0.1 * i for i in range(len(rows))])
    assert leftovers(tmp_path) == [] and ours(tmp_path) == []


def test_a_memory_limit_needs_process_isolation(tmp_path, hog_fmu):
    sc = tmp_path / "s.toml"
    sc.write_text(f'[simulation]\nstop_time = 0.3\nstep = 0.1\n[components.hog]\n'
                  f'fmu = "{hog_fmu}"\nisolation = "none"\nmemory_limit_mib = 512\n')
    r = cosim(tmp_path, "run", str(sc), "--out", str(tmp_path / "out"), "--quiet")
    one_line(r, 2, "components.hog.memory_limit_mib needs isolation")
