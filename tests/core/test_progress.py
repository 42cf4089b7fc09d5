"""Progress that tells the time (cosim.core.progress): the named setup steps, the run's bar with rate
and ETA, plain lines when stderr is not a terminal, a redrawn line on a terminal, --quiet."""
from __future__ import annotations

import io
import os
import re
import subprocess
import sys

import pytest

from cosim.core.progress import Bar, announcing, clock, phase
from tests.helpers import ROOT, run_cli

LQR = ROOT / "scenarios" / "pendulum_lqr.toml"
_LINE = re.compile(r"pendulum_lqr +([\d.]+)% t = ([\d.]+)/([\d.]+) s, ([\d.]+)x real time, "
                   r"elapsed (\d+:\d\d), ETA (\d+:\d\d)")


def test_rate_and_eta_of_a_bar():
    bar = Bar("run", 10.0, "s", stream=io.StringIO(), terminal=False)
    # 4 simulated seconds in 2 wall seconds: 2x real time; 6 s left at that rate: 3 s
    assert bar.text(4.0, 2.0) == "run  40.0% t = 4.00/10.00 s, 2x real time, elapsed 0:02, ETA 0:03"
    runs = Bar("sweep", 12, "runs", stream=io.StringIO(), terminal=False)
    # 3 of 12 runs in 90 s: 2 runs/min, 9 left: 270 s
    assert runs.text(3, 90.0) == "sweep  25.0% 3/12 runs, 2 runs/min, elapsed 1:30, ETA 4:30"
    assert clock(3725) == "1:02:05" and clock(float("nan")) == "?"


def test_plain_lines_at_every_tenth_and_redrawn_line_on_a_terminal():
    plain = io.StringIO()
    bar = Bar("run", 1.0, "s", stream=plain, terminal=False)
    for k in range(101):
        bar.update(k / 100)
    shown = [float(m.group(1)) for m in re.finditer(r"run +([\d.]+)%", plain.getvalue())]
    assert shown == [10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0, 100.0]
    tty = io.StringIO()
    bar = Bar("run", 1.0, "s", stream=tty, terminal=True)
    bar.update(0.0)
    bar.update(1.0)
    bar.close()
    assert tty.getvalue().count("\r") == 2 and tty.getvalue().endswith("\n") and "ETA" in tty.getvalue()


def test_phases_are_silent_unless_announcing():
    out = io.StringIO()
    with phase("nothing said"):
        pass
    with announcing(True, out), phase("building FMU x"), phase("compiling y"):
        pass
    assert out.getvalue() == "cosim: building FMU x ...\ncosim:   compiling y ...\n"


def test_a_run_off_a_terminal_prints_plain_lines_that_tell_the_time(tmp_path):
    r = run_cli("run", str(LQR), "--out", str(tmp_path / "o"), "--no-plots",
                "--set", "simulation.stop_time=2.0")
    assert r.returncode == 0, r.stderr
    assert "\r" not in r.stderr
    lines = r.stderr.splitlines()
    assert lines[0] == "cosim: building FMU pendulum (or finding it in the cache) ..."
    assert "cosim: creating component 'ctrl' (controller lqr) ..." in lines
    assert any(line.startswith("cosim: setting up 'plant', 'ctrl'") for line in lines)
    bars = [_LINE.search(line) for line in lines if "% t =" in line]
    assert len(bars) == 10 and all(bars)
    for m in bars:  # the fraction shown is the simulated time over the stop time
        assert float(m.group(1)) == pytest.approx(100 * float(m.group(2)) / 2.0, abs=0.05)
        assert m.group(3) == "2.00"
    assert bars[-1].group(6) == "0:00" and r.stdout.startswith("cosim: pendulum_lqr done in")


def test_quiet_says_nothing(tmp_path):
    r = run_cli("run", str(LQR), "--out", str(tmp_path / "o"), "--no-plots", "--quiet",
                "--set", "simulation.stop_time=0.5")
    assert r.returncode == 0 and r.stderr == "" and r.stdout == ""


def test_a_run_on_a_terminal_redraws_one_line(tmp_path):
    """stderr a pseudo-terminal: the bar is redrawn in place (carriage returns), one line."""
    import pty

    leader, follower = pty.openpty()
    p = subprocess.Popen([sys.executable, "-m", "cosim.commands.cli", "run", str(LQR), "--out",
                          str(tmp_path / "o"), "--no-plots", "--set", "simulation.stop_time=1.0"],
                         stdout=subprocess.PIPE, stderr=follower, cwd=tmp_path)
    os.close(follower)
    chunks = []
    while True:
        try:
            data = os.read(leader, 4096)
        except OSError:  # the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    assert p.wait(timeout=300) == 0
    os.close(leader)
    text = b"".join(chunks).decode()
    bar_text = text[text.index("\r["):]  # after the setup lines (the terminal ends lines in \r\n)
    assert "ETA" in bar_text and "100.0% t = 1.00/1.00 s" in bar_text
    assert bar_text.count("\n") == 1 and bar_text.count("\r[") > 1  # one line, redrawn
