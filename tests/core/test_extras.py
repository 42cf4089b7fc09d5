"""A missing optional engine is one line naming its extra (``cosim.core.extras``), from the command
line (exit 2) and from Python (InputError); the core's dependency list holds no engine."""
from __future__ import annotations

import subprocess
import sys
import tomllib

from cosim.core.extras import EXTRAS, missing_extra
from tests.helpers import ROOT, TINY_SWEEP

BLOCK = """
import sys
class _Block:                       # the engines are not installed in this process
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in %r:
            raise ModuleNotFoundError(f"No module named '{name}'", name=name)
sys.meta_path.insert(0, _Block())
from cosim.commands.cli import main
sys.exit(main(sys.argv[1:]))
"""


def _cli(blocked, *args, cwd):
    return subprocess.run([sys.executable, "-c", BLOCK % (tuple(blocked),), *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def test_the_core_dependencies_hold_no_engine_and_test_pulls_all():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    core = " ".join(project["dependencies"])
    for module in ("mujoco", "exudyn", "dask", "distributed", "pyconturb"):
        assert module not in core, module
    extras = project["optional-dependencies"]
    assert "cosim-adaptive[all]" in extras["test"]
    assert set(EXTRAS.values()) <= set(extras)


def test_missing_engine_in_a_run_is_one_line_naming_the_extra(tmp_path):
    r = _cli(["mujoco"], "run", str(ROOT / "scenarios" / "pendulum_mujoco_neural.toml"),
             "--out", str(tmp_path / "o"), "--quiet", cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert "comes with the [mujoco] extra: pip install \"cosim-adaptive[mujoco]\"" in r.stderr


def test_missing_cluster_in_a_sweep_names_cluster(tmp_path):
    (tmp_path / "s.toml").write_text(TINY_SWEEP)
    r = _cli(["dask", "distributed"], "sweep", "s.toml", "--workers", "1", cwd=tmp_path)
    assert r.returncode == 2 and "[cluster] extra" in r.stderr and r.stderr.count("\n") == 1


def test_the_core_scenario_runs_without_any_engine(tmp_path):
    r = _cli(list(EXTRAS), "run", str(ROOT / "scenarios" / "pendulum_lqr.toml"), "--out",
             str(tmp_path / "o"), "--quiet", "--no-plots", cwd=tmp_path)
    assert r.returncode == 0, r.stderr


def test_other_modules_are_not_mistaken_for_an_engine():
    assert missing_extra(ModuleNotFoundError("x", name="numpy")) is None
    assert "[turbulence]" in missing_extra(ModuleNotFoundError("x", name="pyconturb._utils"))
