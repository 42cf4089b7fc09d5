"""Reports of a suite run: ``report.md`` (a table of cases, then every failing case's signals,
metrics and plots) and JUnit XML for CI systems."""
from __future__ import annotations

import datetime as _dt
import math
import os
import xml.etree.ElementTree as ET
from pathlib import Path

from cosim.regress.update import short


def _g(x: float, spec: str = ".3g") -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return ""
    return format(x, spec)


def _md(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def write_report(result, suite, jobs: int) -> Path:
    """``out_dir/report.md``: a table of cases, then every failing case's signals, metrics, plots."""
    from cosim.run.scenario_runner import package_version  # lazy: pulls pyarrow

    out = result.out_dir
    n_pass = sum(c.passed for c in result.cases)
    now = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    lines = [
        f"# Regression report: {suite.path.name}",
        "",
        f"{suite.description}\n" if suite.description else "",
        f"Suite `{suite.path}`, cosim {package_version()}, {now}, {jobs} worker(s). "
        f"**{n_pass} of {len(result.cases)} cases pass.**" + (" (run with --update)" if result.update else ""),
        "",
        "| case | result | worst signal | t [s] | \\|new - ref\\| | tolerance | failing | wall [s] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for c in result.cases:
        w = c.worst
        failing = sum(not s.passed for s in c.signals) + sum(not m.passed for m in c.metrics)
        total = len(c.signals) + len(c.metrics)
        verdict = {"pass": "pass", "fail": "**FAIL**", "new": "new"}[c.status]
        lines.append(
            f"| {c.name} | {verdict} | {w.name if w else ''} | {_g(w.t_worst, '.6g') if w else ''} | "
            f"{_g(w.deviation) if w else ''} | {_g(w.allowed) if w else ''} | {failing} of {total} | "
            f"{c.wall_time_s:.1f} |"
        )
    for c in result.cases:
        if not c.passed:
            lines += _case_section(c, out)
    result.report.parent.mkdir(parents=True, exist_ok=True)
    result.report.write_text("\n".join(lines) + "\n")
    return result.report


def _case_section(c, out: Path) -> list[str]:
    """The report's section of one case that did not pass."""
    lines = ["", f"## {c.name}: {c.status}", "", _md(c.message), ""]
    if c.signals:
        lines += ["| signal | result | worst t [s] | ref | new | \\|new - ref\\| | tolerance | samples out | rule |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for s in c.signals:
            res = "pass" if s.passed else f"**fail**{': ' + _md(s.message) if s.message else ''}"
            lines.append(f"| {s.name} | {res} | {_g(s.t_worst, '.6g')} | {_g(s.ref_value, '.6g')} | "
                         f"{_g(s.new_value, '.6g')} | {_g(s.deviation)} | {_g(s.allowed)} | "
                         f"{s.n_out} of {s.n} | {s.rule} |")
        lines.append("")
    if c.metrics:
        lines += ["| metric | result | reference | new | \\|new - ref\\| | tolerance |", "|---|---|---|---|---|---|"]
        for m in c.metrics:
            res = "pass" if m.passed else f"**fail**{': ' + _md(m.message) if m.message else ''}"
            lines.append(f"| {m.name} | {res} | {_md(short(m.ref))} | {_md(short(m.new))} | "
                         f"{_g(m.deviation)} | {_g(m.allowed)} |")
        lines.append("")
    for sig, png in c.plots.items():
        lines += [f"![{c.name}: {sig}]({os.path.relpath(png, out)})", ""]
    lines.append(f"Run directory: `{os.path.relpath(c.out_dir, out) if c.out_dir else ''}`")
    return lines


def write_junit(result, path: Path) -> Path:
    """JUnit XML: one <testcase> per case; a comparison failure is <failure>, a failed run <error>."""
    n_fail = sum(1 for c in result.cases if c.status != "pass" and not c.error)
    n_err = sum(1 for c in result.cases if c.error)
    total = sum(c.wall_time_s for c in result.cases)
    name = f"cosim.regress.{result.suite.stem}"
    root = ET.Element("testsuites", name=name, tests=str(len(result.cases)), failures=str(n_fail),
                      errors=str(n_err), time=f"{total:.3f}")
    ts = ET.SubElement(root, "testsuite", name=name, tests=str(len(result.cases)), failures=str(n_fail),
                       errors=str(n_err), skipped="0", time=f"{total:.3f}",
                       timestamp=_dt.datetime.now().strftime("%Y-%m-%dT%H:%M:%S"))
    for c in result.cases:
        tc = ET.SubElement(ts, "testcase", classname=name, name=c.name, time=f"{c.wall_time_s:.3f}")
        details = "\n".join([s.summary() for s in c.signals] + [m.summary() for m in c.metrics])
        if c.error:
            el = ET.SubElement(tc, "error", message=c.message, type="RunFailed")
            el.text = details
        elif c.status != "pass":
            el = ET.SubElement(tc, "failure", message=c.message, type="RegressionMismatch")
            el.text = details
        out = ET.SubElement(tc, "system-out")
        out.text = f"{c.message}\n{details}\nrun directory: {c.out_dir}\n"
    ET.indent(root)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ET.ElementTree(root).write(path, encoding="utf-8", xml_declaration=True)
    return path
