"""README's "From Python" block runs as written from a plain script, and ``cosim.sweep`` called
at the top level of a script (no ``if __name__ == "__main__":``) stops with one line saying what
to add instead of Dask's "Nanny failed to start"."""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from conftest import ROOT

SWEEP = textwrap.dedent("""
    name = "tiny"
    [simulation]
    stop_time = 0.2
    step = 0.1
    [components.src]
    source = "sine"
    [sweep]
    "components.src.parameters.amplitude" = [1.0, 2.0]
""")


def readme_block() -> str:
    text = (ROOT / "README.md").read_text()
    start = text.index("### From Python\n\n```python\n") + len("### From Python\n\n```python\n")
    return text[start:text.index("```", start)]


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


@pytest.mark.slow
def test_readme_python_block_runs_as_written(tmp_path):
    (tmp_path / "scenarios").symlink_to(ROOT / "scenarios")
    script = tmp_path / "example.py"
    script.write_text(readme_block())
    r = _run(script, tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    lines = r.stdout.strip().splitlines()
    ok, cost, path = lines[0].split()
    assert ok == "True" and float(cost) > 0 and path.endswith("results.csv")
    assert "0" == lines[-1]                                   # the regression case passed
    assert any(line.split() == ["3", "0"] for line in lines)  # 3 sweep runs, none failed
