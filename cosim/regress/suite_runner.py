"""Running a suite: check every case first, build plants once, run the cases (a process pool when
there are several cores), judge them, update references if asked, write the reports."""
from __future__ import annotations

import json
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable

from cosim.core import registry
from cosim.regress.judge import CaseResult, run_case
from cosim.regress.suite import Case, Suite, SuiteError, build_plants, check_cases, load_suite, plants_used
from cosim.regress.suite_report import write_junit, write_report
from cosim.regress.update import update_case

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


@dataclass
class SuiteResult:
    """What ``cosim.regress`` returns: the suite file, the output directory, one ``CaseResult``
    per case run, the Markdown report (``report``), the JUnit file if asked, the cases whose
    references were updated; ``exit_code`` is 0 when every case passed, else 1."""

    suite: Path
    out_dir: Path
    cases: list[CaseResult]
    report: Path
    junit: Path | None = None
    updated: list[str] = field(default_factory=list)
    update: bool = False

    @property
    def exit_code(self) -> int:
        """0 when every case passed (with ``update``: when none failed to run), else 1."""
        if self.update:
            return EXIT_FAILED if any(c.error for c in self.cases) else EXIT_OK
        return EXIT_OK if all(c.passed for c in self.cases) else EXIT_FAILED


def default_jobs(n_cases: int) -> int:
    return max(1, min(os.cpu_count() or 1, n_cases))


def run_suite(
    suite: str | Path | Suite,
    out_dir: str | Path | None = None,
    *,
    update: bool = False,
    junit: str | Path | None = None,
    only: Iterable[str] | None = None,
    jobs: int | None = None,
    plots: bool = True,
    stream=None,
) -> SuiteResult:
    """Run (the ``only`` cases of) a suite; see ``cosim.regress``.  Raises SuiteError for a bad
    suite file before anything runs."""
    stream = stream if stream is not None else sys.stdout
    suite = suite if isinstance(suite, Suite) else load_suite(suite)
    cases = suite.select(only)
    scenarios = check_cases(suite, cases, update)
    out = Path(out_dir) if out_dir is not None else Path("results") / "regress" / suite.path.stem
    out.mkdir(parents=True, exist_ok=True)
    build_errors = _build_plants(suite, cases, scenarios)
    width = max(len(c.name) for c in cases)
    results: dict[str, CaseResult] = {}

    def done(r: CaseResult):
        results[r.name] = r
        print(r.line(width), file=stream, flush=True)

    runnable = []
    for c, sc in zip(cases, scenarios):
        used = plants_used(sc) | (set(build_errors) if "procedure" in sc else set())
        failed = [build_errors[p] for p in sorted(used) if p in build_errors]
        if failed:
            done(CaseResult(c.name, "fail", f"run failed: {failed[0]}", error=failed[0], out_dir=str(out / c.name)))
        else:
            runnable.append(c)
    n_jobs = max(1, int(jobs)) if jobs else default_jobs(len(runnable))
    execute(runnable, out, n_jobs, plots, not update, done)
    result = SuiteResult(suite.path, out, [results[c.name] for c in cases], out / "report.md", update=update)
    if update:
        _update(result, cases, stream)
    write_report(result, suite, n_jobs)
    if junit is not None:
        result.junit = write_junit(result, Path(junit))
    counts = {k: sum(c.status == k for c in result.cases) for k in ("pass", "fail", "new")}
    text = f"{counts['pass']} of {len(result.cases)} cases pass"
    if counts["new"]:
        text += f", {counts['new']} new"
    print(f"{text}; report in {result.report}", file=stream)
    return result


def _build_plants(suite: Suite, cases: list[Case], scenarios: list[dict]) -> dict[str, str]:
    """Build every plant the cases use (all of them when a case runs a procedure, which may build
    any plant); returns plant -> error for the builds that failed."""
    known = registry.names("plant")
    for c, sc in zip(cases, scenarios):
        for p in sorted(plants_used(sc) - set(known)):
            raise SuiteError(f"{suite.path}: case '{c.name}': unknown plant '{p}'; known: {', '.join(known)}")
    errors = build_plants(set().union(*(plants_used(s) for s in scenarios)))
    errors.update(build_plants(known if any("procedure" in s for s in scenarios) else ()))
    return errors


def _update(result: SuiteResult, cases: list[Case], stream) -> None:
    by_name = {c.name: c for c in cases}
    print("", file=stream)
    for r in result.cases:
        if update_case(by_name[r.name], r, stream):
            result.updated.append(r.name)
    if result.updated:
        print(f"updated {len(result.updated)} reference(s): {', '.join(result.updated)}", file=stream)
    else:
        print("no reference changed", file=stream)


def execute(cases: list[Case], out: Path, jobs: int, plots: bool, reference_required: bool, done) -> None:
    """Run the cases, calling ``done(CaseResult)`` as each ends (in-process for one job, else in a
    pool of spawned processes, longest case first)."""
    if not cases:
        return
    if jobs <= 1 or len(cases) == 1:
        for c in cases:
            done(run_case(c, out, plots, reference_required))
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    cases = sorted(cases, key=_expected_wall_time, reverse=True)  # longest first: shorter suite
    ctx = multiprocessing.get_context("spawn")  # a clean interpreter: no inherited FMU or thread state
    with ProcessPoolExecutor(max_workers=min(jobs, len(cases)), mp_context=ctx) as pool:
        futures = {pool.submit(run_case, c, out, plots, reference_required): c for c in cases}
        for fut in as_completed(futures):
            c = futures[fut]
            try:
                done(fut.result())
            except BrokenProcessPool:
                msg = "the worker process running this case died (crash in an FMU or out of memory?)"
                done(CaseResult(c.name, "fail", f"run failed: {msg}", error=msg, out_dir=str(out / c.name)))
            except Exception as exc:
                msg = f"{type(exc).__name__}: {exc}"
                done(CaseResult(c.name, "fail", f"run failed: {msg}", error=msg, out_dir=str(out / c.name)))


def _expected_wall_time(case: Case) -> float:
    """The wall time stored with the case's reference by --update (0 when unknown)."""
    try:
        info = json.loads((case.reference / "metrics.json").read_text()).get("_reference", {})
        return float(info.get("wall_time_s") or 0.0)
    except (OSError, ValueError, AttributeError, TypeError):
        return 0.0
