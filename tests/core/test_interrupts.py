"""Interrupts and results directories: SIGINT/SIGTERM end a run at a step boundary every time
(exit 130/143, one line, complete rows, metrics.json with "interrupted": true); a second Ctrl-C
exits at once keeping the rows; a SIGKILL leaves only whole rows; a directory is held by one run,
an earlier run is replaced only with --force, a directory of other files is refused."""
from __future__ import annotations

import contextlib
import csv
import json
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import time

import pytest

from tests.helpers import ROOT, run_cli
from tests.helpers.faulty_fmus import HANG, faulty, write_scenario

PENDULUM = ROOT / "scenarios" / "pendulum_lqr.toml"
COLUMNS = 8  # time + 6 states + force


def start(out, *args, scenario=PENDULUM, stop_time=1000.0):
    return subprocess.Popen(
        [sys.executable, "-m", "cosim.commands.cli", "run", str(scenario), "--out", str(out), "--no-plots",
         "--quiet", "--set", f"simulation.stop_time={stop_time}", *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def wait_for_rows(out, proc, n=2, timeout=120.0):
    """Wait until results.csv holds at least n rows (the run is stepping)."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        assert proc.poll() is None, proc.communicate()
        try:
            if (out / "results.csv").read_text().count("\n") > n:
                return
        except FileNotFoundError:
            pass
        time.sleep(0.05)
    raise AssertionError("the run did not start stepping")


def wait_until_hung(proc, quiet=1.0, timeout=120.0):
    """Wait until the run's processes (cosim and its children) have used no CPU time for
    ``quiet`` seconds: the FMU sleeps in its hanging step (a fixed sleep is not enough on a loaded
    machine, where a child process may take seconds to start)."""
    import psutil

    root = psutil.Process(proc.pid)

    def cpu():
        total = 0.0
        for p in [root, *root.children(recursive=True)]:
            with contextlib.suppress(psutil.NoSuchProcess):
                t = p.cpu_times()
                total += t.user + t.system
        return total

    t0 = time.monotonic()
    last, since = cpu(), time.monotonic()
    while time.monotonic() - t0 < timeout:
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.1)
        now = cpu()
        if now != last:
            last, since = now, time.monotonic()
        elif time.monotonic() - since >= quiet:
            return
    raise AssertionError("the run did not reach its hanging step")


def whole_rows(out, columns=COLUMNS):
    with open(out / "results.csv", newline="") as fh:
        text = fh.read()
    assert text.endswith("\n")
    r = list(csv.reader(text.splitlines()))
    assert all(len(row) == columns for row in r), "a torn row"
    return [[float(x) for x in row] for row in r[1:]]


@pytest.fixture(scope="module")
def c_scenario(tmp_path_factory):
    """The C FMU without a fault, in process (its steps take microseconds)."""
    d = tmp_path_factory.mktemp("c")
    shutil.copy(faulty(d / "fmu"), d / "faulty.fmu")
    p = d / "c.toml"
    p.write_text('[simulation]\nstop_time = 1.0\nstep = 0.01\n[components.plant]\nfmu = "faulty.fmu"\n'
                 'isolation = "none"\n')
    return p


@pytest.mark.parametrize("kind, sig, code, times", [
    ("c", signal.SIGINT, 130, 5),          # five in a row
    pytest.param("c", signal.SIGINT, 130, 30, marks=pytest.mark.slow),  # thirty (-m slow)
    ("pendulum", signal.SIGINT, 130, 3),   # a pythonfmu plant: Python code inside FMU calls
    ("pendulum", signal.SIGTERM, 143, 2),
])
def test_interrupts_end_the_run_at_a_step_boundary_every_time(tmp_path, c_scenario, kind, sig, code, times):
    rng = random.Random(1)
    scenario, columns = (c_scenario, 2) if kind == "c" else (PENDULUM, COLUMNS)
    for i in range(times):
        out = tmp_path / f"o{i}"
        proc = start(out, scenario=scenario, stop_time=1e5)
        wait_for_rows(out, proc)
        time.sleep(rng.uniform(0.0, 0.3))
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == code, err
        lines = err.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in err, err
        t_stop = float(re.search(r"interrupted at t = (\S+) s", lines[0]).group(1))
        m = json.loads((out / "metrics.json").read_text())
        assert m["interrupted"] is True and m["completed"] is False
        rows = whole_rows(out, columns)
        # every row up to the step boundary where the run stopped, no more, none missing
        assert [r[0] for r in rows] == pytest.approx([0.01 * k for k in range(len(rows))])
        assert rows[-1][0] + 0.01 == pytest.approx(t_stop, abs=1e-6)
        assert m["end_time"] == pytest.approx(t_stop, abs=1e-6) and m["steps"] == len(rows)


@pytest.mark.parametrize("isolation", ["none", "process"])
def test_second_interrupt_exits_at_once_and_keeps_the_rows(tmp_path, isolation):
    p = write_scenario(tmp_path, faulty(tmp_path / "fmu"), HANG, component=f'isolation = "{isolation}"')
    out = tmp_path / "o"
    proc = start(out, scenario=p, stop_time=3.0)
    wait_for_rows(out, proc, n=-1)  # the table is open: the run is in its loop
    wait_until_hung(proc)  # and hangs in the step from t = 1 s
    proc.send_signal(signal.SIGINT)
    time.sleep(0.5)
    assert proc.poll() is None  # the first only asks to stop at the next step boundary
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=10)
    assert proc.returncode == 130, err
    rows = whole_rows(out, columns=2)
    assert [r[0] for r in rows] == pytest.approx([0.1 * k for k in range(10)])


def test_sigkill_leaves_whole_rows(tmp_path):
    for i in range(3):
        out = tmp_path / f"o{i}"
        proc = start(out)
        wait_for_rows(out, proc, n=50 * (i + 1))
        time.sleep(0.1 * i)
        proc.kill()
        proc.wait()
        rows = whole_rows(out)
        assert len(rows) >= 50 * (i + 1)
        assert [r[0] for r in rows] == pytest.approx([0.01 * k for k in range(len(rows))])


def test_a_directory_is_held_by_one_run(tmp_path):
    out = tmp_path / "o"
    first = start(out)
    try:
        wait_for_rows(out, first)
        r = run_cli("run", str(PENDULUM), "--out", str(out), "--no-plots")
        assert r.returncode == 2 and "Traceback" not in r.stderr
        assert f"is in use by another run (pid {first.pid} on" in r.stderr
    finally:
        first.send_signal(signal.SIGINT)
        first.communicate(timeout=60)
    assert first.returncode == 130
    whole_rows(out)


def test_an_earlier_run_is_replaced_only_with_force(tmp_path):
    out = tmp_path / "o"
    args = ("run", str(PENDULUM), "--out", str(out), "--set", "simulation.stop_time=0.2")
    assert run_cli(*args).returncode == 0
    assert any((out / "plots").iterdir())
    r = run_cli(*args, "--no-plots")
    assert r.returncode == 2 and "holds an earlier run; use --force" in r.stderr
    r = run_cli(*args, "--no-plots", "--force", "--set", "simulation.stop_time=0.1")
    assert r.returncode == 0, r.stderr
    assert not (out / "plots").exists()  # no stale plots beside the new results
    assert len(whole_rows(out)) == 11


def test_a_directory_with_other_files_is_refused(tmp_path):
    own = tmp_path / "scenario.toml"
    own.write_text(PENDULUM.read_text())
    for extra in ((), ("--force",)):
        r = run_cli("run", str(own), "--out", str(tmp_path), *extra)
        assert r.returncode == 2 and "holds other files (scenario.toml)" in r.stderr
        assert own.read_text() == PENDULUM.read_text()
        assert sorted(os.listdir(tmp_path)) == ["scenario.toml"]


SECOND_AFTER_RUN = """
# raise_signal, not os.kill(getpid()): os.kill may deliver the signal to another thread (numpy's
# BLAS threads), whose handler can run after the next line under load (seen: "no exit" printed)
import signal, sys
# as a Python started from a shell: a child inherits an ignored SIGINT from its parent (seen once
# on CI, "no exit" printed: the test process had SIGINT ignored then; which test did it, not found)
signal.signal(signal.SIGINT, signal.default_int_handler)
from cosim.core.interrupts import catch_interrupts, ending_after_interrupt
with ending_after_interrupt():
    if sys.argv[1] == "interrupted":
        with catch_interrupts() as state:
            signal.raise_signal(signal.SIGINT)  # a run's first interrupt: only remembered
        print("run ended by", state.signum, flush=True)
try:
    signal.raise_signal(signal.SIGINT)  # after the run: results being written, or shutdown
    print("no exit", flush=True)
except KeyboardInterrupt:
    print("KeyboardInterrupt", flush=True)
"""


@pytest.mark.parametrize("first", ["interrupted", "not"])
def test_a_signal_after_an_interrupted_run_exits_130_at_once(first):
    """Once a run was interrupted, a further Ctrl-C while its results are written or the process
    shuts down ends the process with 130 (not a traceback, not death by SIGINT, -2); without an
    earlier interrupt, Ctrl-C is still Python's KeyboardInterrupt."""
    r = subprocess.run([sys.executable, "-c", SECOND_AFTER_RUN, first], capture_output=True,
                       text=True, timeout=60, cwd=ROOT)
    if first == "interrupted":
        assert r.returncode == 130, (r.returncode, r.stdout, r.stderr)
        assert r.stdout.splitlines() == [f"run ended by {int(signal.SIGINT)}"]
    else:
        assert r.returncode == 0, r.stderr
        assert r.stdout.splitlines() == ["KeyboardInterrupt"]
