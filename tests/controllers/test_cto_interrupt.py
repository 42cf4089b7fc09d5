"""SIGINT during the CTO procedure's tracking phase (a real signal to a ``cosim run
scenarios/helicopter_cto.toml`` subprocess, one iteration): exit 130, one line "interrupted at
t = ... s", the plan and the plant rows up to the interrupt kept in results.csv, metrics.json
"interrupted": true."""
from __future__ import annotations

import csv
import json
import re
import signal
import subprocess
import sys
import threading
import time

import pytest

from tests.helpers import ROOT

CTO = ROOT / "scenarios" / "helicopter_cto.toml"
PLANNED = "iteration 1: plan "  # logged when the plan is made, just before tracking starts


def start(out):
    return subprocess.Popen(
        [sys.executable, "-m", "cosim.commands.cli", "run", str(CTO), "--out", str(out), "--no-plots",
         "--set", "procedure.settings.max_iterations=1"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def read_lines(stream, lines, seen, marker):
    for line in stream:
        lines.append(line.rstrip("\n"))
        if marker in line:
            seen.set()
    seen.set()  # the stream ended (the process is gone): let the waiter look


def test_sigint_during_cto_tracking_ends_with_130_and_keeps_the_rows(tmp_path):
    out = tmp_path / "cto"
    proc = start(out)
    lines, planned = [], threading.Event()
    reader = threading.Thread(target=read_lines, args=(proc.stderr, lines, planned, PLANNED))
    reader.start()
    try:
        assert planned.wait(timeout=900) and proc.poll() is None, "\n".join(lines)
        time.sleep(1.0)  # tracking (about 13 s of work) is stepping the plant FMU
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
        reader.join(timeout=60)
    err = "\n".join(lines)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    hits = [line for line in lines if "interrupted at t =" in line]
    assert len(hits) == 1 and hits[0] == lines[-1], err
    t_stop = float(re.search(r"interrupted at t = (\S+) s", hits[0]).group(1))
    assert 1.0 < t_stop < 13.0  # inside the tracked flight, past the 1 s controls freeze
    m = json.loads((out / "metrics.json").read_text())
    assert m["interrupted"] is True and m["completed"] is False
    assert m["error"].endswith(f"interrupted at t = {t_stop:.6g} s")
    with open(out / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    plan = [float(r["time"]) for r in rows if r["source"] == "plan"]
    plant = [float(r["time"]) for r in rows if r["source"] == "plant"]
    assert plan[0] == 0.0 and plan[-1] == pytest.approx(13.0)  # the whole plan: freeze + horizon
    step = 0.05  # [simulation] step of the scenario
    assert plant == pytest.approx([step * k for k in range(len(plant))])
    assert plant[-1] + step == pytest.approx(t_stop, abs=1e-6)
