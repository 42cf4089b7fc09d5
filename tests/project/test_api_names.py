"""``cosim.sweep`` and ``cosim.regress`` stay the API functions after their sub-modules of the same
name are imported (the import system would bind the modules to those names: a second call would
fail with "'module' object is not callable").  Each check runs in a fresh interpreter."""
from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from tests.helpers import TINY_SWEEP

SCRIPT = textwrap.dedent("""
    import sys
    import cosim
    import cosim.regress, cosim.sweep            # the sub-modules, imported by name
    from cosim.core.errors import InputError
    for attempt in (1, 2):
        for name in ("sweep", "regress"):
            try:
                getattr(cosim, name)("no_such_file.toml")
            except InputError as e:
                print(name, attempt, "InputError", str(e).split(":")[0])
    print(sys.modules["cosim.sweep.parameter_sweep"].run_sweep.__name__, sys.modules["cosim.regress"].run_suite.__name__)
""")

SWEEP_TWICE = textwrap.dedent("""
    import cosim
    TOML = %r
    if __name__ == "__main__":
        open("tiny.toml", "w").write(TOML)
        first = cosim.sweep("tiny.toml", out="one", workers=1)
        second = cosim.sweep("tiny.toml", out="two", workers=1)
        print(first.n_runs, first.n_failed, second.n_runs, second.n_failed)
""") % TINY_SWEEP


def _python(code: str, cwd) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True,
                          timeout=600, check=False)


def test_the_functions_survive_their_submodules(tmp_path):
    r = _python(SCRIPT, tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    lines = r.stdout.splitlines()
    assert lines[:4] == ["sweep 1 InputError scenario file not found",
                         "regress 1 InputError suite file not found",
                         "sweep 2 InputError scenario file not found",
                         "regress 2 InputError suite file not found"]
    assert lines[4] == "run_sweep run_suite"


@pytest.mark.slow
def test_two_sweeps_in_one_script(tmp_path):
    script = tmp_path / "two.py"
    script.write_text(SWEEP_TWICE)
    r = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True,
                       text=True, timeout=600, check=False)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.split() == ["2", "0", "2", "0"]
