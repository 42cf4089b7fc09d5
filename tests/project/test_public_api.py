"""What ``import cosim`` exposes is typed and documented (mypy checks the annotations: the
modules are in pyproject's [tool.mypy] files), and ``cosim.report`` stays the function after its
module ``cosim.report`` is imported."""
from __future__ import annotations

import dataclasses
import inspect
import subprocess
import sys
import tomllib

import cosim
from tests.helpers import ROOT

PUBLIC = ("run", "sweep", "load", "report", "regress")


def test_public_functions_have_annotations_and_docstrings():
    for name in PUBLIC:
        fn = getattr(cosim, name)
        sig = inspect.signature(fn)
        assert fn.__doc__ and len(fn.__doc__.split()) >= 8, name
        assert sig.return_annotation is not inspect.Signature.empty, name
        for p in sig.parameters.values():
            assert p.annotation is not inspect.Parameter.empty, f"{name}({p.name})"


def test_returned_types_are_documented():
    from cosim.regress.suite_runner import SuiteResult
    from cosim.run.scenario_runner import RunResult
    from cosim.sweep.parameter_sweep import SweepSummary

    for cls in (RunResult, SweepSummary, SuiteResult):
        assert dataclasses.is_dataclass(cls) and cls.__doc__
        for name, member in vars(cls).items():
            if name.startswith("_") or not (callable(member) or isinstance(member, property)):
                continue
            assert inspect.getdoc(member), f"{cls.__name__}.{name}"


def test_the_public_modules_are_type_checked():
    files = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["mypy"]["files"]
    for module in ("cosim/__init__.py", "cosim/run/scenario_runner.py", "cosim/sweep/parameter_sweep.py", "cosim/report/results_loader.py",
                   "cosim/regress/suite_runner.py", "cosim/report/html_report.py", "cosim/core/progress.py"):
        assert module in files


def test_report_stays_the_function_after_its_module_is_imported(tmp_path):
    code = ("import cosim, cosim.report\nfrom cosim.core.errors import InputError\n"
            "for _ in (1, 2):\n    try:\n        cosim.report('nowhere')\n"
            "    except InputError as e:\n        print(str(e))\n")
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines() == ["nowhere: not a run's or a sweep's results directory "
                                     "(no metrics.json or sweep.json)"] * 2
