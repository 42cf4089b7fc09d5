"""Per-run time outside the execution in a sweep, on the worker: each chosen job of the Fig. 3
sweep (scenarios/wind_turbulence.toml's [sweep]) run through ``cosim.sweep.shipping.run_job`` exactly as
a Dask worker runs it (unpack, build, run, write the results, collect the files), without Dask.

    python benchmarks/sweep_run_overhead.py [--stop 0.5] [--jobs 0 1 2 0 1 2] [--set KEY=VALUE ...]

Per job: the job's wall time, the run's ``wall_time_s`` (metrics.json: set-up, stepping,
teardown), its build and output time, and ``outside`` = job wall time - wall_time_s (what the
sweep pays per run besides the execution: loading, building, writing, plots, packing the files).
Jobs 0, 1, 2 are PI, ROSCO and the adaptive NMPC at 13 m/s, seed 1; a repeated index shows the
worker's warm caches (imports, built FMUs).  Last line: one JSON object.
"""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    from cosim.sweep.parameter_sweep import plan_sweep
    from cosim.sweep.shipping import run_job

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop", type=float, default=0.5, help="simulation.stop_time of every run")
    ap.add_argument("--jobs", type=int, nargs="+", default=[0, 1, 2, 0, 1, 2])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    a = ap.parse_args(argv)
    plan = plan_sweep(ROOT / "scenarios" / "wind_turbulence.toml",
                      [f"simulation.stop_time={a.stop}", *a.set])
    rows = []
    for i in a.jobs:
        job = plan.jobs[i]
        load = os.getloadavg()[0]
        t0 = time.perf_counter()
        res = run_job(job, *[plan.blobs[d] for d in job.files], digests=tuple(job.files))
        wall = time.perf_counter() - t0
        m = res["metrics"]
        r = {"job": i, "controller": plan.scenarios[i]["components"]["ctrl"]["controller"],
             "load_1min": load, "job_s": wall, "wall_time_s": m.get("wall_time_s"),
             "build_s": m.get("build_time_s"), "output_s": m.get("output_time_s"),
             "outside_s": wall - m.get("wall_time_s", 0.0),
             "bytes_returned": sum(len(v) for v in res["files"].values()), "error": res["error"]}
        rows.append(r)
        print(f"job {i} {r['controller']:13s} load {load:.1f}: job {wall:.3f} s, execution "
              f"{r['wall_time_s']:.3f} s, build {r['build_s']:.3f} s, output {r['output_s']:.3f} s, "
              f"outside {r['outside_s']:.3f} s, {r['bytes_returned']} bytes", flush=True)
    print(json.dumps({"stop_s": a.stop, "runs": rows}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
