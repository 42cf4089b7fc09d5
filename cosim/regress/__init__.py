"""Scripted regression: run a suite of scenarios and compare them with stored references.

Promise: ``run_suite(suite, out_dir)`` runs every case of a suite file (a ``cosim run`` each, in
its own directory ``out_dir/<case>``, in a process pool when there are several cores), compares
the listed signals on the reference's time grid and the listed scalars of ``metrics.json``
(rules in ``cosim.regress.compare``), prints one line per case, and writes ``out_dir/report.md`` (a table,
and for every failing signal a PNG of reference vs new with the tolerance band in
``out_dir/diffs/<case>/``) and, if asked, JUnit XML.  ``update=True`` prints what changes and
then writes the failing or new cases' results as their references (only the compared signals,
every ``decimate``-th row); passing cases keep their reference.  A mistake in the suite file
raises ``SuiteError`` (a ``ScenarioError``: exit code 2) with one line naming the key or file.

Suite file (TOML; paths relative to the suite file)::

    description = "..."            # optional, shown in the report
    [defaults]                     # every key optional; a case's own key wins
    rtol = 1e-3                    # |new - ref| <= atol + rtol * |ref| per reference sample
    atol = 1e-6
    band = 0.1                     # instead of rtol: within +-band * range(ref) (+ atol); 0 = off
    decimate = 1                   # --update stores every k-th row (plus the last)

    [[case]]
    name = "pendulum_lqr"          # required; letters, digits, _ . - (its directory name)
    scenario = "../pendulum_lqr.toml"         # required
    reference = "references/pendulum_lqr"     # default references/<name>
    signals = ["plant.theta1", "ctrl.force"]  # default: every column of the reference
    metrics = { regulation_cost = { rtol = 0.02 } }  # or a list of names (default tolerances)
    set = { "simulation.stop_time" = 3.0 }    # scenario overrides, as cosim run --set
    tolerances = { "ctrl.force" = { atol = 0.05 } }  # per-signal rtol/atol/band
    rtol = 1e-3; atol = 1e-6; band = 0.1; decimate = 5   # as in [defaults]
    description = "..."

Modules, one concern each: ``suite`` (loading and checking the suite file), ``judge`` (running a
case and comparing it with its reference; ``diffplot`` draws a failing signal), ``update``
(``--update``), ``report`` (markdown and JUnit), ``runner`` (the suite end to end), ``cli`` (the
``cosim regress`` verb).
"""
from __future__ import annotations

from cosim.regress.diffplot import plot_signal
from cosim.regress.judge import CaseResult, judge, run_case, scenario_digest
from cosim.regress.regress_command import add_cli, run_cli
from cosim.regress.suite import Case, Suite, SuiteError, build_plants, check_cases, load_suite, plants_used
from cosim.regress.suite_report import write_junit, write_report
from cosim.regress.suite_runner import (
           EXIT_BAD_INPUT,
           EXIT_FAILED,
           EXIT_OK,
           SuiteResult,
           default_jobs,
           run_suite,
)
from cosim.regress.update import update_case

__all__ = ["add_cli", "run_cli", "plot_signal", "CaseResult", "judge", "run_case", "scenario_digest",
           "write_junit", "write_report", "EXIT_BAD_INPUT", "EXIT_FAILED", "EXIT_OK", "SuiteResult",
           "default_jobs", "run_suite", "Case", "Suite", "SuiteError", "build_plants", "check_cases",
           "load_suite", "plants_used", "update_case"]
