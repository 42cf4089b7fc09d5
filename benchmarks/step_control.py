"""Error-controlled communication step against fixed steps on the stiff two-mass case.

    python benchmarks/step_control.py [--stop-time 2] [--out docs/results/step-control-table.md]

The case is tests/helpers/two_mass.py: two free 1 kg masses joined by a 1e4 N/m, 20 N s/m spring-damper,
split across two C FMUs (tests/helpers/fmu_sources/coupled_mass.c, FMI 2.0 CS with canGetAndSetFMUstate
and canInterpolateInputs, RK4 sub-steps of at most 1e-4 s inside), coupled by position and
velocity under jacobi.  Every run goes through ``cosim.master.execution.Execution`` in process; its
error is the largest |x - x_ref| of both positions over its rows, x_ref from scipy's solve_ivp
(Radau, rtol 1e-12) on the monolithic ODE.  Its cost is the number of FMU steps taken (rejected
ones included) and the stepping wall time.

Contenders: fixed steps h with input extrapolation of order 0, 1, 2
(``simulation.extrapolation``), and step control (``simulation.step_control``, first step
1e-4 s, max_step 0.05 s, extrapolation 2) with the ``defect`` and ``doubling`` estimates at
several tolerances (rtol = atol); and once with max_step = 1e-3 s (first step 1e-5 s), which
takes about the fixed 1e-3 s steps after the first ones and so shows how much of the fixed
step's error is made in its first steps.  For each target error the script reports the cheapest
fixed-step run and the cheapest step-control run that reach it, and the ratio of their FMU
steps.  It writes the Markdown table (``--out``) and prints one JSON object last; the record of
a run is under benchmarks/records/step_control/.
"""
from __future__ import annotations

import argparse
import datetime
import json
import platform
import subprocess
import sys
import tempfile
from dataclasses import asdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from cosim.master.step_control import StepControl  # noqa: E402
from tests.helpers import two_mass as tm  # noqa: E402  (the FMU and the monolithic reference)

FIXED_STEPS = (2e-3, 1e-3, 5e-4, 2.5e-4, 1.25e-4, 6.25e-5, 3.125e-5)
TOLERANCES = (1e-2, 1e-3, 1e-4, 1e-5)
TARGETS = (1e-2, 1e-3, 1e-4, 1e-5)


def machine() -> str:
    """``lscpu``'s model name (or the platform's processor)."""
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        return next(line.split(":", 1)[1].strip() for line in out.splitlines() if "Model name" in line)
    except (OSError, StopIteration):
        return platform.processor() or platform.machine()


def measure(stop_time: float) -> list[dict]:
    """Every contender once: a list of rows (label, method, setting, outcome figures)."""
    fmu = tm.build_fmu(Path(tempfile.mkdtemp(prefix="step-control-")))
    ref = tm.reference(stop_time)
    rows = []
    for order in (0, 1, 2):
        for h in FIXED_STEPS:
            out = tm.run(fmu, h, stop_time, ref, extrapolation=order)
            rows.append({"kind": "fixed", "extrapolation": order, "setting": h, "max_step": None,
                         **asdict(out)})
    runs = [(method, tol, 0.05) for method in ("defect", "doubling") for tol in TOLERANCES]
    runs.append(("defect", 1e-3, 1e-3))  # capped at the fixed step: where the error is made
    for method, tol, max_step in runs:
        sc = StepControl(rtol=tol, atol=tol, method=method, max_step=max_step)
        out = tm.run(fmu, 1e-4 if max_step > 1e-3 else 1e-5, stop_time, ref, sc, extrapolation=2)
        rows.append({"kind": method, "extrapolation": 2, "setting": tol, "max_step": max_step,
                     **asdict(out)})
    return rows


def cheapest(rows: list[dict], target: float, kinds: tuple[str, ...]) -> dict | None:
    """The run of the given kinds with the fewest FMU steps whose error is at most ``target``."""
    ok = [r for r in rows if r["kind"] in kinds and r["error"] <= target]
    return min(ok, key=lambda r: r["component_steps"], default=None)


def table(rows: list[dict], stop_time: float) -> str:
    """The Markdown page fragment: every run, then the cost at each target error."""
    lines = [f"Two-mass case, {stop_time:g} s simulated (`python benchmarks/step_control.py`).", "",
             "| run | extrapolation | h (s) / tol | max error (m) | FMU steps | rejected | rows | wall (s) |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        what = "fixed h" if r["kind"] == "fixed" else \
            f"step control, {r['kind']}, max_step {r['max_step']:g} s"
        lines.append(f"| {what} | {r['extrapolation']} | {r['setting']:g} | {r['error']:.2e} | "
                     f"{r['component_steps']} | {r['rejected']} | {r['rows']} | {r['wall_s']:.3f} |")
    lines += ["", "| target error (m) | cheapest fixed step | FMU steps | cheapest step control | FMU steps | fixed / controlled |",
              "|---|---|---|---|---|---|"]
    for target in TARGETS:
        f, c = cheapest(rows, target, ("fixed",)), cheapest(rows, target, ("defect", "doubling"))
        fs = f"h = {f['setting']:g}, order {f['extrapolation']}" if f else "none reached it"
        cs = f"{c['kind']}, tol = {c['setting']:g}" if c else "none reached it"
        ratio = f"{f['component_steps'] / c['component_steps']:.1f}" if f and c else "-"
        lines.append(f"| {target:g} | {fs} | {f['component_steps'] if f else '-'} | {cs} | "
                     f"{c['component_steps'] if c else '-'} | {ratio} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop-time", type=float, default=2.0, help="simulated time, s")
    ap.add_argument("--out", type=Path, default=None, help="write the Markdown table here")
    args = ap.parse_args(argv)
    rows = measure(args.stop_time)
    text = table(rows, args.stop_time)
    print(text)
    if args.out is not None:
        args.out.write_text(text)
    result = {"date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
              "machine": machine(), "stop_time": args.stop_time, "runs": rows}
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
