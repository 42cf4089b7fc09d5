"""cosim: FMI co-simulation toolchain for the neural adaptive control of multibody systems.

The design card's folders are sub-packages of this one: ``models/`` is ``cosim.models``,
``controllers/`` is ``cosim.controllers``, ``fmus/`` is ``cosim.fmus`` -- installed through
pyproject's ``package-dir``, in a source checkout through the relative symlinks
``cosim/models -> ../models`` (and the two others), which editors, mypy and import-linter follow.
"""
from __future__ import annotations

from os import PathLike
from types import ModuleType as _ModuleType
from typing import TYPE_CHECKING, Any, Mapping

if TYPE_CHECKING:  # the public types, imported only by type checkers (import cosim stays cheap)
    from pathlib import Path

    from cosim.regress.suite_runner import SuiteResult
    from cosim.run.scenario_runner import RunResult
    from cosim.sweep.parameter_sweep import SweepSummary

# ------------------------------------------------------------------------- public Python API
# Thin functions over the toolchain's applications, imported when called so `import cosim` stays
# cheap (no numpy, fmpy or Dask until a run starts).

def _path(p: str | PathLike[str]) -> Path:
    from pathlib import Path

    return Path(p)


def _maybe_path(p: str | PathLike[str] | None) -> Path | None:
    return None if p is None else _path(p)


def run(scenario: str | PathLike[str] | Mapping[str, Any], out: str | PathLike[str] | None = None,  # noqa: A002
        set: Mapping[str, Any] | None = None, *, plots: bool | None = None,
        base_dir: str | PathLike[str] | None = None, force: bool | None = False) -> RunResult:
    """Run one scenario; returns a ``cosim.run.scenario_runner.RunResult`` (``metrics``, ``error``, ``paths``,
    ``series``, ``exit_code``).

    scenario: a TOML file path or a scenario dict (its relative paths are taken relative to
    ``base_dir``, default the current directory); out: results directory (default
    ``results/<name>``); set: overrides, ``{"simulation.stop_time": 2.0}`` like ``--set``;
    force: False (default) refuses a directory holding an earlier run or other files (an
    ``InputError``, a ``ValueError``, that says ``force=True``), True replaces an earlier run,
    deleting only the files its manifest lists (as ``cosim run --force``), None takes ``out`` as
    it is.
    A bad scenario raises ``cosim.core.errors.InputError``; a failed simulation is a result with
    ``error`` set.
    """
    from cosim.run.scenario_runner import run_scenario  # lazy: `import cosim` stays light

    source = dict(scenario) if isinstance(scenario, Mapping) else _path(scenario)
    return run_scenario(source, _maybe_path(out), dict(set or {}), plots=plots,
                        base_dir=_maybe_path(base_dir), force=force, force_option="force=True")


def sweep(scenario: str | PathLike[str], out: str | PathLike[str] | None = None,  # noqa: A002
          set: Mapping[str, Any] | None = None, *, scheduler: str | None = None,
          workers: int | None = None, tls: Mapping[str, str] | None = None) -> SweepSummary:
    """Run every combination of a scenario file's ``[sweep]`` on Dask (``cosim.sweep.parameter_sweep.run_sweep``;
    the ``[cluster]`` extra) and return its ``SweepSummary`` (``rows``, ``to_pandas()``).

    out: the sweep directory (default ``results/<name>_sweep``); set: overrides as for ``run``;
    scheduler: the address of a running dask.distributed scheduler (default: a local cluster of
    ``workers`` processes, default one per core).  From a script, call it under
    ``if __name__ == "__main__":`` (the local workers import the script again).  tls:
    ``{"ca_file", "cert", "key"}``, the PEM files of a ``tls://`` scheduler.
    """
    import json

    from cosim.sweep.parameter_sweep import run_sweep  # lazy: `import cosim` stays light

    overrides = [f"{k}={json.dumps(v)}" for k, v in dict(set or {}).items()]
    return run_sweep(_path(scenario), _maybe_path(out), overrides, scheduler=scheduler,
                     workers=workers, tls=dict(tls) if tls else None)


def load(directory: str | PathLike[str]) -> RunResult | SweepSummary:
    """A results directory read back: a run's as a ``RunResult``, a sweep's as a
    ``SweepSummary`` (``cosim.report.results_loader.load``); ``cosim.load(d).to_pandas()``."""
    from cosim.report.results_loader import load as _load  # lazy: `import cosim` stays light

    return _load(_path(directory))


def report(directory: str | PathLike[str], out: str | PathLike[str] | None = None) -> Path:
    """Write the self-contained HTML page of a run's or a sweep's results directory
    (``cosim.report.html_report.write_report``: metrics, scenario, interactive plots; nothing fetched from a
    network); returns its path, ``directory/report.html`` unless ``out`` is given."""
    from cosim.report.html_report import write_report  # lazy: `import cosim` stays light

    return write_report(_path(directory), _maybe_path(out))


def regress(suite: str | PathLike[str], out: str | PathLike[str] | None = None,
            **options: Any) -> SuiteResult:
    """Run a regression suite (``cosim.regress.run_suite``; options: update, junit, only, jobs,
    plots); returns its ``SuiteResult``."""
    from cosim.regress import run_suite  # lazy: `import cosim` stays light

    return run_suite(_path(suite), _maybe_path(out), **options)


class _Package(_ModuleType):
    """The ``cosim`` package's module type: importing the sub-packages ``cosim.run``,
    ``cosim.sweep``, ``cosim.regress`` and ``cosim.report`` leaves the functions of those names
    in place.

    The import system binds a sub-module to the package attribute of its name, which would turn
    ``cosim.sweep`` into a module after its first call (a second call: "'module' object is not
    callable").  The sub-modules stay in ``sys.modules`` (``from cosim.sweep.parameter_sweep import ...``).
    """

    def __setattr__(self, name, value):
        if name in ("run", "sweep", "regress", "report") and isinstance(value, _ModuleType):
            return
        super().__setattr__(name, value)


__import__("sys").modules[__name__].__class__ = _Package
