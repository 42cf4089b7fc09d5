"""Disks fill up (issue 28, part 5 of its list): a run whose results directory is on a full
filesystem -- a 1 MiB tmpfs mounted for the test (root only; skipped otherwise) -- ends with exit
code 1 and one line naming the file and the reason; results.csv keeps every complete row up to
the failure and never a torn one; metrics.json says ``"completed": false`` and why; the plots are
skipped with a note; nothing is left in the temporary folder."""
from __future__ import annotations

import csv
import json
import math
import os
import subprocess
import uuid
from pathlib import Path

import pytest

from tests.helpers.hostile import SINE, cosim, leftovers, one_line

SCENARIO = ('[simulation]\nstop_time = 2000.0\nstep = 0.01\n' + SINE
            + '[output]\nvariables = ["src.value"]\n')


@pytest.fixture
def small_disk(tmp_path):
    """A 1 MiB tmpfs at tmp_path/disk, unmounted at teardown."""
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    mnt = tmp_path / f"disk-{uuid.uuid4().hex[:6]}"
    mnt.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(mnt)],
                       capture_output=True, text=True)
    if r.returncode:
        pytest.skip(f"cannot mount a tmpfs: {r.stderr.strip()}")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], check=False)


def whole_rows(path: Path) -> list[list[float]]:
    """The rows of results.csv; every line ends in CRLF and has both fields."""
    data = path.read_bytes()
    assert data.endswith(b"\r\n"), data[-80:]
    rows = list(csv.reader(data.decode().splitlines()))
    assert rows[0] == ["time", "src.value"]
    assert all(len(r) == 2 for r in rows[1:])
    return [[float(x) for x in r] for r in rows[1:]]


def test_a_full_disk_keeps_whole_rows_and_says_why(tmp_path, small_disk):
    sc = tmp_path / "s.toml"
    sc.write_text(SCENARIO)
    out = small_disk / "out"
    r = cosim(tmp_path, "run", str(sc), "--out", str(out), "--quiet", "--yes")
    line = one_line(r, 1, "results.csv", "No space left on device", "plots skipped")
    rows = whole_rows(out / "results.csv")
    assert len(rows) > 1000  # the disk took about 1 MiB of rows before it filled
    assert all(abs(t - 0.01 * i) < 1e-9 for i, (t, _) in enumerate(rows))  # no gap, none torn
    for t, v in rows[::97]:  # the rows are the sine's values (amplitude 1, 1 Hz)
        assert abs(v - math.sin(2 * math.pi * t)) < 1e-9
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["completed"] is False
    assert "No space left on device" in metrics["error"]
    assert metrics.get("plots_skipped")
    assert not (out / "plots").exists()
    assert f"at t = {metrics['end_time']:.6g} s" in line
    assert not (out / ".cosim.lock").exists()
    assert leftovers(tmp_path) == []


def test_a_disk_full_before_the_run_is_exit_1_one_line(tmp_path, small_disk):
    fd = os.open(small_disk / "filler", os.O_WRONLY | os.O_CREAT)
    try:  # fill the disk to the last block
        while os.write(fd, b"\0" * 4096):
            pass
    except OSError:
        pass
    finally:
        os.close(fd)
    sc = tmp_path / "s.toml"
    sc.write_text(SCENARIO)
    r = cosim(tmp_path, "run", str(sc), "--out", str(small_disk / "out"), "--quiet", "--yes")
    one_line(r, 1, "No space left on device")
    assert leftovers(tmp_path) == []
