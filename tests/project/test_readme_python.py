"""``cosim.sweep`` called at the top level of a script (no ``if __name__ == "__main__":``) stops with one line saying what
to add instead of Dask's "Nanny failed to start".  (The documentation's "From Python" block
runs in tests/project/test_docs_examples.py.)"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from tests.helpers import TINY_SWEEP as SWEEP


def _run(script: Path, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.run([sys.executable, str(script)], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=900)


def test_a_top_level_sweep_in_a_script_says_what_to_add(tmp_path):
    (tmp_path / "tiny.toml").write_text(SWEEP)
    script = tmp_path / "plain.py"
    script.write_text("import cosim\nprint('before')\ncosim.sweep('tiny.toml', workers=1)\n")
    r = _run(script, tmp_path)
    assert r.returncode != 0
    last = r.stderr.strip().splitlines()[-1]
    assert "plain.py line 3: put the call under `if __name__ == \"__main__\":`" in last
    assert "Nanny" not in r.stderr and r.stdout.count("before") == 1   # no worker ever started


def test_the_same_sweep_under_the_guard_runs(tmp_path):
    (tmp_path / "tiny.toml").write_text(SWEEP)
    script = tmp_path / "guarded.py"
    script.write_text("import cosim\n\nif __name__ == '__main__':\n"
                      "    s = cosim.sweep('tiny.toml', workers=1)\n    print(s.n_runs, s.n_failed)\n")
    r = _run(script, tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip().splitlines()[-1] == "2 0"
